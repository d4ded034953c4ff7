// SPDX-License-Identifier: Apache-2.0
#include "web/field_web_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <httplib.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <filesystem>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include "util/log.h"
#include "web/field_page.h"

namespace rigcal::web {
namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

int64_t NowMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// The report is small HTML; anything larger is not ours.
constexpr off_t kMaxReportBytes = 64 << 20;
// A request's head (request line and headers) longer than this is no request
// of the page's.
constexpr size_t kMaxHeadBytes = 16 << 10;

void CloseSocket(int fd) {
  ::shutdown(fd, SHUT_RDWR);
  ::close(fd);
}

// A byte stream over an accepted socket, for cpp-httplib's request parser:
// every wait is bounded by the read/write timeout and the request's deadline.
// A socket's address (getpeername or getsockname): the IP as text and the port.
template <typename Query>
void SocketAddress(int fd, Query query, std::string& ip, int& port) {
  sockaddr_storage addr{};
  socklen_t len = sizeof(addr);
  ip.clear();
  port = 0;
  if (query(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) return;
  char text[INET6_ADDRSTRLEN] = {};
  if (addr.ss_family == AF_INET) {
    const auto* in = reinterpret_cast<const sockaddr_in*>(&addr);
    ::inet_ntop(AF_INET, &in->sin_addr, text, sizeof(text));
    port = ntohs(in->sin_port);
  } else if (addr.ss_family == AF_INET6) {
    const auto* in6 = reinterpret_cast<const sockaddr_in6*>(&addr);
    ::inet_ntop(AF_INET6, &in6->sin6_addr, text, sizeof(text));
    port = ntohs(in6->sin6_port);
  }
  ip = text;
}

class SocketStream final : public httplib::Stream {
 public:
  // `head`: what the waiting room read of the request already, served first.
  SocketStream(int fd, int timeout_ms, int64_t deadline_ms, std::string head)
      : fd_(fd), timeout_ms_(timeout_ms), deadline_ms_(deadline_ms), head_(std::move(head)) {}

  bool is_readable() const override {
    return head_pos_ < head_.size() || begin_ < end_ || Wait(POLLIN);
  }
  bool is_writable() const override { return Wait(POLLOUT); }

  ssize_t read(char* ptr, size_t size) override {
    if (head_pos_ < head_.size()) {
      const size_t n = std::min(size, head_.size() - head_pos_);
      std::memcpy(ptr, head_.data() + head_pos_, n);
      head_pos_ += n;
      return static_cast<ssize_t>(n);
    }
    if (begin_ == end_) {
      // The parser reads its request line a byte at a time: buffer.
      if (!Wait(POLLIN)) return -1;
      const ssize_t n = ::recv(fd_, buffer_, sizeof(buffer_), 0);
      if (n <= 0) return n;
      begin_ = 0;
      end_ = static_cast<size_t>(n);
    }
    const size_t n = std::min(size, end_ - begin_);
    std::memcpy(ptr, buffer_ + begin_, n);
    begin_ += n;
    return static_cast<ssize_t>(n);
  }

  ssize_t write(const char* ptr, size_t size) override {
    if (!Wait(POLLOUT)) return -1;
    return ::send(fd_, ptr, size, MSG_NOSIGNAL);
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    SocketAddress(fd_, ::getpeername, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    SocketAddress(fd_, ::getsockname, ip, port);
  }
  int socket() const override { return fd_; }

 private:
  bool Wait(short events) const {
    while (true) {
      const int64_t left = deadline_ms_ - NowMs();
      if (left <= 0) return false;
      pollfd p{fd_, events, 0};
      const int rc = ::poll(&p, 1, static_cast<int>(std::min<int64_t>(left, timeout_ms_)));
      if (rc < 0 && errno == EINTR) continue;
      return rc > 0 && (p.revents & (events | POLLHUP | POLLERR)) != 0;
    }
  }

  int fd_;
  int timeout_ms_;
  int64_t deadline_ms_;
  char buffer_[4096];
  size_t begin_ = 0, end_ = 0;
  std::string head_;
  size_t head_pos_ = 0;
};

// cpp-httplib hands each accepted socket to its task queue; this one runs the
// task at once on the accepting thread, where HttpServer only admits the
// socket to the waiting room.
class AdmitAtOnce final : public httplib::TaskQueue {
 public:
  void enqueue(std::function<void()> fn) override { fn(); }
  void shutdown() override {}
};

bool SameToken(const std::string& given, const std::string& token) {
  // Compares every byte whatever the first difference: the time taken says
  // nothing about how much of a guess was right.
  unsigned diff = given.size() == token.size() ? 0u : 1u;
  for (size_t i = 0; i < given.size(); ++i) {
    diff |= static_cast<unsigned>(given[i] ^ token[i % std::max<size_t>(token.size(), 1)]);
  }
  return diff == 0;
}

// "localhost:8080" -> "localhost", "[::1]:80" -> "::1".
std::string HostOfHeader(const std::string& host_header) {
  if (!host_header.empty() && host_header.front() == '[') {
    const size_t close = host_header.find(']');
    return close == std::string::npos ? host_header : host_header.substr(1, close - 1);
  }
  return host_header.substr(0, host_header.rfind(':'));
}

// The latest result.json's report.html, if there is one: beside the result
// the source names, else in the calibration directory it names.
std::optional<fs::path> FindReport(const json& status) {
  fs::path result;
  if (status.contains("calibration") && status["calibration"].is_object()) {
    result = status["calibration"].value("result", std::string());
  }
  if (result.empty()) {
    const std::string dir = status.value("calibration_dir", std::string());
    if (dir.empty()) return std::nullopt;
    result = fs::path(dir) / "result.json";
  }
  std::error_code ec;
  if (!fs::is_regular_file(result, ec)) return std::nullopt;
  const fs::path report = result.parent_path() / "report.html";
  if (fs::symlink_status(report, ec).type() != fs::file_type::regular) return std::nullopt;
  return report;
}

// Reads a regular file without following a symlink in its last component.
Expected<std::string> ReadRegularFile(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) return MakeError(path.string() + ": " + std::strerror(errno), errno);
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || st.st_size > kMaxReportBytes) {
    ::close(fd);
    return MakeError(path.string() + ": not a regular file of reasonable size", EINVAL);
  }
  std::string data(static_cast<size_t>(st.st_size), '\0');
  size_t done = 0;
  while (done < data.size()) {
    const ssize_t n = ::read(fd, data.data() + done, data.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    done += static_cast<size_t>(n);
  }
  ::close(fd);
  data.resize(done);
  return data;
}

void SetJson(httplib::Response& res, int status, const std::string& body) {
  res.status = status;
  res.set_content(body, "application/json");
}

void SetError(httplib::Response& res, int status, const std::string& what) {
  SetJson(res, status, json{{"ok", false}, {"error", what}}.dump());
}

constexpr std::string_view kRoutes =
    "GET /, /api/status, /api/cameras/N/preview.jpg, /report; POST /api/trigger, /api/calibrate "
    "(docs/web-api.md)";

// What a request that reached no handler did wrong, in one line. cpp-httplib
// answers 400 both for a method it has no route for and for a POST without
// Content-Length (curl -X POST sends none).
std::string RequestErrorText(const httplib::Request& req, int status) {
  const bool served_method = req.method == "GET" || req.method == "POST" || req.method == "HEAD";
  if ((status == 400 || status == 404) && !served_method) {
    return fmt::format("method {} is not served; this server answers {}", req.method, kRoutes);
  }
  if (status == 404) {
    return fmt::format("not found: {} {}; this server answers {}", req.method, req.path, kRoutes);
  }
  if (status == 413) return "request too large (a POST here needs no body)";
  if (status == 400 && req.method == "POST" && !req.has_header("Content-Length") &&
      !req.has_header("Transfer-Encoding")) {
    return "a POST needs a Content-Length header; send an empty body (curl -X POST -d '' URL)";
  }
  return fmt::format("bad request (HTTP {}); this server answers {}", status, kRoutes);
}

}  // namespace

class FieldWebServer::Impl {
 public:
  Impl(WebOptions options, FieldSource* source) : options_(std::move(options)), source_(source) {}
  ~Impl() { Stop(); }

