// SPDX-License-Identifier: Apache-2.0
#include "web/field_web_server.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "tests/testing/test_directory.h"

namespace rigcal::web {
namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

constexpr const char* kSecret = "SECRET-CONTENT-4711";

// A source with fixed answers that counts what it is asked.
class FakeSource final : public FieldSource {
 public:
  Expected<std::string> Status() override {
    json s = {{"ok", true}, {"epochs", 3}, {"cameras", json::array({{{"index", 0}}})}};
    if (!calibration_dir.empty()) s["calibration_dir"] = calibration_dir.string();
    return s.dump();
  }
  Expected<std::string> PreviewJpeg(int index) override {
    if (index != 0) return MakeError("no such camera", ENOENT);
    return std::string("\xff\xd8jpeg\xff\xd9");
  }
  Expected<std::string> Trigger() override {
    ++triggers;
    return std::string(R"({"ok":true,"epoch":"e1"})");
  }
  Expected<std::string> Calibrate() override { return std::string(R"({"ok":false,"error":"no"})"); }

  fs::path calibration_dir;
  std::atomic<int> triggers{0};
};

int Connect(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// Reads until the peer closes or `timeout_ms` passes.
std::string ReadAll(int fd, int timeout_ms) {
  std::string out;
  char buf[4096];
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (std::chrono::steady_clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 100) <= 0) continue;
    const ssize_t n = ::recv(fd, buf, sizeof(buf), 0);
    if (n <= 0) break;
    out.append(buf, static_cast<size_t>(n));
  }
  return out;
}

// Sends `request` as it is (no client normalises the path) and returns the
// whole response.
std::string Raw(int port, const std::string& request) {
  const int fd = Connect(port);
  if (fd < 0) return "connect failed";
  ::send(fd, request.data(), request.size(), MSG_NOSIGNAL);
  std::string response = ReadAll(fd, 20000);
  ::close(fd);
  return response;
}

std::string Get(int port, const std::string& target, const std::string& extra = "") {
  return Raw(port, "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n" + extra + "\r\n");
}

int StatusCode(const std::string& response) {
  if (response.rfind("HTTP/1.1 ", 0) != 0) return -1;
  return std::stoi(response.substr(9, 3));
}

std::string Body(const std::string& response) {
  const size_t at = response.find("\r\n\r\n");
  return at == std::string::npos ? std::string() : response.substr(at + 4);
}

// Whether the server closed `fd` (an orderly close, or a reset after data it
// did not read); false while it is open with nothing to read.
bool ClosedByPeer(int fd) {
  char c;
  const ssize_t n = ::recv(fd, &c, 1, MSG_DONTWAIT);
  return n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR);
}

