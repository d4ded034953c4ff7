// SPDX-License-Identifier: Apache-2.0
#include "tools/rigcal/live_view.h"

#include <fmt/format.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include <algorithm>

#include "util/log.h"

namespace rigcal::cli {
namespace {

using json = nlohmann::json;

// One field of a line: the long and the short form; `keep` fields are never
// dropped (the line is cut instead).
struct Part {
  std::string wide, narrow;
  int priority = 0;  // lower goes first when the line does not fit
};

// Joins fields with two spaces, the long forms when they all fit, else the
// short forms, else dropping the least important fields; cut to `width`.
std::string Fit(const std::vector<Part>& fields, size_t width) {
  auto join = [&](bool wide, int min_priority) {
    std::string line;
    for (const Part& f : fields) {
      if (f.priority < min_priority) continue;
      const std::string& text = wide ? f.wide : f.narrow;
      if (text.empty()) continue;
      if (!line.empty()) line += "  ";
      line += text;
    }
    return line;
  };
  std::string line = join(true, 0);
  if (line.size() <= width) return line;
  int max_priority = 0;
  for (const Part& f : fields) max_priority = std::max(max_priority, f.priority);
  for (int min_priority = 0; min_priority <= max_priority; ++min_priority) {
    line = join(false, min_priority);
    if (line.size() <= width) return line;
  }
  return line.substr(0, width);
}

std::string Percent(double fraction) { return fmt::format("{:.0f}%", 100.0 * fraction); }

// "[#####-----]" of `cells` cells, for a fraction.
std::string Bar(double fraction, int cells) {
  const int filled = std::clamp(static_cast<int>(fraction * cells + 0.5), 0, cells);
  return "[" + std::string(static_cast<size_t>(filled), '#') +
         std::string(static_cast<size_t>(cells - filled), '-') + "]";
}

std::string CameraLine(const json& cam, int points_needed, size_t width) {
  const int index = cam.value("index", 0);
  const std::string state = cam.value("state", std::string("?"));
  const std::string verdict = cam.value("verdict", std::string("-"));
  const int labelled = cam.value("labelled", 0);
  const double coverage = cam.value("coverage", 0.0);
  const double over = cam.value("clipped_over", 0.0), under = cam.value("clipped_under", 0.0);
  std::vector<Part> f;
  f.push_back({fmt::format("cam{:<2}", index), fmt::format("c{}", index), 9});
  if (state != "streaming") f.push_back({state, state, 8});
  f.push_back({fmt::format("{:<6}", verdict), fmt::format("{:<6}", verdict), 9});
  f.push_back({fmt::format("labelled {:>3}/{}", labelled, points_needed),
               fmt::format("pts {}/{}", labelled, points_needed), 7});
  f.push_back({fmt::format("coverage {:>4} {}", Percent(coverage), Bar(coverage, 8)),
               fmt::format("cov {}", Percent(coverage)), 6});
  f.push_back({fmt::format("coded {:>3}", cam.value("coded", 0)),
               fmt::format("cod {}", cam.value("coded", 0)), 4});
  f.push_back({fmt::format("too small {:>3}", cam.value("too_small", 0)),
               fmt::format("small {}", cam.value("too_small", 0)), 3});
  f.push_back({fmt::format("clipped {:>3}/{:<3}", Percent(over), Percent(under)),
               fmt::format("clip {}/{}", Percent(over), Percent(under)), 2});
  f.push_back({fmt::format("epochs {:>3}", cam.value("usable_epochs", 0)),
               fmt::format("ep {}", cam.value("usable_epochs", 0)), 5});
  if (const auto p = cam.find("precision"); p != cam.end() && p->is_object()) {
    // The projection σ the last calibration found, or that it is judging.
    const std::string judged = p->value("state", std::string());
    if (const auto m = p->find("median_px"); m != p->end() && m->is_number()) {
      const std::string judging = judged == "judging" ? "…" : "";
      f.push_back({fmt::format("σ {:.2f} px{}", m->get<double>(), judging),
                   fmt::format("σ{:.2f}", m->get<double>()), 6});
    } else if (judged == "judging") {
      f.push_back({"σ judging", "σ…", 6});
    }
  }
  f.push_back({fmt::format("{:5.1f} fps drops {}", cam.value("fps", 0.0), cam.value("drops", 0)),
               fmt::format("drops {}", cam.value("drops", 0)), 1});
  return Fit(f, width);
}

std::string RigLine(const json& status, int target, size_t width) {
  const int epochs = status.value("epochs", 0);
  std::vector<Part> f;
  f.push_back({"rig " + status.value("verdict", std::string("-")),
               "rig " + status.value("verdict", std::string("-")), 9});
  if (target > 0) {
    const double done = std::min(1.0, static_cast<double>(epochs) / target);
    f.push_back({fmt::format("{} {}/{} epochs", Bar(done, 20), epochs, target),
                 fmt::format("{}/{} epochs", epochs, target), 8});
  } else {
    f.push_back({fmt::format("{} epochs", epochs), fmt::format("{} ep", epochs), 8});
  }
  if (const int n = status.value("epochs_in_flight", 0); n > 0) {
    f.push_back({fmt::format("{} decoding", n), fmt::format("+{}", n), 3});
  }
  if (status.contains("calibration") && status["calibration"].is_object()) {
    const std::string cal = status["calibration"].value("state", std::string("idle"));
    if (cal != "idle") f.push_back({"calibration " + cal, "cal " + cal, 5});
  }
  return Fit(f, width);
}

}  // namespace

std::vector<std::string> LiveBlockLines(const json& status, int target_epochs, int width) {
  const size_t usable = static_cast<size_t>(std::max(8, width - 1));
  int points = 6;
  if (status.contains("thresholds") && status["thresholds"].is_object()) {
    points = status["thresholds"].value("points", points);
  }
  std::vector<std::string> lines = {RigLine(status, target_epochs, usable)};
  if (status.contains("cameras") && status["cameras"].is_array()) {
    for (const json& cam : status["cameras"]) lines.push_back(CameraLine(cam, points, usable));
  }
  return lines;
}

LiveTerminal::LiveTerminal(std::ostream& out, bool tty, std::function<int()> width)
    : out_(out), tty_(tty), width_(std::move(width)) {}

void LiveTerminal::EraseBlock() {
  if (drawn_ == 0) return;
  // To column 1 of the block's first line, then erase to the end of screen.
  out_ << fmt::format("\r\x1b[{}A\x1b[J", drawn_);
  drawn_ = 0;
}

void LiveTerminal::WriteBlock() {
  for (const std::string& line : block_) out_ << line << '\n';
  drawn_ = block_.size();
}

void LiveTerminal::Log(std::string_view line) {
  std::lock_guard lock(mutex_);
  if (!line.empty() && line.back() == '\n') line.remove_suffix(1);
  if (tty_) EraseBlock();
  out_ << line << '\n';
  if (tty_) WriteBlock();
  out_.flush();
}

void LiveTerminal::Draw(const json& status, int target_epochs) {
  const int width = tty_ ? width_() : 1000;
  std::vector<std::string> lines = LiveBlockLines(status, target_epochs, width);
  std::lock_guard lock(mutex_);
  block_ = std::move(lines);
  if (tty_) EraseBlock();
  WriteBlock();
  if (!tty_) drawn_ = 0;  // plain lines stay where they are
  out_.flush();
}

void LiveTerminal::Finish() {
  std::lock_guard lock(mutex_);
  drawn_ = 0;
  block_.clear();
  out_.flush();
}

int TerminalWidth(int fd, int fallback) {
  winsize ws{};
  if (::ioctl(fd, TIOCGWINSZ, &ws) == 0 && ws.ws_col > 0) return ws.ws_col;
  return fallback;
}

void LiveLogSink::sink_it_(const spdlog::details::log_msg& msg) {
  spdlog::memory_buf_t formatted;
  formatter_->format(msg, formatted);
  terminal_->Log(std::string_view(formatted.data(), formatted.size()));
}

RouteLogsTo::RouteLogsTo(LiveTerminal* terminal) {
  auto sink = std::make_shared<LiveLogSink>(terminal);
  sink->set_pattern("%Y-%m-%d %H:%M:%S.%e %l [%n] %v");  // no colour codes inside the view
  auto route = [&](const std::shared_ptr<spdlog::logger>& logger) {
    saved_.emplace_back(logger, logger->sinks());
    logger->sinks() = {sink};
  };
  route(Log());
  spdlog::apply_all([&](const std::shared_ptr<spdlog::logger>& logger) {
    if (logger != Log()) route(logger);
  });
}

RouteLogsTo::~RouteLogsTo() {
  for (auto& [logger, sinks] : saved_) logger->sinks() = sinks;
  // Loggers made meanwhile took the root's sinks, ours: they get its own back.
  const std::vector<spdlog::sink_ptr> root = Log()->sinks();
  spdlog::apply_all([&](const std::shared_ptr<spdlog::logger>& logger) {
    for (const spdlog::sink_ptr& sink : logger->sinks()) {
      if (dynamic_cast<LiveLogSink*>(sink.get()) != nullptr) {
        logger->sinks() = root;
        return;
      }
    }
  });
}

}  // namespace rigcal::cli
