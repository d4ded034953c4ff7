// SPDX-License-Identifier: Apache-2.0
// result.json (rigcal.calibration/1, docs/formats.md), as rigcal export and
// report read it: a result or one error line.

#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "calib/result/result.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const nlohmann::json root = nlohmann::json::parse(data, data + size, nullptr,
                                                    /*allow_exceptions=*/false);
  if (root.is_discarded()) return 0;
  const auto result = rigcal::CalibrationResultFromJson(root, "fuzz.json");
  if (!result.ok()) {
    if (result.error().find('\n') != std::string::npos) std::abort();
    return 0;
  }
  // A result that reads writes out again (NaN and infinities as null).
  const std::string text = rigcal::CalibrationResultToJson(*result).dump();
  if (nlohmann::json::parse(text, nullptr, false).is_discarded()) std::abort();
  return 0;
}
