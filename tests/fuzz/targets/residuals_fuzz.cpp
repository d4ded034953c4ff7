// SPDX-License-Identifier: Apache-2.0
// The residuals sidecar beside result.json (rigcal.residuals/1), as rigcal
// report reads it: residuals or one error line, and what reads writes out
// again.

#include <cstdint>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

#include "calib/report/residuals.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const nlohmann::json root = nlohmann::json::parse(data, data + size, nullptr,
                                                    /*allow_exceptions=*/false);
  if (root.is_discarded()) return 0;
  const auto residuals = rigcal::ResidualsFromJson(root, "fuzz.residuals.json");
  if (!residuals.ok()) {
    if (residuals.error().find('\n') != std::string::npos) std::abort();
    return 0;
  }
  const std::string text = rigcal::ResidualsToJson(*residuals).dump();
  const nlohmann::json again = nlohmann::json::parse(text, nullptr, false);
  if (again.is_discarded()) std::abort();
  if (!rigcal::ResidualsFromJson(again, "again.json").ok()) std::abort();
  return 0;
}
