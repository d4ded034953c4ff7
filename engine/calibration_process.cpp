// SPDX-License-Identifier: Apache-2.0
#include "engine/calibration_process.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <nlohmann/json.hpp>

#include "util/log.h"

extern char** environ;

namespace rigcal::engine {

namespace {

using nlohmann::json;

// The child's stdout is one line; anything past this is not an answer.
constexpr size_t kMaxAnswerBytes = 4 << 20;

std::string DescribeExit(int status) {
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    return "was killed by signal " + std::to_string(sig) + " (" + ::strsignal(sig) + ")";
  }
  return "ended with wait status " + std::to_string(status);
}

}  // namespace

CalibrationProcess::CalibrationProcess(std::filesystem::path executable, std::string name,
                                       std::vector<std::string> args)
    : executable_(std::move(executable)), name_(std::move(name)), args_(std::move(args)) {}

Expected<CalibrationOutcome> CalibrationProcess::Run(
    const std::vector<std::filesystem::path>& sessions, const std::filesystem::path& result) {
  std::vector<std::string> argv_strings;
  argv_strings.push_back(name_);
  argv_strings.insert(argv_strings.end(), args_.begin(), args_.end());
  argv_strings.push_back("--result");
  argv_strings.push_back(result.string());
  argv_strings.push_back("--");
  for (const auto& s : sessions) argv_strings.push_back(s.string());
  std::vector<char*> argv;
  for (std::string& s : argv_strings) argv.push_back(s.data());
  argv.push_back(nullptr);

  int pipe_fds[2];
  if (::pipe2(pipe_fds, O_CLOEXEC) != 0) {
    return MakeError(std::string("calibration process: pipe: ") + std::strerror(errno), errno);
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, pipe_fds[1], 1);
  // The cameras, the control socket and the epoch store's files stay the
  // daemon's.
  posix_spawn_file_actions_addclosefrom_np(&actions, 3);
  pid_t pid = -1;
  int spawn_error = 0;
  {
    std::lock_guard lock(mutex_);
    if (cancelled_) {
      spawn_error = ECANCELED;
    } else {
      spawn_error =
          ::posix_spawn(&pid, executable_.c_str(), &actions, nullptr, argv.data(), environ);
      if (spawn_error == 0) child_ = pid;
    }
  }
  posix_spawn_file_actions_destroy(&actions);
  ::close(pipe_fds[1]);
  if (spawn_error != 0) {
    ::close(pipe_fds[0]);
    if (spawn_error == ECANCELED) return MakeError("calibration cancelled: the daemon is stopping");
    return MakeError("calibration process: cannot start " + executable_.string() + ": " +
                         std::strerror(spawn_error),
                     spawn_error);
  }

  std::string answer;
  char buffer[65536];
  for (;;) {
    const ssize_t n = ::read(pipe_fds[0], buffer, sizeof buffer);
    if (n > 0) {
      if (answer.size() < kMaxAnswerBytes) answer.append(buffer, static_cast<size_t>(n));
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    break;
  }
  ::close(pipe_fds[0]);
  int status = 0;
  struct rusage usage {};
  pid_t waited;
  do {
    waited = ::wait4(pid, &status, 0, &usage);
  } while (waited < 0 && errno == EINTR);
  bool cancelled;
  {
    std::lock_guard lock(mutex_);
    child_ = -1;
    cancelled = cancelled_;
  }
  if (waited < 0) {
    return MakeError(std::string("calibration process: wait: ") + std::strerror(errno), errno);
  }
  last_peak_rss_mb_ = static_cast<double>(usage.ru_maxrss) / 1024.0;  // ru_maxrss is in KiB
  Log()->debug("calibration process {} {}, peak memory {:.0f} MB", pid, DescribeExit(status),
               last_peak_rss_mb_.load());
  if (cancelled && !(WIFEXITED(status) && WEXITSTATUS(status) == 0)) {
    return MakeError("calibration cancelled: the daemon is stopping");
  }
  if (!answer.empty()) {
    auto parsed = ParseCalibrationAnswer(answer);
    // An error the child reported says more than its exit status.
    if (!parsed.ok()) return parsed;
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
      parsed->peak_memory_mb = last_peak_rss_mb_;
      return parsed;
    }
  }
  return MakeError("calibration process " + std::to_string(pid) + " " + DescribeExit(status) +
                   (answer.empty() ? " without an answer" : " after an answer that says success"));
}

