// SPDX-License-Identifier: Apache-2.0
#pragma once
// The daemon's control socket: a Unix stream socket, mode 0660, so members of
// the service's group (and only they) can use it.
//
// Protocol: the client sends one command line ("status", "trigger",
// "calibrate", "reload"; printable ASCII, at most 4096 bytes, a trailing CR
// is dropped) within 2 s of connecting; the daemon answers with one line
// (JSON) and closes the connection. Clients are served concurrently: one
// that connects and says nothing delays nobody.

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "util/expected.h"

namespace rigcal::engine {

class ControlServer {
 public:
  // Called on the server's thread with the command (without the newline);
  // returns the one-line reply. Exceptions are caught and answered as errors.
  using Handler = std::function<std::string(const std::string& command)>;

  // Binds `path` (a stale socket left by a crash is replaced; a live one is
  // an error: another daemon is running) and serves on a thread of its own.
  // A client that has not sent its command line after `client_timeout_ms`
  // is answered "no command received" and dropped.
  static Expected<std::unique_ptr<ControlServer>> Listen(const std::filesystem::path& path,
                                                         Handler handler,
                                                         int client_timeout_ms = 2000);
  ~ControlServer();

  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  const std::filesystem::path& path() const { return path_; }

 private:
  ControlServer(std::filesystem::path path, int listen_fd, int wake_fd, Handler handler,
                int client_timeout_ms);
  void Serve();
  std::string Handle(const std::string& command);  // the handler, exceptions caught

  std::filesystem::path path_;
  int listen_fd_;
  int wake_fd_;  // eventfd that ends Serve()
  Handler handler_;
  int client_timeout_ms_;
  std::thread thread_;
};

// Sends one command and returns the reply line (without the newline). The
// error says whether the daemon is not running, refused us, or timed out.
Expected<std::string> SendControlCommand(const std::filesystem::path& path,
                                         const std::string& command, int timeout_ms = 10000);

}  // namespace rigcal::engine
