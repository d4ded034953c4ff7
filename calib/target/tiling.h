// SPDX-License-Identifier: Apache-2.0
#pragma once
// Tiles a large one-page sheet (a field plane of 3 x 2 m, a big chessboard)
// onto office paper or a roll, at true size, so it can be printed on an
// ordinary printer and assembled:
//
//  - Every tile shows a rectangle of the sheet, its content area, inside a
//    white margin; neighbouring content areas overlap by overlap_mm.
//  - Marks in the margin (nothing is drawn over the sheet's content): crop
//    marks at the content area's corners, and a registration mark (a ring
//    with a cross) with ticks where the next tile's content area begins, on
//    the right for the next column, at the bottom for the next row. Trim the
//    next tile's left (or top) margin along its crop marks and lay its edge
//    on those ticks.
//  - Every tile carries its name (rows A, B, ..., columns 1, 2, ...: "B3";
//    strips of a roll 1, 2, ...), its place, its neighbours and a 50 mm scale
//    bar in the bottom margin.
//  - The first page is the index: the whole sheet scaled down, with every
//    tile's outline and name.
//
// Page coordinates are those of sheet.h (mm, origin top-left, y down).

#include <Eigen/Core>
#include <string>
#include <vector>

#include "calib/target/sheet.h"
#include "util/expected.h"

namespace rigcal {

struct TileOptions {
  // Paper size (either orientation is tried; the one needing fewer tiles
  // wins, portrait on a tie). paper_height_mm = 0: a roll paper_width_mm
  // wide, cut to length.
  double paper_width_mm = 210.0;
  double paper_height_mm = 297.0;
  double overlap_mm = 10.0;
  double margin_mm = 10.0;  // printers' unprintable border and the marks
  std::string title;        // names the sheet on every page ("plane 0")

  Status Validate() const;
};

// How the sheet is cut. Tile (column c, row r) shows the sheet's rectangle
// from (c·step.x, r·step.y), content.x by content.y mm.
struct TileGrid {
  int columns = 0, rows = 0;
  Eigen::Vector2d paper = Eigen::Vector2d::Zero();    // page size of a tile (mm)
  Eigen::Vector2d content = Eigen::Vector2d::Zero();  // content area of a tile (mm)
  Eigen::Vector2d step = Eigen::Vector2d::Zero();     // content minus overlap
  bool roll = false;

  int count() const { return columns * rows; }
  // "B3" (row B, column 3); strips of a roll are numbered "1", "2", ...
  std::string Name(int column, int row) const;
};

// The grid for a sheet of `size` mm.
Expected<TileGrid> PlanTiles(const Eigen::Vector2d& size, const TileOptions& options);

// The index page, then the tiles row by row. `sheet` must have one page.
Expected<Sheet> TileSheet(const Sheet& sheet, const TileOptions& options, TileGrid* grid = nullptr);

// "a4", "a3", "WxH" (mm) or "roll:W" (mm) -> paper size (height 0 for a
// roll); false when malformed.
bool ParsePaper(const std::string& text, double* width_mm, double* height_mm);

}  // namespace rigcal