  Status Start();
  void Stop();
  int port() const { return port_; }
  const WebOptions& options() const { return options_; }

 private:
  // cpp-httplib's server, with the socket handling replaced: the parsing,
  // routing and writing are cpp-httplib's (process_request).
  class HttpServer final : public httplib::Server {
   public:
    explicit HttpServer(Impl* owner) : owner_(owner) {}
    void Answer(int fd, std::string head) {
      SocketStream stream(fd, owner_->options_.read_timeout_ms,
                          NowMs() + owner_->options_.request_deadline_ms, std::move(head));
      bool closed = false;
      process_request(stream, /*close_connection=*/true, closed, nullptr);
    }

   private:
    bool process_and_close_socket(socket_t sock) override {
      owner_->Admit(sock);
      return true;
    }
    Impl* owner_;
  };

  void Routes();
  // Token, Host and Origin checks; true when the request may go on.
  bool Allowed(const httplib::Request& req, httplib::Response& res) const;
  void Admit(int fd);
  void Release(const std::string& peer);  // with mutex_ held
  void WaitingRoom();
  void Work();

  WebOptions options_;
  FieldSource* source_;
  HttpServer server_{this};
  int port_ = 0;
  int epoll_fd_ = -1;
  int wake_fd_ = -1;
  std::thread listener_, waiter_;
  std::vector<std::thread> workers_;

