// SPDX-License-Identifier: Apache-2.0
#pragma once
// The default simulated ring as a calibration result, and the probes the
// export tests compare consumers' readings with: points over the whole image
// of each camera, and points in the master's frame.

#include <Eigen/Core>
#include <stdexcept>
#include <vector>

#include "calib/model/frames.h"
#include "calib/model/rig.h"
#include "calib/result/result.h"
#include "calib/sim/rig_generator.h"
#include "calib/sim/scene.h"

namespace rigcal::testing {

// The truth of a simulated ring as result.json would hold it.
inline CalibrationResult RingResult(const RigOptions& options, uint64_t seed) {
  const auto rig = MakeRig(options, seed);
  if (!rig.ok()) throw std::runtime_error(rig.error());
  CalibrationResult result;
  result.master = rig->master;
  for (size_t i = 0; i < rig->cameras.size(); ++i) {
    const SimCamera& sc = rig->cameras[i];
    ResultCamera c;
    c.index = static_cast<int>(i);
    c.geometry = sc.geometry;
    c.interior = sc.interior;
    c.r = sc.master_from_cam.rotation;
    c.t_mm = sc.master_from_cam.translation;
    result.cameras.push_back(c);
  }
  return result;
}

// `rigcal simulate`'s default ring (8 cameras, seed 1).
inline CalibrationResult DefaultRingResult() {
  const SceneOptions defaults;
  return RingResult(defaults.rig, defaults.seed);
}

// Points in a camera's OpenCV frame that rigcal's model images all over the
// picture (a grid with the corner pixels, at depths from 0.3 to 8 m), with
// the pixels rigcal's projection (Newton, docs/camera-model.md) gives them.
struct ProjectionProbes {
  std::vector<Eigen::Vector3d> points_cv;  // mm
  std::vector<Eigen::Vector2d> pixels;     // rigcal's projection
};

inline ProjectionProbes MakeProjectionProbes(const ResultCamera& camera) {
  ProjectionProbes probes;
  const int nx = 40, ny = 24;
  const double w = camera.geometry.width - 1.0, h = camera.geometry.height - 1.0;
  int k = 0;
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i, ++k) {
      // Off the fit's grid inside, on it at the border (corners included).
      const double col = (i == 0 || i == nx) ? w * i / nx : w * (i + 0.37) / nx;
      const double row = (j == 0 || j == ny) ? h * j / ny : h * (j + 0.61) / ny;
      double x, y;
      ImagePlaneFromPixel(camera.geometry, col, row, &x, &y);
      const Eigen::Vector3d ray = RayFromMeasured(camera.interior.data(), x, y);
      const double depth = 300.0 + 7700.0 * ((k * 37) % 101) / 100.0;
      const Eigen::Vector3d p = ray * (depth / -ray.z());
      Eigen::Vector2d pixel;
      if (!ProjectToPixel(camera.interior, camera.geometry, Rigid3d{}, p, &pixel)) continue;
      probes.points_cv.push_back(CvFromRigcalAxes() * p);
      probes.pixels.push_back(pixel);
    }
  }
  return probes;
}

// Points in the master's OpenCV frame (mm), a few metres around the rig.
inline std::vector<Eigen::Vector3d> MasterProbes() {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 64; ++i) {
    points.emplace_back(-4000.0 + 8000.0 * ((i * 17) % 64) / 63.0,
                        -2000.0 + 4000.0 * ((i * 29) % 64) / 63.0,
                        -6000.0 + 12000.0 * ((i * 43) % 64) / 63.0);
  }
  return points;
}

// x_i of each master probe through rigcal: P_master = F x_0,
// P_i = R_iᵀ (P_master - T_i), x_i = F P_i.
inline Eigen::Vector3d RigcalCamFromMaster(const ResultCamera& camera, const Eigen::Vector3d& x0) {
  const Eigen::Matrix3d f = CvFromRigcalAxes();
  const Eigen::Vector3d p_master = f * x0;
  const Eigen::Vector3d p_cam = camera.r.transpose() * (p_master - camera.t_mm);
  return f * p_cam;
}

}  // namespace rigcal::testing
