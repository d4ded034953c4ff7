// SPDX-License-Identifier: Apache-2.0
// The control socket's protocol (engine/control_socket.h): a client
// sends any bytes; the server answers one line of JSON and closes, and the
// handler sees a command without control bytes or newline. One server runs
// for the whole fuzzing session; each input is one client.

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "engine/control_socket.h"

namespace {

rigcal::engine::ControlServer* Server() {
  static const std::filesystem::path path = std::filesystem::temp_directory_path() /
                                            ("rigcal_fuzz_" + std::to_string(::getpid()) + ".sock");
  static std::unique_ptr<rigcal::engine::ControlServer> server = [] {
    auto s = rigcal::engine::ControlServer::Listen(path, [](const std::string& command) {
      for (const char c : command) {
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) std::abort();
      }
      return nlohmann::json{{"ok", false}, {"error", "unknown command '" + command + "'"}}.dump(
          -1, ' ', false, nlohmann::json::error_handler_t::replace);
    });
    if (!s.ok()) std::abort();
    return std::move(*s);
  }();
  return server.get();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  rigcal::engine::ControlServer* server = Server();
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, server->path().c_str(), sizeof(addr.sun_path) - 1);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0 || ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) std::abort();
  // libFuzzer's timeout alarm (SIGALRM, no SA_RESTART) interrupts blocking
  // calls now and then: an EINTR is retried, not taken for the server's end.
  size_t sent = 0;
  while (sent < size) {
    const ssize_t n = ::send(fd, data + sent, size - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // the server may close once it has its line
    sent += static_cast<size_t>(n);
  }
  ::shutdown(fd, SHUT_WR);
  std::string reply;
  char buf[4096];
  while (true) {
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    reply.append(buf, static_cast<size_t>(n));
  }
  ::close(fd);
  // Exactly one line, and it is JSON.
  if (reply.empty() || reply.back() != '\n' || reply.find('\n') != reply.size() - 1) std::abort();
  reply.pop_back();
  if (nlohmann::json::parse(reply, nullptr, false).is_discarded()) std::abort();
  return 0;
}
