// SPDX-License-Identifier: Apache-2.0
#include "engine/control_socket.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <optional>
#include <vector>

#include "util/log.h"

namespace rigcal::engine {
namespace {

// Longest command line accepted; anything longer is not a command.
constexpr size_t kMaxCommandBytes = 4096;
// How long a reply may take to send to a client that does not read it.
constexpr int kReplyTimeoutMs = 2000;
// Clients connected at once; one more is told to try again.
constexpr size_t kMaxClients = 256;

// {"ok":false,"error":"..."}
std::string ErrorJson(const std::string& what) {
  std::string out = R"({"ok":false,"error":")";
  for (const char c : what) {
    if (c == '"' || c == '\\') out.push_back('\\');
    out.push_back(c);
  }
  return out + "\"}";
}

std::string ErrnoText(int err) { return std::strerror(err); }

bool FillAddress(const std::filesystem::path& path, sockaddr_un* addr) {
  std::memset(addr, 0, sizeof(*addr));
  addr->sun_family = AF_UNIX;
  const std::string& s = path.native();
  if (s.size() >= sizeof(addr->sun_path)) return false;
  std::memcpy(addr->sun_path, s.c_str(), s.size() + 1);
  return true;
}

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Reads up to and excluding '\n', within `timeout_ms`.
Expected<std::string> ReadLine(int fd, int timeout_ms) {
  std::string line;
  const int64_t deadline = NowMs() + timeout_ms;
  char buf[512];
  while (true) {
    const int64_t left = deadline - NowMs();
    if (left <= 0) return MakeError("timed out waiting for a reply");
    pollfd p{fd, POLLIN, 0};
    const int rc = ::poll(&p, 1, static_cast<int>(left));
    if (rc < 0 && errno == EINTR) continue;
    if (rc < 0) return MakeError("poll failed: " + ErrnoText(errno));
    if (rc == 0) continue;
    const ssize_t n = ::read(fd, buf, sizeof(buf));
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (n < 0) return MakeError("read failed: " + ErrnoText(errno));
    if (n == 0) return line;  // peer closed: what we have is the line
    for (ssize_t i = 0; i < n; ++i) {
      if (buf[i] == '\n') return line;
      line.push_back(buf[i]);
    }
    if (line.size() > kMaxCommandBytes * 64) return MakeError("reply too long");
  }
}

bool WriteAll(int fd, const std::string& data) {
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::send(fd, data.data() + done, data.size() - done, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<size_t>(n);
  }
  return true;
}

}  // namespace

Expected<std::unique_ptr<ControlServer>> ControlServer::Listen(const std::filesystem::path& path,
                                                               Handler handler,
                                                               int client_timeout_ms) {
  sockaddr_un addr;
  if (!FillAddress(path, &addr)) return MakeError(path.string() + ": socket path too long");

  std::error_code ec;
  if (std::filesystem::is_socket(path, ec)) {
    // A daemon that answers owns the path; a dead socket is left over.
    const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    const bool live =
        probe >= 0 && ::connect(probe, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
    if (probe >= 0) ::close(probe);
    if (live) return MakeError(path.string() + ": another daemon is listening on this socket");
    ::unlink(path.c_str());
  } else if (std::filesystem::exists(path, ec)) {
    return MakeError(path.string() + ": exists and is not a socket; not replacing it");
  }

  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) return MakeError("control socket: " + ErrnoText(errno));
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    const int err = errno;
    ::close(fd);
    return MakeError(path.string() + ": bind failed: " + ErrnoText(err));
  }
  // The service's group may connect, nobody else (the file carries the
  // process's group).
  if (::chmod(path.c_str(), 0660) != 0 || ::listen(fd, SOMAXCONN) != 0) {
    const int err = errno;
    ::close(fd);
    ::unlink(path.c_str());
    return MakeError(path.string() + ": " + ErrnoText(err));
  }
  const int wake = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake < 0) {
    const int err = errno;
    ::close(fd);
    ::unlink(path.c_str());
    return MakeError("control socket: eventfd: " + ErrnoText(err));
  }
  return std::unique_ptr<ControlServer>(
      new ControlServer(path, fd, wake, std::move(handler), client_timeout_ms));
}

ControlServer::ControlServer(std::filesystem::path path, int listen_fd, int wake_fd,
                             Handler handler, int client_timeout_ms)
    : path_(std::move(path)),
      listen_fd_(listen_fd),
      wake_fd_(wake_fd),
      handler_(std::move(handler)),
      client_timeout_ms_(client_timeout_ms) {
  thread_ = std::thread([this] { Serve(); });
}

ControlServer::~ControlServer() {
  const uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof(one));
  if (thread_.joinable()) thread_.join();
  ::close(listen_fd_);
  ::close(wake_fd_);
  ::unlink(path_.c_str());
}

