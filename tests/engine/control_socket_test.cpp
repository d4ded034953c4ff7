// SPDX-License-Identifier: Apache-2.0
#include "engine/control_socket.h"

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace rigcal::engine {
namespace {

namespace fs = std::filesystem;

fs::path SocketPath(const std::string& name) {
  return fs::temp_directory_path() /
         ("rigcal_" + name + "_" + std::to_string(::getpid()) + ".sock");
}

TEST(ControlSocket, AnswersCommandsAndIsGroupOnly) {
  const fs::path path = SocketPath("answers");
  std::atomic<int> triggers{0};
  auto server = ControlServer::Listen(path, [&](const std::string& command) -> std::string {
    if (command == "trigger") {
      ++triggers;
      return R"({"ok":true})";
    }
    if (command == "boom") throw std::runtime_error("handler failed");
    return R"({"ok":false,"error":"unknown command"})";
  });
  ASSERT_TRUE(server.ok()) << server.error();

  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0660u);

  for (int i = 0; i < 3; ++i) {
    const auto reply = SendControlCommand(path, "trigger");
    ASSERT_TRUE(reply.ok()) << reply.error();
    EXPECT_EQ(*reply, R"({"ok":true})");
  }
  EXPECT_EQ(triggers.load(), 3);
  const auto unknown = SendControlCommand(path, "dance");
  ASSERT_TRUE(unknown.ok());
  EXPECT_NE(unknown->find("unknown command"), std::string::npos);
  const auto failed = SendControlCommand(path, "boom");
  ASSERT_TRUE(failed.ok());
  EXPECT_NE(failed->find("internal error"), std::string::npos);

  server->reset();
  EXPECT_FALSE(fs::exists(path));
}

TEST(ControlSocket, NotRunningIsSaidPlainly) {
  const auto reply = SendControlCommand(SocketPath("absent"), "status");
  ASSERT_FALSE(reply.ok());
  EXPECT_NE(reply.error().find("rigcald is not running"), std::string::npos) << reply.error();
}

TEST(ControlSocket, ReplacesAStaleSocketButNotALiveOne) {
  const fs::path path = SocketPath("stale");
  {
    // A socket file nobody listens on, as a crash leaves it.
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path.c_str());
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
    ::close(fd);
  }
  auto first = ControlServer::Listen(path, [](const std::string&) { return std::string("1"); });
  ASSERT_TRUE(first.ok()) << first.error();
  auto second = ControlServer::Listen(path, [](const std::string&) { return std::string("2"); });
  ASSERT_FALSE(second.ok());
  EXPECT_NE(second.error().find("another daemon"), std::string::npos);
  EXPECT_EQ(*SendControlCommand(path, "x"), "1");
}

TEST(ControlSocket, RefusesToReplaceARegularFile) {
  const fs::path path = SocketPath("regular");
  std::ofstream(path) << "precious";
  auto server = ControlServer::Listen(path, [](const std::string&) { return std::string(); });
  ASSERT_FALSE(server.ok());
  EXPECT_NE(server.error().find("not a socket"), std::string::npos);
  std::ifstream in(path);
  std::string content;
  in >> content;
  EXPECT_EQ(content, "precious");
  fs::remove(path);
}

TEST(ControlSocket, SilentClientDoesNotBlockOthers) {
  const fs::path path = SocketPath("silent");
  auto server = ControlServer::Listen(path, [](const std::string& c) { return "got " + c; });
  ASSERT_TRUE(server.ok());
  const int silent = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path.c_str());
  ASSERT_EQ(::connect(silent, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  const auto reply = SendControlCommand(path, "status");
  ::close(silent);
  ASSERT_TRUE(reply.ok()) << reply.error();
  EXPECT_EQ(*reply, "got status");
}

int ConnectSilently(const fs::path& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path.c_str());
  EXPECT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  return fd;
}

// Issue 16, item 7: clients were served one at a time, 2 s each; eight that
// said nothing delayed `rigcal status` by 16 s. With an idle deadline of an
// hour, a status asked while 50 silent clients are connected is answered
// only if they are served side by side; and they are all still waiting.
TEST(ControlSocket, StatusIsAnsweredWhileFiftyIdleClientsAreConnected) {
  const fs::path path = SocketPath("fifty");
  auto server = ControlServer::Listen(
      path, [](const std::string& c) { return "got " + c; }, /*client_timeout_ms=*/3600 * 1000);
  ASSERT_TRUE(server.ok()) << server.error();
  std::vector<int> idle;
  for (int i = 0; i < 50; ++i) idle.push_back(ConnectSilently(path));
  const auto started = std::chrono::steady_clock::now();
  const auto reply = SendControlCommand(path, "status", /*timeout_ms=*/60000);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  ASSERT_TRUE(reply.ok()) << reply.error();
  EXPECT_EQ(*reply, "got status");
  EXPECT_LT(seconds, 1.0);  // the issue's bound
  ::testing::Test::RecordProperty("status_seconds_with_50_idle", std::to_string(seconds));
  for (const int fd : idle) {
    char c;
    EXPECT_EQ(::recv(fd, &c, 1, 0), -1);  // no reply yet: still connected, waiting
    EXPECT_TRUE(errno == EAGAIN || errno == EWOULDBLOCK);
    ::close(fd);
  }
}

