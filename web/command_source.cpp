// SPDX-License-Identifier: Apache-2.0
#include "web/command_source.h"

#include <cerrno>
#include <nlohmann/json.hpp>

#include "util/base64.h"

namespace rigcal::web {

Expected<std::string> CommandFieldSource::PreviewJpeg(int index) {
  auto line = send_("preview " + std::to_string(index));
  if (!line.ok()) return line;
  const auto reply = nlohmann::json::parse(*line, nullptr, /*allow_exceptions=*/false);
  if (!reply.is_object()) return MakeError("the preview reply is not JSON");
  if (!reply.value("ok", false)) {
    return MakeError(reply.value("error", std::string("no preview")), ENOENT);
  }
  return Base64Decode(reply.value("jpeg", std::string()));
}

}  // namespace rigcal::web
