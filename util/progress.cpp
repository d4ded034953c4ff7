// SPDX-License-Identifier: Apache-2.0
#include "util/progress.h"

#include <algorithm>

namespace rigcal {

Progress::Progress(std::ostream& out, std::string prefix, bool terminal)
    : out_(out), prefix_(std::move(prefix)), terminal_(terminal) {}

void Progress::Step(std::string_view what) {
  Finish();
  step_ = what;
  quarter_ = -1;
  if (terminal_) {
    out_ << "\r\x1b[K" << prefix_ << ": " << step_ << std::flush;
    line_open_ = true;
  } else {
    out_ << prefix_ << ": " << step_ << '\n' << std::flush;
  }
}

void Progress::Count(size_t done, size_t total, std::string_view units) {
  if (total == 0) return;
  done = std::min(done, total);
  if (terminal_) {
    // A redraw costs a write to the terminal: at most ten a second, and the last.
    const auto now = std::chrono::steady_clock::now();
    if (done != total && now - last_draw_ < std::chrono::milliseconds(100)) return;
    last_draw_ = now;
    constexpr size_t kWidth = 20;
    const size_t filled = done * kWidth / total;
    out_ << "\r\x1b[K" << prefix_ << ": " << step_ << " [" << std::string(filled, '#')
         << std::string(kWidth - filled, '-') << "] " << done << '/' << total << ' ' << units
         << std::flush;
    line_open_ = true;
    return;
  }
  const int quarter = static_cast<int>(4 * done / total);
  if (quarter <= quarter_ || (quarter == 0 && done != total)) return;
  quarter_ = quarter;
  out_ << prefix_ << ": " << step_ << ": " << done << '/' << total << ' ' << units << '\n'
       << std::flush;
}

void Progress::Finish() {
  if (!line_open_) return;
  out_ << '\n' << std::flush;
  line_open_ = false;
}

}  // namespace rigcal
