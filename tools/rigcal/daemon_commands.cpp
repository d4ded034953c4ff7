// SPDX-License-Identifier: Apache-2.0
// `rigcal status` and `rigcal trigger`: talk to a running rigcald over its
// control socket.

#include <fmt/format.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <chrono>
#include <ostream>
#include <thread>

#include "engine/control_socket.h"
#include "tools/rigcal/command.h"
#include "tools/rigcal/option_checks.h"
#include "util/atomic_file.h"

namespace rigcal::cli {
namespace {

constexpr const char* kDefaultSocket = "/run/rigcal/control.sock";

// Sends `command`; on success returns the parsed reply, else prints one line.
bool Ask(const std::string& socket, const std::string& command, Io io, nlohmann::json* reply) {
  const auto line = engine::SendControlCommand(socket, command);
  if (!line.ok()) {
    io.err << "rigcal: " << line.error() << '\n';
    return false;
  }
  *reply = nlohmann::json::parse(*line, nullptr, /*allow_exceptions=*/false);
  if (reply->is_discarded() || !reply->is_object()) {
    io.err << "rigcal: " << socket << ": the daemon's reply is not JSON: " << *line << '\n';
    return false;
  }
  if (!reply->value("ok", false)) {
    io.err << "rigcal: " << socket << ": " << reply->value("error", std::string("command failed"))
           << '\n';
    return false;
  }
  return true;
}

void PrintStatus(const nlohmann::json& s, std::ostream& out) {
  // Who answered: rigcald, or a `rigcal capture` serving its own socket.
  out << fmt::format("{} (pid {}, {}) {}  trigger {}  session {}\n",
                     s.value("source", std::string("rigcald")), s.value("pid", 0),
                     s.value("socket", std::string("?")), s.value("state", "?"),
                     s.value("trigger", "?"), s.value("session", "-"));
  out << fmt::format("epochs {} stored", s.value("epochs", 0));
  if (s.value("target_epochs", 0) > 0) out << fmt::format(" of {}", s.value("target_epochs", 0));
  if (s.value("epochs_in_flight", 0) > 0) {
    out << fmt::format(", {} decoding", s.value("epochs_in_flight", 0));
  }
  if (s.value("epochs_skipped_busy", 0) > 0) {
    out << fmt::format(", {} triggers skipped (busy)", s.value("epochs_skipped_busy", 0));
  }
  out << fmt::format("; rig {}\n", s.value("verdict", std::string("-")));
  if (s.contains("calibration") && s["calibration"].is_object()) {
    const auto& c = s["calibration"];
    out << fmt::format("calibration {}", c.value("state", "?"));
    if (c.contains("sigma0_px"))
      out << fmt::format("  sigma0 {:.3f} px", c.value("sigma0_px", 0.0));
    if (c.contains("result")) out << "  " << c.value("result", "");
    if (c.contains("message")) out << "  " << c.value("message", "");
    out << '\n';
  }
  out << fmt::format("{:>3}  {:<10} {:>6} {:>6} {:>6} {:>8} {:>6} {:>6} {:>5} {:>5}  {:<7} {}\n",
                     "cam", "state", "fps", "drops", "errors", "labelled", "coded", "small",
                     "cover", "usable", "verdict", "id");
  for (const auto& cam : s.value("cameras", nlohmann::json::array())) {
    out << fmt::format(
        "{:>3}  {:<10} {:>6.1f} {:>6} {:>6} {:>8} {:>6} {:>6} {:>4.0f}% {:>5}  {:<7} {}\n",
        cam.value("index", -1), cam.value("state", "?"), cam.value("fps", 0.0),
        cam.value("drops", 0), cam.value("errors", 0), cam.value("labelled", 0),
        cam.value("coded", 0), cam.value("too_small", 0), 100.0 * cam.value("coverage", 0.0),
        cam.value("usable_epochs", 0), cam.value("verdict", std::string("-")), cam.value("id", ""));
  }
}

}  // namespace

int RunStatusCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Shows the state of a running rigcald or `rigcal capture` (whichever serves the socket): "
      "per camera state, fps, drops, labelled points, coverage, verdict; epochs against the "
      "target.",
      "status");
  std::string socket = kDefaultSocket;
  bool json = false;
  app.add_option("--socket", socket, "rigcald's control socket")->capture_default_str();
  app.add_flag("--json", json, "print the daemon's JSON reply as it is");
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;
  nlohmann::json reply;
  if (!Ask(socket, "status", io, &reply)) return kExitFailed;
  if (json) {
    io.out << reply.dump(2) << '\n';
  } else {
    PrintStatus(reply, io.out);
  }
  return kExitOk;
}

int RunTriggerCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app("Asks a running rigcald to capture one epoch now.", "trigger");
  std::string socket = kDefaultSocket;
  app.add_option("--socket", socket, "rigcald's control socket")->capture_default_str();
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;
  nlohmann::json reply;
  if (!Ask(socket, "trigger", io, &reply)) return kExitFailed;
  if (reply.value("pending", false)) {
    // Taken, and still decoding when the daemon answered.
    io.out << "epoch captured (capture " << reply.value("capture", 0)
           << "), still being decoded; 'rigcal status' shows when it is stored\n";
    return kExitOk;
  }
  io.out << "epoch " << reply.value("epoch", std::string("?")) << " captured with "
         << reply.value("cameras", 0) << " cameras\n";
  return kExitOk;
}

int RunDaemonCalibrateCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Asks a running rigcald to calibrate (method B) over its stored epochs, in the "
      "background; `rigcal status` shows when the result is written. With --out, waits for "
      "the calibration and copies its result there.",
      "calibrate --daemon");
  std::string socket = kDefaultSocket, out;
  double wait_s = 600.0;
  bool daemon_flag = false;
  app.add_flag("--daemon", daemon_flag, "talk to rigcald")->required();
  app.add_option("--socket", socket, "rigcald's control socket")->capture_default_str();
  app.add_option("--out", out,
                 "wait for the calibration and copy its result.json here (default: none, do not "
                 "wait; rigcald writes into its calibration folder)");
  app.add_option("--wait-s", wait_s, "--out: longest wait for the calibration, seconds")
      ->capture_default_str()
      ->check(Above(0, 86400));
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;
  nlohmann::json reply;
  if (!Ask(socket, "calibrate", io, &reply)) return kExitFailed;
  if (out.empty()) {
    io.out << "rigcald is calibrating; see 'rigcal status'\n";
    return kExitOk;
  }
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(1000 * wait_s));
  while (true) {
    if (!Ask(socket, "status", io, &reply)) return kExitFailed;
    const nlohmann::json cal = reply.value("calibration", nlohmann::json::object());
    const std::string state = cal.value("state", "");
    if (state == "failed") {
      io.err << "rigcal calibrate: rigcald's calibration failed: " << cal.value("message", "")
             << '\n';
      return kExitFailed;
    }
    if (state == "done") {
      const std::string result = cal.value("result", "");
      const auto text = ReadFile(result);
      if (!text.ok()) {
        io.err << "rigcal calibrate: " << text.error() << '\n';
        return kExitFailed;
      }
      if (const Status st = WriteFileAtomically(out, *text); !st.ok()) {
        io.err << "rigcal calibrate: " << st.error() << '\n';
        return kExitFailed;
      }
      io.out << "rigcald calibrated: sigma0 " << fmt::format("{:.4f}", cal.value("sigma0_px", 0.0))
             << " px; result written to " << out << " (rigcald's: " << result << ")\n";
      return kExitOk;
    }
    if (std::chrono::steady_clock::now() > deadline) {
      io.err << fmt::format("rigcal calibrate: rigcald still calibrating after {:.0f} s\n", wait_s);
      return kExitFailed;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
}

}  // namespace rigcal::cli
