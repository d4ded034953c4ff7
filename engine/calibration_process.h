// SPDX-License-Identifier: Apache-2.0
#pragma once
// The on-board calibration in a process of its own.
//
// rigcald runs for months and calibrates every few minutes over a growing
// set of epochs. In the daemon's own heap each adjustment (its Jacobian alone
// is some 300 bytes per image point) leaves pages behind that glibc cannot
// return, so the daemon's resident memory would follow its largest
// calibration; and an adjustment that crashed or ran out of memory would take
// the cameras down with it. A child process returns all of it on exit, and
// can be stopped at once when the daemon is told to stop.
//
// The child is the daemon's own executable, started as
//   EXECUTABLE ARGS... --result RESULT -- SESSION...
// It runs the calibrator (MakeOnBoardCalibrator), writes one line of JSON on
// stdout (WriteCalibrationAnswer) and exits 0, or exits non-zero after
// writing the error in the same form. stderr is the daemon's: the child's
// log lines go where the daemon's go.

#include <sys/types.h>

#include <atomic>
#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

#include "engine/rig_engine.h"
#include "util/expected.h"

namespace rigcal::engine {

class CalibrationProcess {
 public:
  // `executable` with `args` after the argv[0] `name` starts the child (see
  // above).
  CalibrationProcess(std::filesystem::path executable, std::string name,
                     std::vector<std::string> args);

  // Starts the child and waits for it: the outcome it wrote, or an error
  // naming how it ended (exit status, signal, no answer). Thread-safe against
  // Cancel; one Run at a time.
  Expected<CalibrationOutcome> Run(const std::vector<std::filesystem::path>& sessions,
                                   const std::filesystem::path& result);

  // Ends a running child (SIGTERM) and every later Run at once: the result
  // it was writing is left as it was (the chain replaces files atomically).
  void Cancel();

  // A Calibrator that runs this process (which must outlive it).
  Calibrator AsCalibrator();

  // The peak resident memory of the last child, MB (0 before any).
  double last_peak_rss_mb() const { return last_peak_rss_mb_.load(); }

 private:
  std::filesystem::path executable_;
  std::string name_;
  std::vector<std::string> args_;
  std::mutex mutex_;  // guards child_ and cancelled_
  pid_t child_ = -1;
  bool cancelled_ = false;
  std::atomic<double> last_peak_rss_mb_{0.0};
};

// The child's answer: one line of JSON on `fd` (the outcome, or
// {"error": ...}). Returns the exit status the child should end with.
int WriteCalibrationAnswer(const Expected<CalibrationOutcome>& outcome, int fd);

// Reads an answer written by WriteCalibrationAnswer.
Expected<CalibrationOutcome> ParseCalibrationAnswer(const std::string& text);

}  // namespace rigcal::engine