  std::mutex mutex_;
  std::condition_variable ready_cv_;
  // A connection until its request's head (request line and headers) is
  // whole: read here, a little at a time as it comes, so that a client that
  // trickles its headers holds no worker (issue 29, 3: 50 such clients made
  // every status request time out). Workers get whole heads only.
  struct Waiting {
    int64_t since_ms = 0;       // admitted
    int64_t first_byte_ms = 0;  // 0: nothing sent yet
    std::string head;
    std::string peer;  // its address, for the per-client cap
  };
  std::map<int, Waiting> waiting_;                 // socket -> its state
  std::deque<std::pair<int, std::string>> ready_;  // sockets with a whole head, and the head
  std::map<std::string, int> per_peer_;            // connections held per client address
  int answering_ = 0;
  bool stopping_ = false;
};

Status WebOptions::Validate() const {
  if (port < 0 || port > 65535) return MakeError(fmt::format("port {} is out of range", port));
  if (!IsLoopbackHost(host) && token.empty()) {
    return MakeError(fmt::format(
        "{} is not a loopback address: the page can take epochs and start calibrations, so "
        "serving it beyond this machine needs --web-token",
        host));
  }
  if (max_connections_per_client < 1 || head_timeout_ms < 1)
    return MakeError("connections per client and the head timeout must be >= 1");
  if (workers < 1 || max_connections < workers)
    return MakeError("workers and connections must be >= 1");
  return OkStatus();
}

bool IsLoopbackHost(const std::string& host) {
  if (host == "localhost") return true;
  in_addr v4{};
  if (::inet_pton(AF_INET, host.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  in6_addr v6{};
  if (::inet_pton(AF_INET6, host.c_str(), &v6) == 1) return IN6_IS_ADDR_LOOPBACK(&v6);
  return false;
}

Expected<WebOptions> ParseWebAddress(const std::string& address) {
  WebOptions options;
  const size_t colon = address.rfind(':');
  if (colon == std::string::npos || colon + 1 == address.size()) {
    return MakeError(fmt::format("--web '{}': want HOST:PORT (e.g. 127.0.0.1:8080)", address));
  }
  std::string host = address.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    host = host.substr(1, host.size() - 2);
  }
  if (host.empty()) return MakeError(fmt::format("--web '{}': the host is missing", address));
  const std::string port = address.substr(colon + 1);
  if (port.size() > 5 || !std::all_of(port.begin(), port.end(), ::isdigit)) {
    return MakeError(fmt::format("--web '{}': '{}' is not a port number", address, port));
  }
  options.host = host;
  options.port = std::stoi(port);
  if (options.port > 65535) return MakeError(fmt::format("--web '{}': port out of range", address));
  return options;
}

bool FieldWebServer::Impl::Allowed(const httplib::Request& req, httplib::Response& res) const {
  if (!options_.token.empty()) {
    std::string given = req.get_param_value("token");
    const std::string auth = req.get_header_value("Authorization");
    if (given.empty() && auth.rfind("Bearer ", 0) == 0) given = auth.substr(7);
    if (!SameToken(given, options_.token)) {
      res.set_header("WWW-Authenticate", "Bearer");
      SetError(res, 401, "this page needs its token (?token=T or Authorization: Bearer T)");
      return false;
    }
  } else if (!IsLoopbackHost(HostOfHeader(req.get_header_value("Host")))) {
    // A name that resolves to us only by a DNS trick is not ours.
    SetError(res, 403, "the Host header names no loopback host");
    return false;
  }
  const std::string origin = req.get_header_value("Origin");
  if (!origin.empty() && origin != "http://" + req.get_header_value("Host")) {
    SetError(res, 403, "a page of another origin may not use this one");
    return false;
  }
  return true;
}

void FieldWebServer::Impl::Routes() {
  server_.set_payload_max_length(options_.max_body_bytes);
  server_.set_read_timeout(options_.read_timeout_ms / 1000,
                           (options_.read_timeout_ms % 1000) * 1000);
  server_.new_task_queue = [] { return new AdmitAtOnce; };
  server_.set_default_headers({
      {"Cache-Control", "no-store"},
      {"X-Content-Type-Options", "nosniff"},
      {"X-Frame-Options", "SAMEORIGIN"},
      {"Referrer-Policy", "no-referrer"},
  });
  server_.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    return Allowed(req, res) ? httplib::Server::HandlerResponse::Unhandled
                             : httplib::Server::HandlerResponse::Handled;
  });
  server_.set_exception_handler([](const httplib::Request&, httplib::Response& res,
                                   std::exception_ptr) { SetError(res, 500, "internal error"); });
  server_.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
    if (!res.body.empty()) return;
    SetError(res, res.status, RequestErrorText(req, res.status));
  });

  server_.Get("/", [](const httplib::Request&, httplib::Response& res) {
    res.set_header("Content-Security-Policy",
                   "default-src 'self'; img-src 'self'; style-src 'unsafe-inline'; "
                   "script-src 'unsafe-inline'; frame-src 'self'; frame-ancestors 'self'");
    res.set_content(FieldPageHtml(), "text/html; charset=utf-8");
  });
  server_.Get("/api/status", [this](const httplib::Request&, httplib::Response& res) {
    auto text = source_->Status();
    if (!text.ok()) return SetError(res, 503, text.error());
    json status = json::parse(*text, nullptr, /*allow_exceptions=*/false);
    if (status.is_discarded()) return SetError(res, 502, "the source's status is not JSON");
    if (FindReport(status)) status["report"] = "/report";
    SetJson(res, 200, status.dump(-1, ' ', false, json::error_handler_t::replace));
  });
  server_.Get(R"(/api/cameras/(\d{1,4})/preview\.jpg)",
              [this](const httplib::Request& req, httplib::Response& res) {
                auto jpeg = source_->PreviewJpeg(std::stoi(req.matches[1].str()));
                if (!jpeg.ok()) {
                  return SetError(res, jpeg.error_code() == ENOENT ? 404 : 503, jpeg.error());
                }
                res.set_content(std::move(*jpeg), "image/jpeg");
              });
  server_.Get("/report", [this](const httplib::Request&, httplib::Response& res) {
    auto text = source_->Status();
    if (!text.ok()) return SetError(res, 503, text.error());
    const auto report = FindReport(json::parse(*text, nullptr, false));
    if (!report) return SetError(res, 404, "no report beside the latest result.json");
    auto html = ReadRegularFile(*report);
    if (!html.ok()) return SetError(res, 404, "the report cannot be read");
    res.set_content(std::move(*html), "text/html; charset=utf-8");
  });
  auto post = [](Expected<std::string> (FieldSource::*action)(), FieldSource* source) {
    return [action, source](const httplib::Request&, httplib::Response& res) {
      auto reply = (source->*action)();
      if (!reply.ok()) return SetError(res, 503, reply.error());
      const json parsed = json::parse(*reply, nullptr, false);
      const bool ok = parsed.is_object() && parsed.value("ok", false);
      SetJson(res, ok ? 200 : 409, *reply);
    };
  };
  server_.Post("/api/trigger", post(&FieldSource::Trigger, source_));
  server_.Post("/api/calibrate", post(&FieldSource::Calibrate, source_));
}

