// SPDX-License-Identifier: Apache-2.0
// Tiling a true-size sheet onto office paper and rolls, and the chessboard
// sheet: its print, rasterised, is found by the detector `rigcal calibrate
// --target` uses.

#include "calib/target/tiling.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <set>

#include "calib/board/board.h"
#include "calib/sim/field_generator.h"
#include "calib/target/sheet.h"
#include "tests/calib/target/rasterise.h"

namespace rigcal {
namespace {

// The plane sheet of the simulator's main wall: 2952 x 2212 mm... whatever
// the generator makes; the tests take the size from the sheet.
Sheet WallSheet() {
  const auto field = MakeField(FieldOptions{}, 3);
  EXPECT_TRUE(field.ok());
  auto sheet = MakePlaneSheet(field->surveyed, 1);
  EXPECT_TRUE(sheet.ok()) << sheet.error();
  return *sheet;
}

Eigen::Vector2d HalfExtent(const PrintedShape& s) {
  return s.type == PrintedShape::Type::kDisk ? Eigen::Vector2d::Constant(s.radius) : s.half_size;
}

bool SameShape(const PrintedShape& a, const PrintedShape& b, const Eigen::Vector2d& shift) {
  return a.type == b.type && a.black == b.black && (a.centre + shift - b.centre).norm() < 1e-9 &&
         (HalfExtent(a) - HalfExtent(b)).norm() < 1e-12;
}

TEST(Tiling, PlansTheFewestPagesOfEitherOrientation) {
  TileOptions o;  // A4, 10 mm margins, 10 mm overlap: 190 x 277 mm content
  auto g = PlanTiles({2952.0, 2212.0}, o);
  ASSERT_TRUE(g.ok()) << g.error();
  // Portrait: ceil(2942 / 180) = 17 columns, ceil(2202 / 267) = 9 rows = 153;
  // landscape: 12 x 13 = 156.
  EXPECT_EQ(g->columns, 17);
  EXPECT_EQ(g->rows, 9);
  EXPECT_EQ(g->paper, Eigen::Vector2d(210.0, 297.0));
  EXPECT_EQ(g->step, Eigen::Vector2d(180.0, 267.0));
  EXPECT_EQ(g->Name(2, 1), "B3");
  EXPECT_EQ(g->Name(0, 26), "AA1");

  o.paper_width_mm = 914.0;  // a 36-inch roll
  o.paper_height_mm = 0.0;
  g = PlanTiles({2952.0, 2212.0}, o);
  ASSERT_TRUE(g.ok()) << g.error();
  // Across the roll 894 mm: 4 strips side by side, or 3 one under the other.
  EXPECT_TRUE(g->roll);
  EXPECT_EQ(g->columns, 1);
  EXPECT_EQ(g->rows, 3);
  EXPECT_EQ(g->paper, Eigen::Vector2d(2952.0 + 20.0, 914.0));
  EXPECT_EQ(g->Name(0, 2), "3");

  o.paper_width_mm = 40.0;
  EXPECT_FALSE(PlanTiles({2952.0, 2212.0}, o).ok());
}

TEST(Tiling, EveryShapeLandsOnTheTilesThatCoverItAndNeighboursOverlap) {
  const Sheet sheet = WallSheet();
  const SheetPage& source = sheet.pages[0];
  TileOptions o;
  o.paper_width_mm = 297.0;  // A3
  o.paper_height_mm = 420.0;
  o.overlap_mm = 15.0;
  o.title = "plane 1";
  TileGrid g;
  const auto tiled = TileSheet(sheet, o, &g);
  ASSERT_TRUE(tiled.ok()) << tiled.error();
  ASSERT_EQ(tiled->pages.size(), static_cast<size_t>(g.count() + 1));
  // The content areas cover the sheet, and neighbours share exactly the overlap.
  EXPECT_GE((g.columns - 1) * g.step.x() + g.content.x(), source.width_mm);
  EXPECT_GE((g.rows - 1) * g.step.y() + g.content.y(), source.height_mm);
  EXPECT_DOUBLE_EQ(g.content.x() - g.step.x(), 15.0);
  EXPECT_DOUBLE_EQ(g.content.y() - g.step.y(), 15.0);

  std::vector<int> seen(source.shapes.size(), 0);
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.columns; ++c) {
      const SheetPage& tile = tiled->pages[static_cast<size_t>(1 + r * g.columns + c)];
      EXPECT_EQ(tile.width_mm, g.paper.x());
      ASSERT_TRUE(tile.clipped);
      const Eigen::Vector2d from(c * g.step.x(), r * g.step.y());
      const Eigen::Vector2d shift = Eigen::Vector2d::Constant(o.margin_mm) - from;
      EXPECT_EQ(tile.clipped->min, Eigen::Vector2d::Constant(o.margin_mm));
      // Each source shape lying wholly inside this tile's content area is
      // on the tile, moved by the tile's offset and nothing else.
      for (size_t i = 0; i < source.shapes.size(); ++i) {
        const PrintedShape& s = source.shapes[i];
        const Eigen::Vector2d lo = s.centre - HalfExtent(s) + shift,
                              hi = s.centre + HalfExtent(s) + shift;
        const bool inside = (lo - tile.clipped->min).minCoeff() >= 0.0 &&
                            (tile.clipped->max - hi).minCoeff() >= 0.0;
        bool found = false;
        for (const PrintedShape& t : tile.clipped->shapes) found |= SameShape(s, t, shift);
        if (inside) {
          EXPECT_TRUE(found) << "shape " << i << " on " << g.Name(c, r);
        }
        seen[i] += found;
      }
      // Registration marks (rings): one per neighbour that follows.
      int rings = 0;
      for (const PrintedShape& s : tile.shapes) {
        rings += s.type == PrintedShape::Type::kDisk && s.black;
      }
      EXPECT_EQ(rings, (c + 1 < g.columns) + (r + 1 < g.rows)) << g.Name(c, r);
      ASSERT_FALSE(tile.texts.empty());
      EXPECT_NE(tile.texts[0].text.find("plane 1 tile " + g.Name(c, r)), std::string::npos)
          << tile.texts[0].text;
      EXPECT_NE(tile.texts[0].text.find("page " + std::to_string(2 + r * g.columns + c) + " of " +
                                        std::to_string(g.count() + 1)),
                std::string::npos);
    }
  }
  for (size_t i = 0; i < seen.size(); ++i) EXPECT_GE(seen[i], 1) << "shape " << i;

