// SPDX-License-Identifier: Apache-2.0
// rigcald's INI configuration: a config or one error line naming the line.

#include <cstdint>
#include <cstdlib>
#include <string>

#include "engine/config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const auto config = rigcal::engine::ParseDaemonConfig(text, "rigcald.conf");
  if (!config.ok()) {
    if (config.error().rfind("rigcald.conf", 0) != 0) std::abort();
    if (config.error().find('\n') != std::string::npos) std::abort();
    return 0;
  }
  if (config->field.empty()) std::abort();
  return 0;
}
