// SPDX-License-Identifier: Apache-2.0
#pragma once
// The numbers the report plots, apart from drawing them: the projection
// uncertainty propagated from the covariance, the distortion field, cell
// counts, histograms and contour lines. Tests check these values directly.
//
// Units: pixels (col, row) as in docs/camera-model.md; distances mm.

#include <Eigen/Core>
#include <functional>
#include <optional>
#include <utility>
#include <vector>

#include "calib/model/camera_model.h"
#include "calib/model/rigid3.h"
#include "calib/report/residuals.h"

namespace rigcal {

// The standard deviation (px) of the projection of a point that sits at
// `distance_mm` from the camera along the ray of `pixel`, fixed in the
// master's frame (the rig frame), when the camera's interior and relative
// orientation vary with covariance `cov` (residuals.h: the n interior parameters, then the 6
// relative): the mrcal idea of projection uncertainty, for a rig. The relative orientation makes it
// depend on distance (a slave's T moves near points more); for the master and method A only the
// interior contributes. `worst` gives the worst direction's σ, sqrt of the largest eigenvalue of
// the 2x2 covariance of (col, row) (mrcal's default); otherwise sqrt(trace / 2). nullopt where the
// point does not project.
std::optional<double> ProjectionSigmaPx(const CameraInterior& interior, const ImageGeometry& g,
                                        const Rigid3d& master_from_cam,
                                        const ParameterCovariance& cov,
                                        const Eigen::Vector2d& pixel, double distance_mm,
                                        bool worst = true);

// The lens distortion at a measured pixel: (Δx, Δy) of docs/camera-model.md in
// pixels along (col, row), i.e. where the lens moved the point from its
// undistorted place.
Eigen::Vector2d DistortionPx(const CameraInterior& interior, const ImageGeometry& g,
                             const Eigen::Vector2d& pixel);

// Values over a regular grid of cell centres covering a W x H image.
struct Grid {
  int cols = 0, rows = 0;
  double cell_width = 0, cell_height = 0;  // px
  std::vector<double> values;              // row-major, NaN = none

  double at(int c, int r) const { return values[static_cast<size_t>(r * cols + c)]; }
  Eigen::Vector2d Centre(int c, int r) const {
    return {(c + 0.5) * cell_width - 0.5, (r + 0.5) * cell_height - 0.5};
  }
};
Grid SampleGrid(int width, int height, int cols, int rows,
                const std::function<double(const Eigen::Vector2d&)>& f);

// Contour line pieces of `grid` at `level` (marching squares between cell
// centres), in pixel coordinates.
using Segment = std::pair<Eigen::Vector2d, Eigen::Vector2d>;
std::vector<Segment> ContourSegments(const Grid& grid, double level);

struct Histogram {
  double lo = 0, width = 0;  // first bin's lower edge, bin width
  std::vector<int> counts;
};
// `bins` equal bins over [lo, hi); values outside are left out.
Histogram MakeHistogram(const std::vector<double>& values, double lo, double hi, int bins);

// Count of a normal N(0, sigma) sample of size n expected in a bin of
// `width` centred at x.
double NormalBinCount(double x, double sigma, double width, size_t n);

}  // namespace rigcal
