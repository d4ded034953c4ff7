// SPDX-License-Identifier: Apache-2.0
// Accuracy on simulator data (issue 5, item 9): with 0.1 px Gaussian noise on
// the true image points, every estimated interior and relative parameter lies
// within 3 of its own σ of the truth in at least 95% of cases over 20 seeds;
// and method B's relative orientation varies less over batches than method A's.

#include <gtest/gtest.h>

#include <cmath>

#include "calib/adjust/adjustment.h"
#include "calib/adjust/calibrate.h"
#include "calib/adjust/rotation_average.h"
#include "calib/model/rotation.h"
#include "tests/calib/adjust/sim_data.h"

namespace rigcal {
namespace {

struct Tally {
  int within = 0;
  int total = 0;
  void Add(double estimate, double truth, double sigma) {
    ++total;
    within += std::isfinite(sigma) && std::abs(estimate - truth) <= 3.0 * sigma;
  }
};

TEST(Accuracy, EveryParameterWithinThreeSigmaOfTruthOver20Seeds) {
  Tally tally;
  double sigma0_sum = 0.0;
  const uint64_t seeds = testing::kSanitizedBuild ? 2 : 20;
  for (uint64_t seed = 1; seed <= seeds; ++seed) {
    const auto scene = MakeSyntheticScene(testing::SmallSceneOptions(seed));
    ASSERT_TRUE(scene.ok()) << scene.error();
    const CalibrationData data =
        testing::CalibrationDataFromScene(*scene, NoisyObservations(*scene, 0.1, seed + 100));
    const auto start = Initialise(data, scene->rig.master);
    ASSERT_TRUE(start.ok()) << start.error();
    AdjustmentOptions options;
    options.master = scene->rig.master;
    const auto result = Adjust(data, *start, options);
    ASSERT_TRUE(result.ok()) << result.error();
    ASSERT_TRUE(result->covariance_ok);
    sigma0_sum += result->sigma0_px;
    for (size_t cam = 0; cam < scene->rig.cameras.size(); ++cam) {
      const SimCamera& truth = scene->rig.cameras[cam];
      const CameraAdjustment& c = result->cameras[cam];
      for (int k = 0; k < kNumInteriorParams; ++k) {
        tally.Add(c.interior[k], truth.interior[k], c.interior_sigma[static_cast<size_t>(k)]);
      }
      if (static_cast<int>(cam) == scene->rig.master) continue;
      ASSERT_TRUE(c.master_from_cam);
      for (int k = 0; k < 3; ++k) {
        tally.Add(c.master_from_cam->translation(k), truth.master_from_cam.translation(k),
                  c.relative_sigma(k));
      }
      const Eigen::Vector3d angles = PhiOmegaKappaDegFromRotation(c.master_from_cam->rotation);
      const Eigen::Vector3d true_angles =
          PhiOmegaKappaDegFromRotation(truth.master_from_cam.rotation);
      for (int k = 0; k < 3; ++k) {
        tally.Add(std::remainder(angles(k) - true_angles(k), 360.0), 0.0, c.relative_sigma(3 + k));
      }
    }
  }
  const double fraction = static_cast<double>(tally.within) / tally.total;
  RecordProperty("within_3_sigma", std::to_string(fraction));
  std::printf("within 3 sigma: %d of %d (%.2f%%), mean sigma0 %.4f px\n", tally.within, tally.total,
              100.0 * fraction, sigma0_sum / seeds);
  EXPECT_GE(fraction, 0.95);
  EXPECT_NEAR(sigma0_sum / seeds, 0.1, 0.01);
}

}  // namespace
}  // namespace rigcal

namespace rigcal {
namespace {

// The paper's Fig. 5 in numbers: over three batches of three stations, the
// relative orientation of every slave varies less with method B than with
// method A, summed over the rig, in every seed.
TEST(Accuracy, MethodBRelativeOrientationVariesLessOverBatchesThanMethodA) {
  for (uint64_t seed : {3, 4}) {
    if (testing::kSanitizedBuild && seed > 3) break;
    const auto scene = MakeSyntheticScene(
        testing::SmallSceneOptions(seed, /*batches=*/testing::kSanitizedBuild ? 2 : 3));
    ASSERT_TRUE(scene.ok()) << scene.error();
    const CalibrationData data =
        testing::CalibrationDataFromScene(*scene, NoisyObservations(*scene, 0.1, seed));
    AdjustmentOptions options;
    options.master = scene->rig.master;
    const auto batches = AnalyseBatches(data, options);
    ASSERT_TRUE(batches.ok()) << batches.error();
    double t_rig = 0.0, t_single = 0.0, a_rig = 0.0, a_single = 0.0;
    for (size_t cam = 0; cam < scene->rig.cameras.size(); ++cam) {
      if (static_cast<int>(cam) == scene->rig.master) continue;
      t_rig += batches->rig.spread[cam].head<3>().norm();
      t_single += batches->single.spread[cam].head<3>().norm();
      a_rig += batches->rig.spread[cam].tail<3>().norm();
      a_single += batches->single.spread[cam].tail<3>().norm();
    }
    std::printf(
        "seed %d: spread of T over batches B %.3f mm, A %.3f mm; angles B %.4f deg, A %.4f deg\n",
        static_cast<int>(seed), t_rig / 7, t_single / 7, a_rig / 7, a_single / 7);
    EXPECT_LT(t_rig, t_single) << "seed " << seed;
    EXPECT_LT(a_rig, a_single) << "seed " << seed;
  }
}

}  // namespace
}  // namespace rigcal