Status FieldWebServer::Impl::Start() {
  if (const Status why = options_.Validate(); !why.ok()) return MakeError("--web: " + why.error());
  Routes();
  if (options_.port == 0) {
    port_ = server_.bind_to_any_port(options_.host);
    if (port_ < 0) port_ = 0;
  } else if (server_.bind_to_port(options_.host, options_.port)) {
    port_ = options_.port;
  }
  if (port_ == 0) {
    return MakeError(fmt::format("--web: cannot listen on {}:{} ({})", options_.host, options_.port,
                                 std::strerror(errno)));
  }
  epoll_fd_ = ::epoll_create1(EPOLL_CLOEXEC);
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (epoll_fd_ < 0 || wake_fd_ < 0)
    return MakeError("--web: epoll: " + std::string(strerror(errno)));
  epoll_event wake{};
  wake.events = EPOLLIN;
  wake.data.fd = wake_fd_;
  ::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, wake_fd_, &wake);
  waiter_ = std::thread([this] { WaitingRoom(); });
  for (int i = 0; i < options_.workers; ++i) workers_.emplace_back([this] { Work(); });
  listener_ = std::thread([this] { server_.listen_after_bind(); });
  return OkStatus();
}

void FieldWebServer::Impl::Stop() {
  if (listener_.joinable()) {
    server_.stop();
    listener_.join();
  }
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  ready_cv_.notify_all();
  if (wake_fd_ >= 0) {
    const uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof(one));
  }
  if (waiter_.joinable()) waiter_.join();
  for (std::thread& t : workers_) t.join();
  workers_.clear();
  std::lock_guard lock(mutex_);
  for (const auto& [fd, w] : waiting_) CloseSocket(fd);
  for (const auto& [fd, head] : ready_) CloseSocket(fd);
  per_peer_.clear();
  waiting_.clear();
  ready_.clear();
  if (epoll_fd_ >= 0) ::close(epoll_fd_);
  if (wake_fd_ >= 0) ::close(wake_fd_);
  epoll_fd_ = wake_fd_ = -1;
}

