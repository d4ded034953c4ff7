// SPDX-License-Identifier: Apache-2.0
#pragma once
// Progress of a command's long steps, on one stream: on a terminal a line
// redrawn in place ("rendering [#########-----------] 36/80 epochs"), ended
// when the step is; otherwise plain lines, one when a step starts and one
// for each quarter of a counted step, so a log stays short. Not
// thread-safe: call it from one thread (a worker pool reports through its
// caller).

#include <chrono>
#include <ostream>
#include <string>
#include <string_view>

namespace rigcal {

class Progress {
 public:
  // `prefix` starts every line ("rigcal simulate"); `terminal`: redraw in place.
  Progress(std::ostream& out, std::string prefix, bool terminal);
  ~Progress() { Finish(); }
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  // A new step ("adjusting (method B)"); ends the one before.
  void Step(std::string_view what);
  // Within the current step: `done` of `total` `units` ("epochs").
  void Count(size_t done, size_t total, std::string_view units);
  // Ends the current line on a terminal; idempotent.
  void Finish();

 private:
  std::ostream& out_;
  std::string prefix_;
  bool terminal_;
  std::string step_;
  bool line_open_ = false;  // a terminal line not yet ended
  int quarter_ = -1;        // plain: the last quarter printed
  std::chrono::steady_clock::time_point last_draw_{};
};

}  // namespace rigcal