// How many of `fds` the server has closed, once `want` are or `within` has
// passed.
int CountClosedByPeer(const std::vector<int>& fds, int want, std::chrono::seconds within) {
  const auto deadline = std::chrono::steady_clock::now() + within;
  std::vector<bool> seen(fds.size(), false);
  int closed = 0;
  while (closed < want && std::chrono::steady_clock::now() < deadline) {
    for (size_t i = 0; i < fds.size(); ++i) {
      if (fds[i] >= 0 && !seen[i] && ClosedByPeer(fds[i])) {
        seen[i] = true;
        ++closed;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return closed;
}

// A status request is answered, within 8 s; the time is printed with
// `beside`, what else the server holds. Here it takes about 1 ms; on a
// loaded machine a connect whose SYN met a full listen backlog is retried
// after 1 s, then 3 s more, which a bound of 3 s would have failed on. A
// server whose workers the other clients hold answers after minutes, or
// never.
constexpr double kStatusWithinSeconds = 8.0;
void ExpectStatusAnsweredAtOnce(int port, const char* beside) {
  const auto start = std::chrono::steady_clock::now();
  const std::string status = Get(port, "/api/status");
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(StatusCode(status), 200) << status;
  EXPECT_LT(seconds, kStatusWithinSeconds);
  std::printf("status with %s: %.1f ms\n", beside, seconds * 1e3);
}

// True once a status request is answered (within 10 s).
bool WaitForStatus(int port) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < deadline) {
    if (StatusCode(Get(port, "/api/status")) == 200) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

class FieldWebServerTest : public ::testing::Test {
 protected:
  std::unique_ptr<FieldWebServer> Serve(WebOptions options = {}) {
    options.port = 0;
    auto server = FieldWebServer::Start(options, &source_);
    EXPECT_TRUE(server.ok()) << (server.ok() ? "" : server.error());
    return server.ok() ? std::move(*server) : nullptr;
  }

  FakeSource source_;
  testing::TestDirectory dir_{"web"};
};

TEST(WebAddressTest, ParsesHostAndPort) {
  auto a = ParseWebAddress("127.0.0.1:8080");
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(a->host, "127.0.0.1");
  EXPECT_EQ(a->port, 8080);
  auto b = ParseWebAddress("[::1]:0");
  ASSERT_TRUE(b.ok());
  EXPECT_EQ(b->host, "::1");
  EXPECT_FALSE(ParseWebAddress("8080").ok());
  EXPECT_FALSE(ParseWebAddress("localhost:http").ok());
  EXPECT_FALSE(ParseWebAddress(":8080").ok());
  EXPECT_FALSE(ParseWebAddress("h:70000").ok());
}

TEST(WebAddressTest, LoopbackHosts) {
  EXPECT_TRUE(IsLoopbackHost("127.0.0.1"));
  EXPECT_TRUE(IsLoopbackHost("127.1.2.3"));
  EXPECT_TRUE(IsLoopbackHost("::1"));
  EXPECT_TRUE(IsLoopbackHost("localhost"));
  EXPECT_FALSE(IsLoopbackHost("0.0.0.0"));
  EXPECT_FALSE(IsLoopbackHost("192.168.1.2"));
  EXPECT_FALSE(IsLoopbackHost("::"));
  EXPECT_FALSE(IsLoopbackHost("rig.example.org"));
}

TEST_F(FieldWebServerTest, NonLoopbackIsRefusedWithoutAToken) {
  WebOptions options;
  options.host = "0.0.0.0";
  options.port = 0;
  auto refused = FieldWebServer::Start(options, &source_);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("--web-token"), std::string::npos) << refused.error();
  options.token = "t0ken";
  auto served = FieldWebServer::Start(options, &source_);
  ASSERT_TRUE(served.ok()) << served.error();
  EXPECT_EQ(StatusCode(Get((*served)->port(), "/api/status")), 401);
}

// Issue 32: a bodiless POST got a bare "HTTP 400". Each bad request says
// what is wrong and what the server answers, in the JSON error.
TEST_F(FieldWebServerTest, BadRequestsSayWhatIsWrong) {
  auto server = Serve();
  ASSERT_TRUE(server);
  auto error_of = [](const std::string& response) {
    return json::parse(Body(response), nullptr, false).value("error", std::string());
  };
  const std::string bodiless =
      Raw(server->port(), "POST /api/trigger HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n");
  EXPECT_EQ(StatusCode(bodiless), 400) << bodiless;
  EXPECT_NE(error_of(bodiless).find("a POST needs a Content-Length header"), std::string::npos)
      << bodiless;
  EXPECT_EQ(source_.triggers, 0);
  const std::string put = Raw(server->port(),
                              "PUT /api/trigger HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                              "Content-Length: 0\r\n\r\n");
  EXPECT_NE(error_of(put).find("method PUT is not served; this server answers GET /"),
            std::string::npos)
      << put;
  const std::string missing = Get(server->port(), "/api/nothing");
  EXPECT_EQ(StatusCode(missing), 404);
  EXPECT_NE(error_of(missing).find("not found: GET /api/nothing; this server answers"),
            std::string::npos)
      << missing;
}

TEST_F(FieldWebServerTest, ServesThePageStatusAndPreview) {
  auto server = Serve();
  ASSERT_TRUE(server);
  const std::string page = Get(server->port(), "/");
  EXPECT_EQ(StatusCode(page), 200);
  EXPECT_NE(page.find("Take epoch"), std::string::npos);
  EXPECT_NE(page.find("Content-Security-Policy"), std::string::npos);
  const std::string status = Get(server->port(), "/api/status");
  ASSERT_EQ(StatusCode(status), 200) << status;
  EXPECT_EQ(json::parse(Body(status)).value("epochs", 0), 3);
  const std::string preview = Get(server->port(), "/api/cameras/0/preview.jpg");
  EXPECT_EQ(StatusCode(preview), 200);
  EXPECT_NE(preview.find("Content-Type: image/jpeg"), std::string::npos);
  EXPECT_EQ(StatusCode(Get(server->port(), "/api/cameras/7/preview.jpg")), 404);
  EXPECT_EQ(StatusCode(Get(server->port(), "/api/cameras/x/preview.jpg")), 404);
}

TEST_F(FieldWebServerTest, TriggerIsAPost) {
  auto server = Serve();
  ASSERT_TRUE(server);
  EXPECT_EQ(StatusCode(Get(server->port(), "/api/trigger")), 404);
  EXPECT_EQ(source_.triggers, 0);
  const std::string reply = Raw(server->port(),
                                "POST /api/trigger HTTP/1.1\r\nHost: localhost:1\r\n"
                                "Content-Length: 0\r\n\r\n");
  EXPECT_EQ(StatusCode(reply), 200) << reply;
  EXPECT_EQ(source_.triggers, 1);
  // A refused command is a conflict, with the source's reason.
  const std::string cal = Raw(server->port(),
                              "POST /api/calibrate HTTP/1.1\r\nHost: 127.0.0.1\r\n"
                              "Content-Length: 0\r\n\r\n");
  EXPECT_EQ(StatusCode(cal), 409) << cal;
}

TEST_F(FieldWebServerTest, EveryRequestCarriesTheToken) {
  WebOptions options;
  options.token = "s3cret-token";
  auto server = Serve(options);
  ASSERT_TRUE(server);
  const int port = server->port();
  EXPECT_EQ(StatusCode(Get(port, "/")), 401);
  EXPECT_EQ(StatusCode(Get(port, "/api/status")), 401);
  EXPECT_EQ(StatusCode(Get(port, "/api/cameras/0/preview.jpg")), 401);
  EXPECT_EQ(StatusCode(Get(port, "/api/status?token=s3cret-tokeN")), 401);
  EXPECT_EQ(StatusCode(Get(port, "/api/status?token=s3cret")), 401);
  EXPECT_EQ(StatusCode(Get(port, "/api/status", "Authorization: Bearer wrong\r\n")), 401);
  EXPECT_EQ(StatusCode(Raw(port,
                           "POST /api/trigger HTTP/1.1\r\nHost: x\r\n"
                           "Content-Length: 0\r\n\r\n")),
            401);
  EXPECT_EQ(source_.triggers, 0);
  EXPECT_EQ(StatusCode(Get(port, "/?token=s3cret-token")), 200);
  EXPECT_EQ(StatusCode(Get(port, "/api/status?token=s3cret-token")), 200);
  EXPECT_EQ(StatusCode(Get(port, "/api/status", "Authorization: Bearer s3cret-token\r\n")), 200);
  EXPECT_NE(server->url().find("?token=s3cret-token"), std::string::npos);
}

TEST_F(FieldWebServerTest, ForeignHostAndOriginAreRefused) {
  auto server = Serve();
  ASSERT_TRUE(server);
  const int port = server->port();
  // A DNS name rebound to 127.0.0.1 by another site's page.
  EXPECT_EQ(StatusCode(Raw(port, "GET /api/status HTTP/1.1\r\nHost: evil.example:80\r\n\r\n")),
            403);
  EXPECT_EQ(
      StatusCode(Raw(port, "POST /api/trigger HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
                               "\r\nOrigin: http://evil.example\r\n"
                               "Content-Length: 0\r\n\r\n")),
      403);
  EXPECT_EQ(source_.triggers, 0);
  EXPECT_EQ(StatusCode(Raw(port, "GET /api/status HTTP/1.1\r\nHost: [::1]:80\r\n\r\n")), 200);
}

TEST_F(FieldWebServerTest, NoPathReachesOtherFiles) {
  const fs::path secret = dir_.path() / "secret.txt";
  std::ofstream(secret) << kSecret;
  const fs::path cal = dir_.path() / "calibration";
  fs::create_directories(cal);
  std::ofstream(cal / "result.json") << "{}";
  fs::create_symlink(secret, cal / "report.html");
  source_.calibration_dir = cal;
  auto server = Serve();
  ASSERT_TRUE(server);
  const int port = server->port();
  const std::string s = secret.string();
  const std::vector<std::string> targets = {
      "/../../../../../../.." + s,
      "/%2e%2e/%2e%2e/%2e%2e/%2e%2e/%2e%2e/%2e%2e" + s,
      "/%2E%2E%2F%2E%2E%2F%2E%2E%2F%2E%2E%2F%2E%2E" + s,
      "/api/cameras/0/../../../../../.." + s,
      "/api/cameras/0/preview.jpg/../../../../../../.." + s,
      "/report/../../../../../.." + s,
      "/report/%2e%2e/secret.txt",
      "/report?path=" + s,
      s,
      "/" + s,
      "//" + s,
      "http://127.0.0.1" + s,
      "/./" + s,
      "/calibration/report.html",
      "/secret.txt",
      "/report",  // a symlink, even beside result.json
  };
  for (const std::string& target : targets) {
    const std::string response = Get(port, target);
    const int code = StatusCode(response);
    EXPECT_TRUE(code == 404 || code == 400) << target << " -> " << response;
    EXPECT_EQ(response.find(kSecret), std::string::npos) << target;
  }
  EXPECT_FALSE(json::parse(Body(Get(port, "/api/status"))).contains("report"));
}

TEST_F(FieldWebServerTest, ServesTheReportBesideTheLatestResult) {
  const fs::path cal = dir_.path() / "calibration";
  fs::create_directories(cal);
  source_.calibration_dir = cal;
  auto server = Serve();
  ASSERT_TRUE(server);
  std::ofstream(cal / "report.html") << "<html>the report</html>";
  // No result.json: no report (it would be a stale one).
  EXPECT_EQ(StatusCode(Get(server->port(), "/report")), 404);
  std::ofstream(cal / "result.json") << "{}";
  const std::string status = Body(Get(server->port(), "/api/status"));
  EXPECT_EQ(json::parse(status).value("report", ""), "/report");
  const std::string report = Get(server->port(), "/report");
  EXPECT_EQ(StatusCode(report), 200);
  EXPECT_NE(report.find("the report"), std::string::npos);
}

TEST_F(FieldWebServerTest, RequestSizeIsBounded) {
  auto server = Serve();
  ASSERT_TRUE(server);
  const std::string body(1 << 20, 'x');
  const std::string big =
      Raw(server->port(), "POST /api/trigger HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: " +
                              std::to_string(body.size()) + "\r\n\r\n" + body);
  EXPECT_EQ(StatusCode(big), 413) << big.substr(0, 200);
  EXPECT_EQ(source_.triggers, 0);
  const std::string long_uri = Get(server->port(), "/api/status?x=" + std::string(20000, 'a'));
  EXPECT_GE(StatusCode(long_uri), 400) << long_uri.substr(0, 200);
  const std::string header =
      Get(server->port(), "/api/status", "X-Big: " + std::string(20000, 'b') + "\r\n");
  EXPECT_NE(StatusCode(header), 200) << header.substr(0, 200);
}

// Idle clients hold no worker: with 50 connections open that send nothing
// (and an idle timeout of a minute, so none is dropped meanwhile), a status
// request is answered at once. The bound is generous for a loaded machine;
// a server whose workers wait on idle sockets answers after the idle
// timeout, or never.
TEST_F(FieldWebServerTest, IdleConnectionsHoldNoWorker) {
  WebOptions options;
  options.workers = 2;
  options.max_connections = 60;
  options.max_connections_per_client = 60;  // the bound in all, here; all are 127.0.0.1
  options.idle_timeout_ms = 60000;
  auto server = Serve(options);
  ASSERT_TRUE(server);
  std::vector<int> idle;
  for (int i = 0; i < 50; ++i) {
    const int fd = Connect(server->port());
    ASSERT_GE(fd, 0);
    idle.push_back(fd);
  }
  // A half-sent request too: it holds one worker until its read timeout.
  const std::string partial = "GET /api/status HTTP/1.1\r\nHo";
  ::send(idle.back(), partial.data(), partial.size(), MSG_NOSIGNAL);
  ExpectStatusAnsweredAtOnce(server->port(), "50 idle connections open");

  // The connection count is bounded: beyond 60 held, new ones are closed.
  std::vector<int> extra;
  for (int i = 0; i < 20; ++i) extra.push_back(Connect(server->port()));
  std::vector<pollfd> polls;
  int closed = 0;
  for (const int fd : extra) {
    if (fd < 0) {
      ++closed;
    } else {
      polls.push_back({fd, POLLIN, 0});
    }
  }
  // Those closed on arrival show it soon; the others stay silent.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  // 20 more than the 50 held (or 49, once the half-sent request timed out)
  // against a bound of 60: 9 or 10 are closed; without a bound, none.
  while (closed < 9 && std::chrono::steady_clock::now() < deadline) {
    ::poll(polls.data(), polls.size(), 200);
    for (pollfd& p : polls) {
      char c;
      if (p.fd >= 0 && p.revents != 0 && ::recv(p.fd, &c, 1, MSG_DONTWAIT) <= 0) {
        ++closed;
        ::close(p.fd);
        p.fd = -1;  // poll ignores it from now on
      }
    }
  }
  for (const pollfd& p : polls) {
    if (p.fd >= 0) ::close(p.fd);
  }
  EXPECT_GE(closed, 9);
  for (const int fd : idle) ::close(fd);
}

// Issue 29, 3: clients that send a request line and then trickle header
// lines, without a token, held the workers: 50 of them made every status
// request time out. Heads are now read in the waiting room as they come,
// workers get whole heads only, and a head that takes longer than
// head_timeout_ms from its first byte is dropped. The bounds are generous
// for a loaded machine; the old server answered after 50 / workers x the
// request deadline (minutes), or never.
TEST_F(FieldWebServerTest, ClientsTricklingTheirHeadersHoldNoWorker) {
  WebOptions options;
  options.workers = 2;
  options.max_connections = 80;
  options.max_connections_per_client = 80;
  options.head_timeout_ms = 2000;
  auto server = Serve(options);
  ASSERT_TRUE(server);
  std::vector<int> slow;
  for (int i = 0; i < 50; ++i) {
    const int fd = Connect(server->port());
    ASSERT_GE(fd, 0);
    const std::string line = "GET /api/status HTTP/1.1\r\nX-Slow: 1\r\n";
    ::send(fd, line.data(), line.size(), MSG_NOSIGNAL);
    slow.push_back(fd);
  }
  std::atomic<bool> trickling{true};
  std::thread trickle([&] {
    while (trickling) {
      for (const int fd : slow) ::send(fd, "X", 1, MSG_NOSIGNAL | MSG_DONTWAIT);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
  });
  ExpectStatusAnsweredAtOnce(server->port(), "50 clients trickling their headers");
  // The trickling ones are closed once their head is 2 s late, not served.
  const int closed = CountClosedByPeer(slow, 50, std::chrono::seconds(60));
  trickling = false;
  trickle.join();
  EXPECT_EQ(closed, 50);
  for (const int fd : slow) ::close(fd);
}

// One client (by address) holds at most max_connections_per_client of the
// waiting connections; beyond them its new ones are closed on arrival.
TEST_F(FieldWebServerTest, OneClientCannotHoldEveryConnection) {
  WebOptions options;
  options.max_connections_per_client = 4;
  options.idle_timeout_ms = 60000;
  auto server = Serve(options);
  ASSERT_TRUE(server);
  std::vector<int> held;
  for (int i = 0; i < 6; ++i) held.push_back(Connect(server->port()));
  EXPECT_EQ(CountClosedByPeer(held, 2, std::chrono::seconds(30)), 2);
  for (const int fd : held) ::close(fd);
  // Once they are gone, the client is served again.
  EXPECT_TRUE(WaitForStatus(server->port()));
}

TEST_F(FieldWebServerTest, IdleConnectionsAreClosedAfterTheTimeout) {
  WebOptions options;
  options.idle_timeout_ms = 300;
  auto server = Serve(options);
  ASSERT_TRUE(server);
  const int fd = Connect(server->port());
  ASSERT_GE(fd, 0);
  // Closed by the server: the read sees the end, well before our 20 s.
  EXPECT_EQ(ReadAll(fd, 20000), "");
  ::close(fd);
  EXPECT_EQ(StatusCode(Get(server->port(), "/api/status")), 200);
}

}  // namespace
}  // namespace rigcal::web
