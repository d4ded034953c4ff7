// SPDX-License-Identifier: Apache-2.0
#include "calib/report/figures.h"

#include <ceres/jet.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "calib/adjust/cost.h"
#include "calib/model/lens_models.h"
#include "calib/model/rotation.h"

namespace rigcal {

std::optional<double> ProjectionSigmaPx(const CameraInterior& interior, const ImageGeometry& g,
                                        const Rigid3d& master_from_cam,
                                        const ParameterCovariance& cov,
                                        const Eigen::Vector2d& pixel, double distance_mm,
                                        bool worst) {
  Eigen::Vector3d ray;
  if (!UnprojectPixel(interior, g, pixel, &ray)) return std::nullopt;
  const Eigen::Vector3d x_master = master_from_cam * (distance_mm * ray);
  return VisitLensModel(interior.model, [&]<typename Lens>(LensTag<Lens>) -> std::optional<double> {
    constexpr int n = Lens::kNumParams;
    if (cov.rows() != n + kPoseSize || cov.cols() != n + kPoseSize) return std::nullopt;
    using Jet = ceres::Jet<double, n + kPoseSize>;
    Jet theta[n], pose[kPoseSize];
    for (int k = 0; k < n; ++k) theta[k] = Jet(interior[k], k);
    double pose_value[kPoseSize];
    PoseFromRigid(master_from_cam, pose_value);
    for (int k = 0; k < kPoseSize; ++k) pose[k] = Jet(pose_value[k], n + k);
    const Eigen::Matrix<Jet, 3, 1> p_cam = PointInPoseFrame(pose, x_master.cast<Jet>().eval());
    Jet mx, my, col, row;
    if (!Lens::Project(theta, p_cam, &mx, &my)) return std::nullopt;
    if constexpr (Lens::kImagePlane) {
      PixelFromImagePlane(g, mx, my, &col, &row);
    } else {
      col = mx;
      row = my;
    }
    Eigen::Matrix<double, 2, n + kPoseSize> jac;
    jac.row(0) = col.v.transpose();
    jac.row(1) = row.v.transpose();
    const Eigen::Matrix2d s = jac * cov * jac.transpose();
    if (!worst) return std::sqrt(std::max(s.trace() / 2.0, 0.0));
    const double mean = s.trace() / 2.0;
    const double half = (s(0, 0) - s(1, 1)) / 2.0;
    return std::sqrt(std::max(mean + std::sqrt(half * half + s(0, 1) * s(0, 1)), 0.0));
  });
}

Eigen::Vector2d DistortionPx(const CameraInterior& interior, const ImageGeometry& g,
                             const Eigen::Vector2d& pixel) {
  if (interior.model == LensModelId::kFraser) {
    double x = 0, y = 0, dx = 0, dy = 0;
    ImagePlaneFromPixel(g, pixel.x(), pixel.y(), &x, &y);
    Distortion(interior.data(), x - interior[kX0], y - interior[kY0], &dx, &dy);
    // Image-plane y is up, rows go down.
    return {dx / g.pixel_size_mm, -dy / g.pixel_size_mm};
  }
  // Any model: the measured pixel minus the image of its ray in the pinhole
  // of the same principal distance and point.
  Eigen::Vector3d ray;
  const PinholeInterior pinhole = PinholeOf(interior, g);
  if (!UnprojectPixel(interior, g, pixel, &ray) || !(ray.z() < 0.0))
    return Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  const CameraInterior ideal = InteriorFromPinhole(LensModelId::kFraser, g, pinhole);
  Eigen::Vector2d undistorted;
  if (!ProjectCameraPoint(ideal, g, ray, &undistorted))
    return Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  return pixel - undistorted;
}

Grid SampleGrid(int width, int height, int cols, int rows,
                const std::function<double(const Eigen::Vector2d&)>& f) {
  Grid grid;
  grid.cols = cols;
  grid.rows = rows;
  grid.cell_width = static_cast<double>(width) / cols;
  grid.cell_height = static_cast<double>(height) / rows;
  grid.values.resize(static_cast<size_t>(cols * rows));
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c)
      grid.values[static_cast<size_t>(r * cols + c)] = f(grid.Centre(c, r));
  }
  return grid;
}

std::vector<Segment> ContourSegments(const Grid& grid, double level) {
  std::vector<Segment> out;
  auto lerp = [&](const Eigen::Vector2d& a, double va, const Eigen::Vector2d& b, double vb) {
    const double t = (level - va) / (vb - va);
    return Eigen::Vector2d(a + t * (b - a));
  };
  for (int r = 0; r + 1 < grid.rows; ++r) {
    for (int c = 0; c + 1 < grid.cols; ++c) {
      // Corners counter-clockwise from top-left: tl, tr, br, bl.
      const Eigen::Vector2d p[4] = {grid.Centre(c, r), grid.Centre(c + 1, r),
                                    grid.Centre(c + 1, r + 1), grid.Centre(c, r + 1)};
      const double v[4] = {grid.at(c, r), grid.at(c + 1, r), grid.at(c + 1, r + 1),
                           grid.at(c, r + 1)};
      if (!std::isfinite(v[0] + v[1] + v[2] + v[3])) continue;
      // The crossing points on each edge that the level separates.
      std::vector<Eigen::Vector2d> cross;
      for (int e = 0; e < 4; ++e) {
        const int f = (e + 1) % 4;
        if ((v[e] < level) != (v[f] < level)) cross.push_back(lerp(p[e], v[e], p[f], v[f]));
      }
      if (cross.size() == 2) {
        out.emplace_back(cross[0], cross[1]);
      } else if (cross.size() == 4) {
        // A saddle: the centre's value decides which corners connect.
        const double centre = (v[0] + v[1] + v[2] + v[3]) / 4.0;
        if ((centre < level) == (v[0] < level)) {
          out.emplace_back(cross[0], cross[1]);
          out.emplace_back(cross[2], cross[3]);
        } else {
          out.emplace_back(cross[3], cross[0]);
          out.emplace_back(cross[1], cross[2]);
        }
      }
    }
  }
  return out;
}

Histogram MakeHistogram(const std::vector<double>& values, double lo, double hi, int bins) {
  Histogram h;
  h.lo = lo;
  h.width = bins > 0 ? (hi - lo) / bins : 0.0;
  h.counts.assign(static_cast<size_t>(std::max(bins, 0)), 0);
  if (!(h.width > 0.0)) return h;
  for (const double v : values) {
    if (!std::isfinite(v) || v < lo || v >= hi) continue;
    const auto b = std::min(static_cast<size_t>((v - lo) / h.width), h.counts.size() - 1);
    ++h.counts[b];
  }
  return h;
}

double NormalBinCount(double x, double sigma, double width, size_t n) {
  if (!(sigma > 0.0)) return 0.0;
  const double z = x / sigma;
  return static_cast<double>(n) * width * std::exp(-0.5 * z * z) /
         (sigma * std::sqrt(2.0 * std::numbers::pi));
}

}  // namespace rigcal
