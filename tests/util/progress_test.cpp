// SPDX-License-Identifier: Apache-2.0
#include "util/progress.h"

#include <gtest/gtest.h>

#include <sstream>

namespace rigcal {
namespace {

// Piped: a line per step and one per quarter of a counted step, no escapes.
TEST(Progress, PlainLinesAtEachStepAndQuarter) {
  std::ostringstream out;
  {
    Progress progress(out, "rigcal simulate", /*terminal=*/false);
    progress.Step("rendering");
    for (size_t k = 1; k <= 12; ++k) progress.Count(k, 12, "epochs");
    progress.Step("writing truth");
  }
  EXPECT_EQ(out.str(),
            "rigcal simulate: rendering\n"
            "rigcal simulate: rendering: 3/12 epochs\n"
            "rigcal simulate: rendering: 6/12 epochs\n"
            "rigcal simulate: rendering: 9/12 epochs\n"
            "rigcal simulate: rendering: 12/12 epochs\n"
            "rigcal simulate: writing truth\n");
}

// On a terminal: one line redrawn in place, a bar to the last count, ended
// by the next step and at the end.
TEST(Progress, OnATerminalOneLineRedrawnWithABar) {
  std::ostringstream out;
  {
    Progress progress(out, "rigcal calibrate", /*terminal=*/true);
    progress.Step("reading");
    progress.Count(5, 10, "images");
    progress.Count(10, 10, "images");
    progress.Step("calibrating");
  }
  const std::string s = out.str();
  EXPECT_NE(s.find("\r\x1b[Krigcal calibrate: reading [##########----------] 5/10 images"),
            std::string::npos)
      << s;
  EXPECT_NE(s.find("[####################] 10/10 images\n\r\x1b[Krigcal calibrate: calibrating"),
            std::string::npos)
      << s;
  EXPECT_EQ(s.back(), '\n');
}

}  // namespace
}  // namespace rigcal
