// SPDX-License-Identifier: Apache-2.0
// `rigcal web`: the field page for a running rigcald, in a process of its
// own that talks to the daemon's control socket, so the service itself keeps
// PrivateNetwork=yes and its other hardening.

#include "tools/rigcal/web_command.h"

#include <signal.h>

#include <CLI/CLI.hpp>
#include <ostream>

#include "engine/control_socket.h"
#include "tools/rigcal/command.h"
#include "web/command_source.h"

namespace rigcal::cli {

Expected<std::unique_ptr<web::FieldWebServer>> ServeFieldPage(const std::string& address,
                                                              const std::string& token,
                                                              web::FieldSource* source) {
  auto options = web::ParseWebAddress(address);
  if (!options.ok()) return options.failure();
  options->token = token;
  return web::FieldWebServer::Start(*options, source);
}

int RunWebCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Serves the field page (previews with detections, coverage, counts, verdicts, 'take "
      "epoch', 'calibrate now', the latest report) for a running rigcald, talking to its "
      "control socket. Loopback only unless --web-token is given. Runs until SIGINT or SIGTERM.",
      "web");
  std::string socket = "/run/rigcal/control.sock", address = "127.0.0.1:8080", token;
  app.add_option("--socket", socket, "rigcald's control socket")->capture_default_str();
  app.add_option("--web", address, "HOST:PORT to serve the page on")->capture_default_str();
  app.add_option("--web-token", token,
                 "a secret every request must carry (?token=T or Authorization: Bearer T); "
                 "required for a non-loopback address (default: none)");
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;

  // Blocked before any thread starts, so they all inherit it and the signal
  // is taken here by sigwait.
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);

  web::CommandFieldSource source(
      [socket](const std::string& command) { return engine::SendControlCommand(socket, command); });
  auto server = ServeFieldPage(address, token, &source);
  if (!server.ok()) {
    io.err << "rigcal web: " << server.error() << '\n';
    return kExitFailed;
  }
  io.out << "rigcal web: serving " << (*server)->url() << " for " << socket << std::endl;
  int signal = 0;
  sigwait(&stop_signals, &signal);
  io.out << "rigcal web: stopping\n";
  return kExitOk;
}

}  // namespace rigcal::cli
