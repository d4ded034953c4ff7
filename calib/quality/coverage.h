// SPDX-License-Identifier: Apache-2.0
#pragma once
// The one definition of "enough" for a camera, used wherever rigcal says it:
// the live view and the field page, `rigcal status`, rigcald, the summary of
// `rigcal calibrate` and the report (docs/camera-model.md, "Evaluation").
//
//   coverage  the share of the cells of a kCoverageCols x kCoverageRows
//             grid over the image that hold at least one labelled image
//             point; cells of 120 x 120 px on a 1920 x 1080 image. The
//             live figures count the labelled points of the stored epochs;
//             the report counts the points the adjustment used (so a cell
//             whose every point was rejected, or held out as a check point,
//             is empty there);
//   enough    at least kEnoughEpochs stored epochs with kPointsPerImage
//             labelled points or more, covering at least kEnoughCoverage
//             of the grid, and precise: the median over the grid's cell
//             centres of the projection uncertainty of a point
//             kUncertaintyDistanceMm away at most kEnoughProjectionSigmaPx
//             (calib/report/report.h, ReportThresholds). In the field the
//             precision comes from a calibration over the stored epochs,
//             run once the counts are enough (engine/live_status.h).
//
// Pixels are (col, row) with pixel centres at 0 .. width - 1
// (docs/camera-model.md); a cell spans [k w / cols - 0.5, (k + 1) w / cols - 0.5).

#include <string>
#include <vector>

namespace rigcal {

inline constexpr int kCoverageCols = 16;
inline constexpr int kCoverageRows = 9;
inline constexpr double kEnoughCoverage = 0.5;
inline constexpr int kEnoughEpochs = 5;
// A camera's pose and focal length (7 unknowns) are resected from 12 image
// coordinates, with some to spare for checks.
inline constexpr int kPointsPerImage = 6;
// Precision: the projection σ (px, worst direction) of a point this far
// away, median over the cell centres.
inline constexpr double kEnoughProjectionSigmaPx = 0.4;
inline constexpr double kUncertaintyDistanceMm = 2000.0;

// The pixel (col, row) at the centre of cell (c, r) of a cols x rows grid
// over a `width` x `height` image.
void CellCentre(int width, int height, int cols, int rows, int c, int r, double* col, double* row);

// The ninth of a `width` x `height` image that pixel (col, row) lies in:
// "top left", "top", "top right", "left", "centre", ..., "bottom right".
std::string PartOfImage(int width, int height, double col, double row);

// Counts of image points per cell of a grid over one camera's image.
class CoverageGrid {
 public:
  CoverageGrid(int width, int height, int cols = kCoverageCols, int rows = kCoverageRows);
  // A point at pixel (col, row); points outside the image are not counted.
  void Add(double col, double row);
  double Fraction() const;  // cells with at least one point, 0..1
  int cols() const { return cols_; }
  int rows() const { return rows_; }
  int width() const { return width_; }
  int height() const { return height_; }
  int at(int c, int r) const { return counts_[static_cast<size_t>(r * cols_ + c)]; }
  const std::vector<int>& counts() const { return counts_; }  // row-major

  // Where the image lacks points, for advice: of the empty cells, the ninth
  // of the image ("top left", "top", ..., "centre", ..., "bottom right")
  // that holds the most, and up to two more that hold at least half as
  // many ("bottom left and left"); "" when no cell is empty.
  std::string EmptiestParts() const;

 private:
  int width_, height_, cols_, rows_;
  std::vector<int> counts_;
};

}  // namespace rigcal
