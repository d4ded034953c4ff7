// SPDX-License-Identifier: Apache-2.0
#pragma once
// Debian's headless Chromium driven over the DevTools protocol on a pipe
// (--remote-debugging-pipe: commands go in on the browser's fd 3, replies
// and events come out on its fd 4, NUL-separated JSON). No WebSocket, no
// extra package: a page is opened, scripts are evaluated in it and
// screenshots taken, for tests of the pages rigcal serves.
//
// Every wait is bounded; the browser runs with a fresh profile in
// `profile_dir` and is killed with the object.

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "util/base64.h"
#include "util/expected.h"

extern char** environ;

namespace rigcal::testing {

class HeadlessChromium {
 public:
  using json = nlohmann::json;

  static bool Available() { return ::access("/usr/bin/chromium", X_OK) == 0; }

  // Starts the browser with one blank page of `width` x `height` CSS px.
  static Expected<std::unique_ptr<HeadlessChromium>> Launch(
      const std::filesystem::path& profile_dir, int width = 1280, int height = 900) {
    int to_browser[2], from_browser[2];
    if (::pipe2(to_browser, O_CLOEXEC) != 0 || ::pipe2(from_browser, O_CLOEXEC) != 0) {
      return MakeError("pipe failed");
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    // dup2 clears close-on-exec on the copies: fds 3 and 4 reach the browser.
    posix_spawn_file_actions_adddup2(&actions, to_browser[0], 3);
    posix_spawn_file_actions_adddup2(&actions, from_browser[1], 4);
    const int devnull = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    posix_spawn_file_actions_adddup2(&actions, devnull, 1);
    posix_spawn_file_actions_adddup2(&actions, devnull, 2);
    std::vector<std::string> args = {
        "/usr/bin/chromium",
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-extensions",
        "--disable-dev-shm-usage",
        "--user-data-dir=" + profile_dir.string(),
        "--remote-debugging-pipe",
        "--window-size=" + std::to_string(width) + "," + std::to_string(height),
        "about:blank"};
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    pid_t pid = 0;
    const int rc = ::posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    ::close(devnull);
    ::close(to_browser[0]);
    ::close(from_browser[1]);
    if (rc != 0) {
      ::close(to_browser[1]);
      ::close(from_browser[0]);
      return MakeError("cannot start chromium");
    }
    auto browser = std::unique_ptr<HeadlessChromium>(
        new HeadlessChromium(pid, to_browser[1], from_browser[0]));
    if (Status st = browser->OpenPage(width, height); !st.ok()) return st.failure();
    return browser;
  }

  ~HeadlessChromium() {
    ::close(in_);
    ::close(out_);
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, nullptr, 0);
  }

  // Loads `url` and waits for its document to be complete.
  Status Navigate(const std::string& url, int timeout_ms = 60000) {
    auto r = Call("Page.navigate", {{"url", url}}, timeout_ms);
    if (!r.ok()) return r.failure();
    if (!WaitFor("document.readyState === 'complete'", timeout_ms)) {
      return MakeError(url + " did not load");
    }
    return OkStatus();
  }

  // The value of `expression` in the page (promises awaited).
  Expected<json> Evaluate(const std::string& expression, int timeout_ms = 30000) {
    auto r = Call("Runtime.evaluate",
                  {{"expression", expression}, {"returnByValue", true}, {"awaitPromise", true}},
                  timeout_ms);
    if (!r.ok()) return r;
    if (r->contains("exceptionDetails")) {
      return MakeError("script failed: " + (*r)["exceptionDetails"].dump());
    }
    return (*r)["result"].value("value", json());
  }

  // Polls `expression` until it is true, at most `timeout_ms`.
  bool WaitFor(const std::string& expression, int timeout_ms) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::chrono::steady_clock::now() < deadline) {
      auto v = Evaluate("!!(" + expression + ")", timeout_ms);
      if (v.ok() && v->is_boolean() && v->get<bool>()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }

  // The page as PNG bytes.
  Expected<std::string> Screenshot(int timeout_ms = 60000) {
    auto r = Call("Page.captureScreenshot", {{"format", "png"}}, timeout_ms);
    if (!r.ok()) return r.failure();
    return Base64Decode(r->value("data", std::string()));
  }

 private:
  HeadlessChromium(pid_t pid, int in, int out) : pid_(pid), in_(in), out_(out) {}

  Status OpenPage(int width, int height) {
    auto target = Call("Target.createTarget", {{"url", "about:blank"}}, 60000, /*page=*/false);
    if (!target.ok()) return MakeError("chromium: " + target.error());
    auto attached = Call("Target.attachToTarget",
                         {{"targetId", target->value("targetId", "")}, {"flatten", true}}, 30000,
                         /*page=*/false);
    if (!attached.ok()) return MakeError("chromium: " + attached.error());
    session_ = attached->value("sessionId", "");
    auto metrics = Call(
        "Emulation.setDeviceMetricsOverride",
        {{"width", width}, {"height", height}, {"deviceScaleFactor", 1}, {"mobile", false}}, 30000);
    if (!metrics.ok()) return MakeError("chromium: " + metrics.error());
    return OkStatus();
  }

  // Sends a command (to the page's session unless `page` is false) and
  // returns its result; events on the way are skipped.
  Expected<json> Call(const std::string& method, const json& params, int timeout_ms,
                      bool page = true) {
    const int id = ++next_id_;
    json message = {{"id", id}, {"method", method}, {"params", params}};
    if (page) message["sessionId"] = session_;
    std::string text = message.dump();
    text.push_back('\0');
    size_t done = 0;
    while (done < text.size()) {
      const ssize_t n = ::write(in_, text.data() + done, text.size() - done);
      if (n <= 0) return MakeError(method + ": the browser is gone");
      done += static_cast<size_t>(n);
    }
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (true) {
      size_t end;
      while ((end = buffer_.find('\0')) != std::string::npos) {
        json reply = json::parse(buffer_.substr(0, end), nullptr, false);
        buffer_.erase(0, end + 1);
        if (!reply.is_object() || reply.value("id", -1) != id) continue;
        if (reply.contains("error")) return MakeError(method + ": " + reply["error"].dump());
        return reply.value("result", json::object());
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                            deadline - std::chrono::steady_clock::now())
                            .count();
      if (left <= 0) return MakeError(method + ": no reply in time");
      pollfd p{out_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left)) <= 0) continue;
      char chunk[65536];
      const ssize_t n = ::read(out_, chunk, sizeof(chunk));
      if (n <= 0) return MakeError(method + ": the browser is gone");
      buffer_.append(chunk, static_cast<size_t>(n));
    }
  }

  pid_t pid_;
  int in_, out_;
  int next_id_ = 0;
  std::string session_;
  std::string buffer_;
};

}  // namespace rigcal::testing