// Issue 16, item 8: raw control bytes were echoed into replies and logs.
TEST(ControlSocket, ControlBytesAreRefusedBeforeTheHandler) {
  const fs::path path = SocketPath("ctrl");
  std::atomic<int> calls{0};
  auto server = ControlServer::Listen(path, [&](const std::string& c) {
    ++calls;
    return "got " + c;
  });
  ASSERT_TRUE(server.ok());
  const auto escape = SendControlCommand(path, "st\x1b[2Jatus");
  ASSERT_TRUE(escape.ok()) << escape.error();
  EXPECT_EQ(*escape, R"({"ok":false,"error":"the command holds control or non-ASCII bytes"})");
  EXPECT_EQ(calls.load(), 0);
  const auto crlf = SendControlCommand(path, "status\r");
  ASSERT_TRUE(crlf.ok());
  EXPECT_EQ(*crlf, "got status");
}

// One client of the churn test: connects, sends `payload`, half-closes, and
// returns everything the server sent until it closed.
std::string Exchange(const fs::path& path, const std::string& payload) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::snprintf(addr.sun_path, sizeof(addr.sun_path), "%s", path.c_str());
  if (fd < 0 || ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    if (fd >= 0) ::close(fd);
    return "<connect failed: " + std::string(std::strerror(errno)) + ">";
  }
  size_t sent = 0;
  while (sent < payload.size()) {
    const ssize_t n = ::send(fd, payload.data() + sent, payload.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;  // the server may answer and close before it has read all
    sent += static_cast<size_t>(n);
  }
  ::shutdown(fd, SHUT_WR);
  std::string reply;
  char buf[4096];
  ssize_t n;
  while ((n = ::read(fd, buf, sizeof(buf))) > 0) reply.append(buf, static_cast<size_t>(n));
  ::close(fd);
  return reply;
}

bool IsOneLine(const std::string& reply) {
  return reply.size() > 1 && reply.back() == '\n' && reply.find('\n') == reply.size() - 1;
}

// Issue 29, item 12: after about 39,000 fuzzed connections in five seconds one
// request got no one-line reply. Four clients at once open 6,000 short
// connections of every kind the protocol knows (commands, empty lines, long
// lines, lines cut short, control bytes, a command over the 4096-byte limit,
// nothing at all), first with the server free, then with it at its client
// limit; every one is answered with exactly one line.
TEST(ControlSocket, EveryOneOfThousandsOfShortConnectionsGetsOneLine) {
  const fs::path path = SocketPath("churn");
  std::atomic<int> handled{0};
  std::atomic<int> too_long{0};
  auto server = ControlServer::Listen(
      path,
      [&](const std::string& c) {
        ++handled;
        if (c.size() > 4096) ++too_long;
        return R"({"ok":true,"length":)" + std::to_string(c.size()) + "}";
      },
      /*client_timeout_ms=*/3600 * 1000);
  ASSERT_TRUE(server.ok()) << server.error();
  const std::vector<std::string> payloads = {
      "status\n",
      "status",
      "\n",
      "",
      "status\r\n",
      "st\x01tus\n",
      std::string(5000, 'a') + "\n",
      std::string(4096, 'b'),
      std::string(60000, 'c') + "\n" + "tail",
      "trigger\nsecond line\n",
      std::string(4097, 'd') + "\n",
  };
  auto churn = [&](int rounds, std::atomic<int>* bad, std::string* first_bad) {
    std::vector<std::thread> threads;
    std::mutex mutex;
    for (int t = 0; t < 4; ++t) {
      threads.emplace_back([&, t] {
        for (int i = 0; i < rounds; ++i) {
          const std::string& payload = payloads[(i * 4 + t) % payloads.size()];
          const std::string reply = Exchange(path, payload);
          if (!IsOneLine(reply)) {
            std::lock_guard<std::mutex> lock(mutex);
            if ((*bad)++ == 0) {
              *first_bad = "payload of " + std::to_string(payload.size()) + " bytes got '" +
                           reply.substr(0, 200) + "'";
            }
          }
        }
      });
    }
    for (std::thread& thread : threads) thread.join();
  };

  std::atomic<int> bad{0};
  std::string first_bad;
  const auto started = std::chrono::steady_clock::now();
  churn(1000, &bad, &first_bad);
  EXPECT_EQ(bad.load(), 0) << first_bad;
  EXPECT_GT(handled.load(), 1000);
  EXPECT_EQ(too_long.load(), 0) << "a command over 4096 bytes reached the handler";

  // At the limit: 256 silent clients hold every slot; each further client is
  // told, in one line, to try again.
  std::vector<int> idle;
  for (int i = 0; i < 256; ++i) idle.push_back(ConnectSilently(path));
  const auto status = SendControlCommand(path, "status", /*timeout_ms=*/60000);
  ASSERT_TRUE(status.ok()) << status.error();
  EXPECT_NE(status->find("too many clients"), std::string::npos) << *status;
  churn(500, &bad, &first_bad);
  EXPECT_EQ(bad.load(), 0) << first_bad;
  for (const int fd : idle) ::close(fd);

  // The slots come back once the silent clients leave.
  std::string freed;
  for (int attempt = 0; attempt < 100; ++attempt) {
    const auto reply = SendControlCommand(path, "status", /*timeout_ms=*/60000);
    ASSERT_TRUE(reply.ok()) << reply.error();
    freed = *reply;
    if (freed.find("too many") == std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_EQ(freed, R"({"ok":true,"length":6})");
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  ::testing::Test::RecordProperty("connections_per_second", std::to_string(6000 / seconds));
}

}  // namespace
}  // namespace rigcal::engine