std::string PeerOf(int fd) {
  std::string ip;
  int port = 0;
  SocketAddress(fd, ::getpeername, ip, port);
  return ip;
}

void FieldWebServer::Impl::Admit(int fd) {
  std::lock_guard lock(mutex_);
  const size_t held = waiting_.size() + ready_.size() + static_cast<size_t>(answering_);
  const std::string peer = PeerOf(fd);
  if (stopping_ || held >= static_cast<size_t>(options_.max_connections) ||
      per_peer_[peer] >= options_.max_connections_per_client) {
    CloseSocket(fd);
    return;
  }
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
  epoll_event ev{};
  ev.events = EPOLLIN | EPOLLRDHUP | EPOLLONESHOT;
  ev.data.fd = fd;
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &ev) != 0) {
    CloseSocket(fd);
    return;
  }
  waiting_[fd] = Waiting{NowMs(), 0, {}, peer};
  ++per_peer_[peer];
}

void FieldWebServer::Impl::Release(const std::string& peer) {
  if (const auto it = per_peer_.find(peer); it != per_peer_.end() && --it->second <= 0)
    per_peer_.erase(it);
}

void FieldWebServer::Impl::WaitingRoom() {
  epoll_event events[64];
  while (true) {
    const int n = ::epoll_wait(epoll_fd_, events, 64, 250);
    std::lock_guard lock(mutex_);
    if (stopping_) return;
    const int64_t now = NowMs();
    const auto drop = [&](std::map<int, Waiting>::iterator it) {
      ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, it->first, nullptr);
      CloseSocket(it->first);
      Release(it->second.peer);
      return waiting_.erase(it);
    };
    for (int i = 0; i < n; ++i) {
      const int fd = events[i].data.fd;
      if (fd == wake_fd_) continue;
      const auto it = waiting_.find(fd);
      if (it == waiting_.end()) continue;
      Waiting& w = it->second;
      // What has come of the head; a peer that hung up before asking
      // anything gets nothing.
      bool closed = (events[i].events & EPOLLIN) == 0;
      // Whole: its end seen, or longer than any head of the page's (the
      // worker's parser then answers 414 or 431, as for any request).
      bool whole = false;
      char chunk[4096];
      while (!closed && !whole) {
        const ssize_t got = ::recv(fd, chunk, sizeof(chunk), 0);
        if (got > 0) {
          if (w.first_byte_ms == 0) w.first_byte_ms = now;
          const size_t from = w.head.size() < 3 ? 0 : w.head.size() - 3;
          w.head.append(chunk, static_cast<size_t>(got));
          whole =
              w.head.find("\r\n\r\n", from) != std::string::npos || w.head.size() > kMaxHeadBytes;
          continue;
        }
        if (got < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
        if (got < 0 && errno == EINTR) continue;
        closed = true;
      }
      if (closed) {
        drop(it);
        continue;
      }
      if (!whole) {
        epoll_event ev{};
        ev.events = EPOLLIN | EPOLLRDHUP | EPOLLONESHOT;
        ev.data.fd = fd;
        if (::epoll_ctl(epoll_fd_, EPOLL_CTL_MOD, fd, &ev) != 0) drop(it);
        continue;
      }
      ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, fd, nullptr);
      ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
      ready_.emplace_back(fd, std::move(w.head));
      Release(w.peer);
      waiting_.erase(it);
      ready_cv_.notify_one();
    }
    // Idle ones, and ones whose head takes too long to come.
    for (auto it = waiting_.begin(); it != waiting_.end();) {
      const Waiting& w = it->second;
      const bool idle = w.first_byte_ms == 0 && now - w.since_ms >= options_.idle_timeout_ms;
      const bool slow = w.first_byte_ms != 0 && now - w.first_byte_ms >= options_.head_timeout_ms;
      it = idle || slow ? drop(it) : std::next(it);
    }
  }
}

