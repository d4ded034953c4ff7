// SPDX-License-Identifier: Apache-2.0
#pragma once
// The live view of `rigcal capture`: a block of one line per camera and a rig
// line, redrawn in place on a terminal, with log lines scrolling above it.
//
// On a terminal (both stdout and stderr, so the logs can be routed through
// the view) each redraw moves the cursor to the block's first line, erases
// to the end of the screen and prints the block again; a log line does the
// same with the line printed first. Only this object writes to the terminal
// while it is live, under one lock, so nothing lands inside the block. Every
// line is cut to the terminal's width less one column (no line wraps, so the
// cursor arithmetic holds) and, when narrow, drops its least important
// fields first.
//
// Not on a terminal (a pipe, a file) it prints plain lines with no escape
// codes: the block as it is when the caller says so (after each epoch, and
// every few seconds).

#include <spdlog/logger.h>
#include <spdlog/sinks/base_sink.h>

#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

namespace rigcal::cli {

// The block for `status` (the daemon's status JSON): a rig line, then one
// line per camera, none longer than `width` - 1 characters (ASCII only).
// `target_epochs` <= 0: no progress bar.
std::vector<std::string> LiveBlockLines(const nlohmann::json& status, int target_epochs, int width);

class LiveTerminal {
 public:
  // `tty`: draw in place; `width` is asked before every redraw (the terminal
  // may be resized). Otherwise plain lines.
  LiveTerminal(std::ostream& out, bool tty, std::function<int()> width);

  // A log line, from any thread: printed above the block.
  void Log(std::string_view line);
  // Replaces the block. `status`: the daemon's status JSON.
  void Draw(const nlohmann::json& status, int target_epochs);
  // A line of the program's own output (not a log), above the block.
  void Print(std::string_view line) { Log(line); }
  // The block stays on screen; later output goes below it.
  void Finish();

  bool tty() const { return tty_; }

 private:
  void EraseBlock();  // under mutex_
  void WriteBlock();  // under mutex_

  std::ostream& out_;
  bool tty_;
  std::function<int()> width_;
  std::mutex mutex_;
  std::vector<std::string> block_;
  size_t drawn_ = 0;  // lines of the block now on screen
};

// The width of the terminal on `fd`, or `fallback` when it is none.
int TerminalWidth(int fd, int fallback = 80);

// A spdlog sink that hands every formatted line to a LiveTerminal.
class LiveLogSink final : public spdlog::sinks::base_sink<std::mutex> {
 public:
  explicit LiveLogSink(LiveTerminal* terminal) : terminal_(terminal) {}

 protected:
  void sink_it_(const spdlog::details::log_msg& msg) override;
  void flush_() override {}

 private:
  LiveTerminal* terminal_;
};

// While alive, every logger's lines go to `terminal` instead of stderr.
// Create before any thread logs, destroy after they stopped.
class RouteLogsTo {
 public:
  explicit RouteLogsTo(LiveTerminal* terminal);
  ~RouteLogsTo();
  RouteLogsTo(const RouteLogsTo&) = delete;
  RouteLogsTo& operator=(const RouteLogsTo&) = delete;

 private:
  std::vector<std::pair<std::shared_ptr<spdlog::logger>, std::vector<spdlog::sink_ptr>>> saved_;
};

}  // namespace rigcal::cli
