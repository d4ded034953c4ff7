// SPDX-License-Identifier: Apache-2.0
#include "util/wrap.h"

#include <gtest/gtest.h>

#include <sstream>
#include <string>

namespace rigcal {
namespace {

TEST(WrapText, BreaksAtSpacesWithinTheWidthAndIndentsTheRest) {
  EXPECT_EQ(WrapText("short line", 4), "short line\n");
  EXPECT_EQ(WrapText("aaa bbb ccc ddd", 2, 8), "aaa bbb\n  ccc\n  ddd\n");
  EXPECT_EQ(WrapText("", 2), "");
  // A word longer than the width stands alone.
  EXPECT_EQ(WrapText("a " + std::string(12, 'x') + " b", 1, 8),
            "a\n " + std::string(12, 'x') + "\n b\n");
  std::string long_text;
  for (int i = 0; i < 60; ++i) long_text += "word" + std::to_string(i) + " ";
  std::istringstream lines(WrapText(long_text, 5));
  std::string line;
  int count = 0;
  while (std::getline(lines, line)) {
    EXPECT_LE(line.size(), 100u) << line;
    if (count++ > 0) {
      EXPECT_EQ(line.substr(0, 5), "     ");
    }
  }
  EXPECT_GT(count, 3);
}

}  // namespace
}  // namespace rigcal