namespace {

// One connected client: what it has sent so far, and until when it may take.
struct Client {
  int fd = -1;
  std::string received;
  int64_t deadline_ms = 0;
};

// Sends the whole reply within `timeout_ms` on a non-blocking socket.
void SendReply(int fd, std::string reply, int timeout_ms) {
  reply.push_back('\n');
  const int64_t deadline = NowMs() + timeout_ms;
  size_t done = 0;
  while (done < reply.size()) {
    const ssize_t n = ::send(fd, reply.data() + done, reply.size() - done, MSG_NOSIGNAL);
    if (n > 0) {
      done += static_cast<size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) return;
    const int64_t left = deadline - NowMs();
    if (left <= 0) return;
    pollfd p{fd, POLLOUT, 0};
    ::poll(&p, 1, static_cast<int>(left));
  }
}

// Commands are short ASCII words: anything else is refused before the
// handler (and the log) see it, so no raw control byte is echoed anywhere.
bool IsPrintableAscii(const std::string& s) {
  for (const char c : s) {
    if (static_cast<unsigned char>(c) < 0x20 || static_cast<unsigned char>(c) > 0x7e) return false;
  }
  return true;
}

}  // namespace

// One thread multiplexes every client with poll(): a client that connects
// and sends nothing holds only its own slot, for client_timeout_ms_, while the
// others are answered. Commands are handled one at a time, in arrival order.
void ControlServer::Serve() {
  std::vector<Client> clients;
  std::vector<pollfd> fds;
  while (true) {
    fds.clear();
    fds.push_back({listen_fd_, POLLIN, 0});
    fds.push_back({wake_fd_, POLLIN, 0});
    int64_t next_deadline = -1;
    for (const Client& c : clients) {
      fds.push_back({c.fd, POLLIN, 0});
      if (next_deadline < 0 || c.deadline_ms < next_deadline) next_deadline = c.deadline_ms;
    }
    const int timeout =
        next_deadline < 0 ? -1 : static_cast<int>(std::max<int64_t>(0, next_deadline - NowMs()));
    const int rc = ::poll(fds.data(), fds.size(), timeout);
    if (rc < 0) {
      if (errno == EINTR) continue;
      Log()->error("control socket {}: poll failed: {}", path_.string(), ErrnoText(errno));
      break;
    }
    if (fds[1].revents != 0) break;
    // Clients first (their indices match fds[2...]), then new ones.
    std::vector<Client> open;
    open.reserve(clients.size());
    const int64_t now = NowMs();
    for (size_t i = 0; i < clients.size(); ++i) {
      Client& c = clients[i];
      std::optional<std::string> command;
      std::string refusal;
      if (fds[i + 2].revents != 0) {
        char buf[512];
        const ssize_t n = ::recv(c.fd, buf, sizeof(buf), 0);
        if (n > 0) {
          c.received.append(buf, static_cast<size_t>(n));
        } else if (n == 0 || (errno != EINTR && errno != EAGAIN && errno != EWOULDBLOCK)) {
          command = c.received;  // the peer closed: what it sent is the command
        }
        const size_t line_end = std::min(c.received.find('\n'), c.received.size());
        if (line_end > kMaxCommandBytes) {
          // Also when the newline came in the same read as the excess.
          refusal = "command too long";
          command.reset();
        } else if (line_end < c.received.size()) {
          command = c.received.substr(0, line_end);
        }
      }
      if (!command && refusal.empty() && now >= c.deadline_ms) refusal = "no command received";
      if (!command && refusal.empty()) {
        open.push_back(std::move(c));
        continue;
      }
      if (command) {
        if (!command->empty() && command->back() == '\r') command->pop_back();
        if (command->empty()) {
          refusal = "no command received";
        } else if (!IsPrintableAscii(*command)) {
          refusal = "the command holds control or non-ASCII bytes";
        }
      }
      SendReply(c.fd, refusal.empty() ? Handle(*command) : ErrorJson(refusal), kReplyTimeoutMs);
      ::close(c.fd);
    }
    clients = std::move(open);
    if (fds[0].revents & POLLIN) {
      while (true) {
        const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
        if (fd < 0) break;  // EAGAIN: all taken; or a client that gave up
        if (clients.size() >= kMaxClients) {
          SendReply(fd, ErrorJson("too many clients connected; try again"), 100);
          ::close(fd);
          continue;
        }
        clients.push_back({fd, {}, NowMs() + client_timeout_ms_});
      }
    }
  }
  for (const Client& c : clients) ::close(c.fd);
}

std::string ControlServer::Handle(const std::string& command) {
  try {
    return handler_(command);
  } catch (const std::exception& e) {
    Log()->error("control command '{}' failed: {}", command, e.what());
    return ErrorJson("internal error");
  }
}

Expected<std::string> SendControlCommand(const std::filesystem::path& path,
                                         const std::string& command, int timeout_ms) {
  sockaddr_un addr;
  if (!FillAddress(path, &addr)) return MakeError(path.string() + ": socket path too long");
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return MakeError("socket: " + ErrnoText(errno));
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    const int err = errno;
    ::close(fd);
    if (err == ENOENT || err == ECONNREFUSED) {
      return MakeError(path.string() + ": rigcald is not running (" + ErrnoText(err) + ")");
    }
    if (err == EACCES) {
      return MakeError(path.string() + ": permission denied (join the daemon's group)");
    }
    return MakeError(path.string() + ": cannot connect: " + ErrnoText(err));
  }
  // A daemon at its client limit answers "try again" and closes without
  // reading: the command may then fail to send, but the answer is there.
  const bool sent = WriteAll(fd, command + "\n");
  auto reply = ReadLine(fd, timeout_ms);
  ::close(fd);
  if (reply.ok() && !reply->empty()) return reply;
  if (!sent) return MakeError(path.string() + ": sending the command failed");
  if (!reply.ok()) return MakeError(path.string() + ": " + reply.error());
  return reply;
}

}  // namespace rigcal::engine