void CalibrationProcess::Cancel() {
  std::lock_guard lock(mutex_);
  cancelled_ = true;
  if (child_ > 0) ::kill(child_, SIGTERM);
}

Calibrator CalibrationProcess::AsCalibrator() {
  return [this](const std::vector<std::filesystem::path>& sessions,
                const std::filesystem::path& result) { return Run(sessions, result); };
}

int WriteCalibrationAnswer(const Expected<CalibrationOutcome>& outcome, int fd) {
  json answer;
  if (outcome.ok()) {
    answer["result"] = outcome->result.string();
    answer["report"] = outcome->report.string();
    answer["sigma0_px"] = outcome->sigma0_px;
    answer["summary"] = outcome->summary;
    json exports = json::array();
    for (const auto& path : outcome->exports) exports.push_back(path.string());
    answer["exports"] = exports;
    json precision = json::array();
    for (const CameraPrecision& p : outcome->precision) {
      precision.push_back({{"camera", p.camera},
                           {"median_px", p.median_px},
                           {"worst_px", p.worst_px},
                           {"worst_part", p.worst_part}});
    }
    answer["precision"] = precision;
  } else {
    answer["error"] = outcome.error();
    answer["code"] = outcome.error_code();
  }
  // Invalid UTF-8 in a message or a path must not make the answer unreadable.
  const std::string line = answer.dump(-1, ' ', false, json::error_handler_t::replace) + '\n';
  size_t written = 0;
  while (written < line.size()) {
    const ssize_t n = ::write(fd, line.data() + written, line.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return 3;
    written += static_cast<size_t>(n);
  }
  return outcome.ok() ? 0 : 1;
}

Expected<CalibrationOutcome> ParseCalibrationAnswer(const std::string& text) {
  const json answer = json::parse(text, nullptr, false);
  if (answer.is_discarded() || !answer.is_object()) {
    return MakeError("calibration process: its answer is not JSON");
  }
  if (const auto error = answer.find("error"); error != answer.end()) {
    const auto code = answer.find("code");
    return MakeError(error->is_string() ? error->get<std::string>() : error->dump(),
                     code != answer.end() && code->is_number_integer() ? code->get<int>() : 0);
  }
  CalibrationOutcome outcome;
  const auto text_of = [&](const char* key) -> std::string {
    const auto it = answer.find(key);
    return it != answer.end() && it->is_string() ? it->get<std::string>() : std::string();
  };
  outcome.result = text_of("result");
  outcome.report = text_of("report");
  outcome.summary = text_of("summary");
  if (const auto it = answer.find("sigma0_px"); it != answer.end() && it->is_number()) {
    outcome.sigma0_px = it->get<double>();
  }
  if (const auto it = answer.find("exports"); it != answer.end() && it->is_array()) {
    for (const json& e : *it) {
      if (e.is_string()) outcome.exports.emplace_back(e.get<std::string>());
    }
  }
  if (const auto it = answer.find("precision"); it != answer.end() && it->is_array()) {
    for (const json& p : *it) {
      if (!p.is_object()) continue;
      // Read field by field: a malformed entry is dropped, never thrown on.
      const auto number = [&p](const char* key) {
        const auto v = p.find(key);
        return v != p.end() && v->is_number() ? v->get<double>() : -1.0;
      };
      const auto part = p.find("worst_part");
      CameraPrecision c;
      c.camera =
          p.contains("camera") && p["camera"].is_number_integer() ? p["camera"].get<int>() : -1;
      c.median_px = number("median_px");
      c.worst_px = number("worst_px");
      if (part != p.end() && part->is_string()) c.worst_part = part->get<std::string>();
      if (c.camera >= 0 && c.median_px >= 0.0) outcome.precision.push_back(c);
    }
  }
  if (outcome.result.empty()) return MakeError("calibration process: its answer names no result");
  return outcome;
}

}  // namespace rigcal::engine
