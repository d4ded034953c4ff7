// SPDX-License-Identifier: Apache-2.0
// Each lens model calibrates a rig of its own lenses (lens_models.h): on the
// simulator's ring with 0.1 px noise on the true image points, method B with
// the cameras' own model reaches σ0 at the noise, the estimated lenses lie
// within 0.15 px RMS of the true ones over their image points, the interior
// and relative parameters within 3 of their σ of the truth (not the rational
// model's, whose prior picks one of nearly equal fits), and on 190° lenses
// the principal point within 0.1 px.

#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <cmath>
#include <cstdio>

#include "calib/adjust/adjustment.h"
#include "calib/adjust/initialise.h"
#include "calib/model/lens_models.h"
#include "calib/model/rotation.h"
#include "tests/calib/adjust/lens_error.h"
#include "tests/calib/adjust/sim_data.h"

namespace rigcal {
namespace {

struct LensCase {
  LensModelId model;
  double hfov_deg;
  double max_principal_point_px;  // off the truth
  bool parameters_determined;     // each within 3σ of the truth (not so where a
                                  // prior picks one of equal fits)
};

struct Outcome {
  double sigma0_px = 0.0;
  int within = 0, total = 0;
  double worst_principal_point_px = 0.0;
  double worst_model_rms_px = 0.0;  // estimated lens against the true one
};

Outcome CalibrateOwnModel(const LensCase& lens, uint64_t seed) {
  Outcome out;
  SceneOptions options = testing::SmallSceneOptions(seed);
  options.rig.interior.model = lens.model;
  options.rig.interior.hfov_deg = lens.hfov_deg;
  const auto scene = MakeSyntheticScene(options);
  EXPECT_TRUE(scene.ok()) << scene.error();
  if (!scene.ok()) return out;
  const CalibrationData data =
      testing::CalibrationDataFromScene(*scene, NoisyObservations(*scene, 0.1, seed + 100));
  const std::vector<LensModelId> models(scene->rig.cameras.size(), lens.model);
  const auto start = Initialise(data, scene->rig.master, {}, models);
  EXPECT_TRUE(start.ok()) << LensModelName(lens.model) << ": " << start.error();
  if (!start.ok()) return out;
  AdjustmentOptions adjustment;
  adjustment.master = scene->rig.master;
  const auto result = Adjust(data, *start, adjustment);
  EXPECT_TRUE(result.ok()) << LensModelName(lens.model) << ": " << result.error();
  if (!result.ok()) return out;
  EXPECT_TRUE(result->covariance_ok) << LensModelName(lens.model);
  out.sigma0_px = result->sigma0_px;
  const auto add = [&](double estimate, double truth, double sigma) {
    ++out.total;
    out.within += std::isfinite(sigma) && std::abs(estimate - truth) <= 3.0 * sigma;
  };
  for (size_t cam = 0; cam < scene->rig.cameras.size(); ++cam) {
    const SimCamera& truth = scene->rig.cameras[cam];
    const CameraAdjustment& c = result->cameras[cam];
    EXPECT_EQ(c.interior.model, lens.model);
    for (int k = 0; k < c.interior.size(); ++k)
      add(c.interior[k], truth.interior[k], c.interior_sigma[static_cast<size_t>(k)]);
    std::vector<Eigen::Vector2d> pixels;
    for (const ObservedEpoch& epoch : data.epochs) {
      for (const Shot& shot : epoch.shots) {
        if (shot.camera != static_cast<int>(cam)) continue;
        for (const ImagePoint& p : shot.points) pixels.push_back(p.pixel);
      }
    }
    out.worst_model_rms_px =
        std::max(out.worst_model_rms_px, testing::ModelRmsPx(c.interior, truth, pixels));
    const PinholeInterior a = PinholeOf(c.interior, truth.geometry);
    const PinholeInterior b = PinholeOf(truth.interior, truth.geometry);
    out.worst_principal_point_px =
        std::max(out.worst_principal_point_px,
                 Eigen::Vector2d(a.x0 - b.x0, a.y0 - b.y0).norm() / truth.geometry.pixel_size_mm);
    if (static_cast<int>(cam) == scene->rig.master) continue;
    EXPECT_TRUE(c.master_from_cam.has_value());
    if (!c.master_from_cam) continue;
    for (int k = 0; k < 3; ++k) {
      add(c.master_from_cam->translation(k), truth.master_from_cam.translation(k),
          c.relative_sigma(k));
    }
    const Eigen::Vector3d angles = PhiOmegaKappaDegFromRotation(c.master_from_cam->rotation);
    const Eigen::Vector3d true_angles =
        PhiOmegaKappaDegFromRotation(truth.master_from_cam.rotation);
    for (int k = 0; k < 3; ++k)
      add(std::remainder(angles(k) - true_angles(k), 360.0), 0.0, c.relative_sigma(3 + k));
  }
  return out;
}

TEST(LensModelAccuracy, EachModelRecoversItsOwnLenses) {
  const uint64_t seeds = testing::kSanitizedBuild ? 1 : 2;
  for (const LensCase lens : {LensCase{LensModelId::kFraserK3, 60.0, 1.0, true},
                              LensCase{LensModelId::kOpenCv, 100.0, 0.5, true},
                              LensCase{LensModelId::kOpenCvRational, 120.0, 0.5, false},
                              LensCase{LensModelId::kKannalaBrandt, 120.0, 0.5, true},
                              LensCase{LensModelId::kKannalaBrandt, 190.0, 0.1, true},
                              LensCase{LensModelId::kDoubleSphere, 190.0, 0.1, true}}) {
    Outcome all;
    double sigma0 = 0.0;
    for (uint64_t seed = 1; seed <= seeds; ++seed) {
      const Outcome o = CalibrateOwnModel(lens, seed);
      sigma0 += o.sigma0_px / static_cast<double>(seeds);
      all.within += o.within;
      all.total += o.total;
      all.worst_principal_point_px =
          std::max(all.worst_principal_point_px, o.worst_principal_point_px);
      all.worst_model_rms_px = std::max(all.worst_model_rms_px, o.worst_model_rms_px);
    }
    const double fraction = all.total > 0 ? static_cast<double>(all.within) / all.total : 0.0;
    std::printf(
        "%-16s %5.0f deg: sigma0 %.4f px, %d of %d within 3 sigma (%.1f %%), principal "
        "point off by %.3f px, model by %.3f px RMS at most\n",
        std::string(LensModelName(lens.model)).c_str(), lens.hfov_deg, sigma0, all.within,
        all.total, 100.0 * fraction, all.worst_principal_point_px, all.worst_model_rms_px);
    EXPECT_NEAR(sigma0, 0.1, 0.015) << LensModelName(lens.model) << " " << lens.hfov_deg;
    if (lens.parameters_determined) {
      EXPECT_GE(fraction, 0.9) << LensModelName(lens.model) << " " << lens.hfov_deg;
    }
    EXPECT_LT(all.worst_principal_point_px, lens.max_principal_point_px)
        << LensModelName(lens.model) << " " << lens.hfov_deg;
    EXPECT_LT(all.worst_model_rms_px, 0.15) << LensModelName(lens.model) << " " << lens.hfov_deg;
  }
}

}  // namespace
}  // namespace rigcal
