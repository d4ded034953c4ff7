// SPDX-License-Identifier: Apache-2.0
#include "calib/quality/coverage.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace rigcal {
namespace {

// Cells span [k w / cols - 0.5, (k + 1) w / cols - 0.5): on 1920 x 1080 with
// 16 x 9 cells, pixel 119.4 is in the first cell and 119.6 in the second.
TEST(CoverageGrid, CellEdgesFollowThePixelCentres) {
  CoverageGrid grid(1920, 1080);
  EXPECT_EQ(grid.cols(), kCoverageCols);
  EXPECT_EQ(grid.rows(), kCoverageRows);
  grid.Add(119.4, 0.0);
  grid.Add(119.6, 0.0);
  grid.Add(-0.4, 1079.4);
  EXPECT_EQ(grid.at(0, 0), 1);
  EXPECT_EQ(grid.at(1, 0), 1);
  EXPECT_EQ(grid.at(0, 8), 1);
  grid.Add(-0.6, 10.0);
  grid.Add(1919.6, 10.0);
  grid.Add(std::numeric_limits<double>::quiet_NaN(), 10.0);
  int total = 0;
  for (const int n : grid.counts()) total += n;
  EXPECT_EQ(total, 3);
  EXPECT_DOUBLE_EQ(grid.Fraction(), 3.0 / (16 * 9));
}

TEST(CoverageGrid, EmptiestPartsNamesWhereTheImageHasNoPoints) {
  CoverageGrid grid(900, 900, 9, 9);
  // Everything but the bottom-left ninth.
  for (int r = 0; r < 9; ++r) {
    for (int c = 0; c < 9; ++c) {
      if (r < 6 || c >= 3) grid.Add(c * 100 + 50, r * 100 + 50);
    }
  }
  EXPECT_EQ(grid.EmptiestParts(), "bottom left");
  EXPECT_NEAR(grid.Fraction(), 72.0 / 81.0, 1e-12);
  CoverageGrid only_top(900, 900, 9, 9);
  for (int c = 0; c < 9; ++c) only_top.Add(c * 100 + 50, 50);
  // Six ninths are wholly empty: the first three in reading order are named.
  EXPECT_EQ(only_top.EmptiestParts(), "left, centre and right");
  CoverageGrid full(900, 900, 3, 3);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) full.Add(c * 300 + 150, r * 300 + 150);
  EXPECT_EQ(full.EmptiestParts(), "");
  EXPECT_DOUBLE_EQ(full.Fraction(), 1.0);
}

TEST(PartOfImage, NamesTheNinthAPixelLiesIn) {
  EXPECT_EQ(PartOfImage(1920, 1080, 0, 0), "top left");
  EXPECT_EQ(PartOfImage(1920, 1080, 959.5, 539.5), "centre");
  EXPECT_EQ(PartOfImage(1920, 1080, 1919, 1079), "bottom right");
  EXPECT_EQ(PartOfImage(1920, 1080, 100, 700), "left");
  EXPECT_EQ(PartOfImage(1920, 1080, 5000, -30), "top right");  // outside: the nearest
}

}  // namespace
}  // namespace rigcal
