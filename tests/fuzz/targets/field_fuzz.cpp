// SPDX-License-Identifier: Apache-2.0
// field.csv (docs/formats.md): any text is either a field or one error line.

#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "calib/field/field.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto field = rigcal::ParseField(text, "fuzz.csv");
  if (!field.ok()) {
    if (field.error().find('\n') != std::string::npos) std::abort();  // one line
    return 0;
  }
  // What parses writes out and parses back to the same markers.
  const auto again = rigcal::ParseField(rigcal::FormatField(*field), "again.csv");
  if (!again.ok() || again->markers.size() != field->markers.size()) std::abort();
  return 0;
}
