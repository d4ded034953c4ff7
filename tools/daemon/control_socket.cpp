#include "tools/daemon/control_socket.h"

#include <fcntl.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

#include "util/log.h"

namespace rigcal::daemon {
namespace {

// Longest command line accepted; anything longer is not a command.
constexpr size_t kMaxCommandBytes = 4096;
// A client that connects and says nothing must not hold the server up.
constexpr int kClientTimeoutMs = 2000;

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
                                                               Handler handler) {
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
  if (::chmod(path.c_str(), 0660) != 0 || ::listen(fd, 16) != 0) {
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
  return std::unique_ptr<ControlServer>(new ControlServer(path, fd, wake, std::move(handler)));
}

ControlServer::ControlServer(std::filesystem::path path, int listen_fd, int wake_fd,
                             Handler handler)
    : path_(std::move(path)),
      listen_fd_(listen_fd),
      wake_fd_(wake_fd),
      handler_(std::move(handler)) {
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

void ControlServer::Serve() {
  while (true) {
    pollfd fds[2] = {{listen_fd_, POLLIN, 0}, {wake_fd_, POLLIN, 0}};
    const int rc = ::poll(fds, 2, -1);
    if (rc < 0) {
      if (errno == EINTR) continue;
      Log()->error("control socket {}: poll failed: {}", path_.string(), ErrnoText(errno));
      return;
    }
    if (fds[1].revents != 0) return;
    if (fds[0].revents & POLLIN) {
      const int client = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (client < 0) continue;  // EAGAIN or a client that gave up
      ServeClient(client);
      ::close(client);
    }
  }
}

void ControlServer::ServeClient(int fd) {
  const auto command = ReadLine(fd, kClientTimeoutMs);
  std::string reply;
  if (!command.ok()) {
    reply = R"({"ok":false,"error":"no command received"})";
  } else {
    try {
      reply = handler_(*command);
    } catch (const std::exception& e) {
      reply = std::string(R"({"ok":false,"error":"internal error"})");
      Log()->error("control command '{}' failed: {}", *command, e.what());
    }
  }
  reply.push_back('\n');
  WriteAll(fd, reply);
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
  if (!WriteAll(fd, command + "\n")) {
    ::close(fd);
    return MakeError(path.string() + ": sending the command failed");
  }
  auto reply = ReadLine(fd, timeout_ms);
  ::close(fd);
  if (!reply.ok()) return MakeError(path.string() + ": " + reply.error());
  return reply;
}

}  // namespace rigcal::daemon
