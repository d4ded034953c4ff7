// SPDX-License-Identifier: Apache-2.0
// Control points with an a-priori σ (field.csv `sigma_mm`, docs/camera-model.md):
// weighted observations whose coordinates are adjusted with the rest.
// Simulator truth: image points from the true field with 0.1 px noise, the
// field file surveyed with 0.5 mm noise per axis and sigma_mm = 0.5.

#include <gtest/gtest.h>

#include <cmath>

#include "calib/adjust/adjustment.h"
#include "calib/adjust/calibrate.h"
#include "calib/adjust/initialise.h"
#include "calib/present/calibration_result.h"
#include "calib/present/summary.h"
#include "tests/calib/adjust/sim_data.h"

namespace rigcal {
namespace {

constexpr double kSurveySigmaMm = 0.5;

struct SurveyedScene {
  SyntheticScene scene;
  CalibrationData data;
};

// Sanitizer builds run the adjustments some 30 times slower: fewer stations.
SurveyedScene MakeSurveyedScene(uint64_t seed) {
  SceneOptions options = testing::SmallSceneOptions(seed, 1, testing::kSanitizedBuild ? 2 : 3);
  options.field.survey_sigma_mm = kSurveySigmaMm;
  auto scene = MakeSyntheticScene(options);
  if (!scene.ok()) throw std::runtime_error(scene.error());
  SurveyedScene s{std::move(*scene), {}};
  s.data = testing::CalibrationDataFromScene(s.scene, NoisyObservations(s.scene, 0.1, seed + 50));
  return s;
}

Eigen::Vector3d TruePosition(const SurveyedScene& s, uint16_t code) {
  return *s.scene.field.truth.FindByCode(code)->position;
}

TEST(WeightedControl, AdjustsThePointsTowardsTheTruthAndCountsThemAsUnknowns) {
  const SurveyedScene s = MakeSurveyedScene(11);
  for (const auto& [code, cp] : s.data.control) {
    ASSERT_TRUE(cp.sigma_mm);
    ASSERT_DOUBLE_EQ(*cp.sigma_mm, kSurveySigmaMm);
  }
  const auto start = Initialise(s.data, s.scene.rig.master);
  ASSERT_TRUE(start.ok()) << start.error();
  AdjustmentOptions options;
  options.master = s.scene.rig.master;
  const auto result = Adjust(s.data, *start, options);
  ASSERT_TRUE(result.ok()) << result.error();
  ASSERT_TRUE(result->covariance_ok);
  ASSERT_FALSE(result->adjusted_control.empty());

  // h_B + 3 per weighted point; n: two per image point plus three per prior.
  const int m = s.data.num_cameras();
  int epochs = 0, image_points = 0;
  for (const auto& w : result->world_from_master) epochs += w.has_value();
  for (const CameraAdjustment& c : result->cameras) image_points += c.observations + c.rejected;
  const int p = static_cast<int>(result->adjusted_control.size());
  EXPECT_EQ(result->unknowns, 9 * m + 6 * epochs + 6 * (m - 1) + 3 * p);
  EXPECT_EQ(result->observations, 2 * image_points + 3 * p);
  EXPECT_NEAR(result->sigma0_px, 0.1, 0.015);

  double surveyed_sq = 0.0, adjusted_sq = 0.0;
  int within = 0, total = 0;
  for (const AdjustedControlPoint& a : result->adjusted_control) {
    const Eigen::Vector3d truth = TruePosition(s, a.code);
    surveyed_sq += (a.surveyed_mm - truth).squaredNorm();
    adjusted_sq += (a.adjusted_mm - truth).squaredNorm();
    for (int k = 0; k < 3; ++k) {
      ASSERT_TRUE(std::isfinite(a.sigma_mm(k)));
      EXPECT_LT(a.sigma_mm(k), kSurveySigmaMm);  // the images add information
      ++total;
      within += std::abs(a.adjusted_mm(k) - truth(k)) <= 3.0 * a.sigma_mm(k);
    }
  }
  const double surveyed_rms = std::sqrt(surveyed_sq / (3.0 * p));
  const double adjusted_rms = std::sqrt(adjusted_sq / (3.0 * p));
  std::printf(
      "%d weighted points: RMS to truth %.3f mm surveyed, %.3f mm adjusted; %d of %d within 3 "
      "sigma\n",
      p, surveyed_rms, adjusted_rms, within, total);
  EXPECT_NEAR(surveyed_rms, kSurveySigmaMm, 0.1);
  EXPECT_LT(adjusted_rms, 0.7 * surveyed_rms);
  EXPECT_GE(within, static_cast<int>(0.95 * total));
}

TEST(WeightedControl, ResultFileAndSummaryCarryTheAdjustedPoints) {
  const SurveyedScene s = MakeSurveyedScene(13);
  CalibrateOptions options;
  options.adjustment.master = s.scene.rig.master;
  const auto report = Calibrate(s.data, options);
  ASSERT_TRUE(report.ok()) << report.error();
  const CalibrationResult out = MakeCalibrationResult(s.data, *report);
  const auto& points = out.adjustment.extra.at("weighted_control_points");
  ASSERT_EQ(points.size(), report->adjustment.adjusted_control.size());
  const AdjustedControlPoint& first = report->adjustment.adjusted_control.front();
  EXPECT_EQ(points[0].at("code").get<std::string>(), FormatExternalCode(first.code));
  EXPECT_DOUBLE_EQ(points[0].at("adjusted_mm")[2].get<double>(), first.adjusted_mm.z());
  EXPECT_DOUBLE_EQ(points[0].at("sigma_apriori_mm").get<double>(), kSurveySigmaMm);
  EXPECT_NE(FormatSummary(s.data, *report)
                .find("Weighted control points: " + std::to_string(points.size())),
            std::string::npos);
}

TEST(WeightedControl, HoldingNoisySurveyFixedInflatesSigma0) {
  const SurveyedScene s = MakeSurveyedScene(12);
  CalibrationData fixed = s.data;
  for (auto& [code, cp] : fixed.control) cp.sigma_mm.reset();
  AdjustmentOptions options;
  options.master = s.scene.rig.master;
  options.compute_covariance = false;
  const auto start = Initialise(s.data, s.scene.rig.master);
  ASSERT_TRUE(start.ok()) << start.error();
  const auto weighted = Adjust(s.data, *start, options);
  const auto held = Adjust(fixed, *start, options);
  ASSERT_TRUE(weighted.ok()) << weighted.error();
  ASSERT_TRUE(held.ok()) << held.error();
  EXPECT_TRUE(held->adjusted_control.empty());
  EXPECT_EQ(weighted->unknowns - held->unknowns,
            3 * static_cast<int>(weighted->adjusted_control.size()));
  std::printf("sigma0: %.4f px weighted, %.4f px survey held fixed\n", weighted->sigma0_px,
              held->sigma0_px);
  EXPECT_GT(held->sigma0_px, 1.5 * weighted->sigma0_px);
}

}  // namespace
}  // namespace rigcal
