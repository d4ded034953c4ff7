// SPDX-License-Identifier: Apache-2.0
// Detections JSON (rigcal.detections/1, docs/formats.md), as rigcal decode writes
// it: parsed or one error line; what parses formats and parses back.

#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "calib/decode/detections.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto detections = rigcal::ParseDetections(text, "fuzz.json");
  if (!detections.ok()) {
    if (detections.error().find('\n') != std::string::npos) std::abort();
    return 0;
  }
  const auto again = rigcal::ParseDetections(rigcal::FormatDetections(*detections), "again.json");
  if (!again.ok() || again->images.size() != detections->images.size()) std::abort();
  return 0;
}