  // The index names every tile.
  std::set<std::string> names;
  for (const SheetText& t : tiled->pages[0].texts) names.insert(t.text);
  for (int r = 0; r < g.rows; ++r) {
    for (int c = 0; c < g.columns; ++c) EXPECT_TRUE(names.count(g.Name(c, r))) << g.Name(c, r);
  }
  // Tiles clip their content in both formats.
  EXPECT_NE(FormatSvg(tiled->pages[1]).find("<g clip-path=\"url(#tile)\">"), std::string::npos);
  EXPECT_NE(FormatPdf(*tiled).find(" re W n\n"), std::string::npos);
}

TEST(ChessboardSheet, ThePrintIsFoundByTheCalibrationDetectorAtItsSquareSize) {
  ChessboardSheetOptions o;
  o.columns = 9;
  o.rows = 6;
  o.square_mm = 25.0;
  // 10 x 7 squares and a 12.5 mm quiet zone fit A4 landscape.
  const Eigen::Vector2d need = ChessboardSheetSize(o);
  EXPECT_LE(need.x(), 297.0);
  EXPECT_LE(need.y(), 210.0);
  o.page_width_mm = 297.0;
  o.page_height_mm = 210.0;
  const auto sheet = MakeChessboardSheet(o);
  ASSERT_TRUE(sheet.ok()) << sheet.error();
  const SheetPage& page = sheet->pages[0];
  EXPECT_EQ(page.shapes.size(), 35u);  // the black half of 10 x 7
  for (const PrintedShape& s : page.shapes) EXPECT_EQ(s.half_size, Eigen::Vector2d(12.5, 12.5));
  EXPECT_NE(page.texts[0].text.find("chessboard:9x6:25"), std::string::npos);

  const double px_per_mm = 2.0;
  const auto corners = DetectChessboard(Rasterise(page, px_per_mm), {9, 6, 25.0});
  ASSERT_TRUE(corners.ok()) << corners.error();
  ASSERT_EQ(corners->size(), 54u);
  // Neighbouring corners one square apart, along the rows and down the columns.
  const Eigen::Vector2d along = (*corners)[1].pixel - (*corners)[0].pixel;
  const Eigen::Vector2d down = (*corners)[9].pixel - (*corners)[0].pixel;
  EXPECT_NEAR(along.norm(), 25.0 * px_per_mm, 0.5);
  EXPECT_NEAR(down.norm(), 25.0 * px_per_mm, 0.5);
  EXPECT_NEAR(along.dot(down), 0.0, 1.0);

  o.page_width_mm = 210.0;  // portrait A4 is too narrow
  o.page_height_mm = 297.0;
  const auto narrow = MakeChessboardSheet(o);
  ASSERT_FALSE(narrow.ok());
  EXPECT_NE(narrow.error().find("does not fit"), std::string::npos);
}

TEST(Tiling, ParsesPaperNames) {
  double w = 0, h = 0;
  ASSERT_TRUE(ParsePaper("a3", &w, &h));
  EXPECT_EQ(w, 297.0);
  EXPECT_EQ(h, 420.0);
  ASSERT_TRUE(ParsePaper("roll:610", &w, &h));
  EXPECT_EQ(w, 610.0);
  EXPECT_EQ(h, 0.0);
  ASSERT_TRUE(ParsePaper("216x279", &w, &h));
  EXPECT_EQ(w, 216.0);
  for (const char* bad : {"a5", "roll:", "roll:-3", "216x", "x279", "216x279mm"}) {
    EXPECT_FALSE(ParsePaper(bad, &w, &h)) << bad;
  }
}

}  // namespace
}  // namespace rigcal
