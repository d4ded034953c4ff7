#pragma once
// The daemon's control socket: a Unix stream socket, mode 0660, so members of
// the service's group (and only they) can use it.
//
// Protocol: the client sends one command line ("status", "trigger",
// "calibrate", "reload"); the daemon answers with one line (JSON) and closes
// the connection.

#include <atomic>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "util/expected.h"

namespace rigcal::daemon {

class ControlServer {
 public:
  // Called on the server's thread with the command (without the newline);
  // returns the one-line reply. Exceptions are caught and answered as errors.
  using Handler = std::function<std::string(const std::string& command)>;

  // Binds `path` (a stale socket left by a crash is replaced; a live one is
  // an error: another daemon is running) and serves on a thread of its own.
  static Expected<std::unique_ptr<ControlServer>> Listen(const std::filesystem::path& path,
                                                         Handler handler);
  ~ControlServer();

  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  const std::filesystem::path& path() const { return path_; }

 private:
  ControlServer(std::filesystem::path path, int listen_fd, int wake_fd, Handler handler);
  void Serve();
  void ServeClient(int fd);

  std::filesystem::path path_;
  int listen_fd_;
  int wake_fd_;  // eventfd that ends Serve()
  Handler handler_;
  std::thread thread_;
};

// Sends one command and returns the reply line (without the newline). The
// error says whether the daemon is not running, refused us, or timed out.
Expected<std::string> SendControlCommand(const std::filesystem::path& path,
                                         const std::string& command, int timeout_ms = 10000);

}  // namespace rigcal::daemon