void FieldWebServer::Impl::Work() {
  while (true) {
    int fd = -1;
    std::string head;
    {
      std::unique_lock lock(mutex_);
      ready_cv_.wait(lock, [this] { return stopping_ || !ready_.empty(); });
      if (stopping_) return;
      fd = ready_.front().first;
      head = std::move(ready_.front().second);
      ready_.pop_front();
      ++answering_;
    }
    try {
      server_.Answer(fd, std::move(head));
    } catch (const std::exception& e) {
      Log()->warn("web: request failed: {}", e.what());
    }
    CloseSocket(fd);
    std::lock_guard lock(mutex_);
    --answering_;
  }
}

FieldWebServer::FieldWebServer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
FieldWebServer::~FieldWebServer() = default;

Expected<std::unique_ptr<FieldWebServer>> FieldWebServer::Start(WebOptions options,
                                                                FieldSource* source) {
  auto impl = std::make_unique<Impl>(std::move(options), source);
  if (Status st = impl->Start(); !st.ok()) return st.failure();
  return std::unique_ptr<FieldWebServer>(new FieldWebServer(std::move(impl)));
}

int FieldWebServer::port() const { return impl_->port(); }

std::string FieldWebServer::url() const {
  const WebOptions& o = impl_->options();
  const std::string host = o.host.find(':') != std::string::npos ? "[" + o.host + "]" : o.host;
  std::string url = fmt::format("http://{}:{}/", host, impl_->port());
  if (!o.token.empty()) url += "?token=" + o.token;
  return url;
}

}  // namespace rigcal::web
