// SPDX-License-Identifier: Apache-2.0
#pragma once
// A FieldSource over rigcald's one-line control commands ("status",
// "preview N", "trigger", "calibrate"): the same for `rigcal web`, which
// sends them over the daemon's control socket, and for `rigcal capture
// --web`, which hands them to its RigEngine in the process.

#include <functional>
#include <string>

#include "web/field_web_server.h"

namespace rigcal::web {

class CommandFieldSource final : public FieldSource {
 public:
  // Sends one command and returns the reply line; an error when the daemon
  // cannot be reached. Called on several threads at once.
  using Send = std::function<Expected<std::string>(const std::string& command)>;
  explicit CommandFieldSource(Send send) : send_(std::move(send)) {}

  Expected<std::string> Status() override { return send_("status"); }
  // "preview N" answers {"ok":true,"jpeg":BASE64} or {"ok":false,"error":...}.
  Expected<std::string> PreviewJpeg(int index) override;
  Expected<std::string> Trigger() override { return send_("trigger"); }
  Expected<std::string> Calibrate() override { return send_("calibrate"); }

 private:
  Send send_;
};

}  // namespace rigcal::web
