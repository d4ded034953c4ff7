// SPDX-License-Identifier: Apache-2.0
// The self-calibrating adjustment of an unsurveyed field (docs/formats.md,
// "Unsurveyed fields"; unsurveyed_start.h, adjustment.h) on the simulator's
// ring in a room whose markers were placed by hand (σ 3 mm in the plane,
// 1.5 mm across) and one scale bar measured to 0.05 mm, against the same
// images with a surveyed field (σ 0.3 mm): the interior and relative
// orientations about as good, the estimated points close to the truth after
// a similarity, their σ honest, the scale from the bar.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <map>

#include "calib/adjust/adjustment.h"
#include "calib/adjust/initialise.h"
#include "calib/model/rotation.h"
#include "calib/result/truth_comparison.h"
#include "calib/sim/random.h"
#include "calib/sim/unsurveyed.h"
#include "tests/calib/adjust/sim_data.h"

namespace rigcal {
namespace {

struct Outcome {
  double sigma0_px = 0.0;
  double f_rms_mm = 0.0, pp_rms_mm = 0.0;      // interior against the truth, over the cameras
  double t_rms_mm = 0.0, angle_rms_deg = 0.0;  // relative orientations against the truth
  AdjustmentResult result;
};

Outcome Errors(const SyntheticScene& scene, const AdjustmentResult& result) {
  Outcome run;
  run.sigma0_px = result.sigma0_px;
  int n = 0, slaves = 0;
  for (size_t cam = 0; cam < scene.rig.cameras.size(); ++cam) {
    const SimCamera& truth = scene.rig.cameras[cam];
    const CameraAdjustment& c = result.cameras[cam];
    run.f_rms_mm += std::pow(c.interior[kF] - truth.interior[kF], 2);
    run.pp_rms_mm += std::pow(c.interior[kX0] - truth.interior[kX0], 2) +
                     std::pow(c.interior[kY0] - truth.interior[kY0], 2);
    ++n;
    if (static_cast<int>(cam) == scene.rig.master || !c.master_from_cam) continue;
    run.t_rms_mm +=
        (c.master_from_cam->translation - truth.master_from_cam.translation).squaredNorm();
    const Eigen::AngleAxisd d(c.master_from_cam->rotation.transpose() *
                              truth.master_from_cam.rotation);
    run.angle_rms_deg += std::pow(d.angle() * 180.0 / M_PI, 2);
    ++slaves;
  }
  run.f_rms_mm = std::sqrt(run.f_rms_mm / n);
  run.pp_rms_mm = std::sqrt(run.pp_rms_mm / n);
  run.t_rms_mm = std::sqrt(run.t_rms_mm / std::max(slaves, 1));
  run.angle_rms_deg = std::sqrt(run.angle_rms_deg / std::max(slaves, 1));
  run.result = result;
  return run;
}

// The estimated field against where the scene's markers hang.
Expected<FieldComparison> AgainstTruth(const SyntheticScene& scene, const FieldEstimate& field) {
  std::map<uint16_t, EstimatedPoint> estimated;
  std::map<uint16_t, Eigen::Vector3d> hanging;
  for (const FieldEstimate::Point& p : field.points) {
    estimated[p.code] = {p.xyz_mm, p.sigma_mm};
    hanging[p.code] = *scene.field.truth.FindByCode(p.code)->position;
  }
  return CompareFieldPoints(estimated, hanging);
}

AdjustmentResult SelfOrSurveyed(const CalibrationData& data, int master) {
  const auto start = Initialise(data, master);
  EXPECT_TRUE(start.ok()) << start.error();
  if (!start.ok()) return {};
  AdjustmentOptions options;
  options.master = master;
  const auto result = Adjust(data, *start, options);
  EXPECT_TRUE(result.ok()) << result.error();
  return result.ok() ? *result : AdjustmentResult{};
}

TEST(SelfCalibration, AnUnsurveyedRoomCalibratesTheRigAndSurveysTheField) {
  SceneOptions options = testing::SmallSceneOptions(5, 1, 6);
  options.field.floor_rows = 0;  // the ring at standing height sees too little of a floor
  auto scene = MakeSyntheticScene(options);
  ASSERT_TRUE(scene.ok()) << scene.error();
  const auto room = MakeUnsurveyedRoom(&*scene, UnsurveyedOptions{});
  ASSERT_TRUE(room.ok()) << room.error();
  const Observations noisy = NoisyObservations(*scene, 0.1, 11);

  // The unsurveyed field, as a user would give it.
  CalibrationData unsurveyed = testing::CalibrationDataFromScene(*scene, noisy);
  unsurveyed.control = ControlPointsFromField(room->nominal);
  unsurveyed.planes = room->nominal.planes;
  unsurveyed.distances = room->nominal.distances;
  ASSERT_TRUE(unsurveyed.self_calibrating());
  // The same images against a survey of the markers where they hang (σ 0.3 mm).
  CalibrationData surveyed = testing::CalibrationDataFromScene(*scene, noisy);
  surveyed.control.clear();
  Random survey_noise(3);
  for (const FieldMarker& m : scene->field.truth.markers) {
    if (m.kind != MarkerKind::kCommon) continue;
    const Eigen::Vector3d noise(survey_noise.Normal(0.3), survey_noise.Normal(0.3),
                                survey_noise.Normal(0.3));
    surveyed.control[m.code] = ControlPoint{m.code, *m.position + noise, 0.3};
  }

  const Outcome self = Errors(*scene, SelfOrSurveyed(unsurveyed, scene->rig.master));
  const Outcome survey = Errors(*scene, SelfOrSurveyed(surveyed, scene->rig.master));
  ASSERT_TRUE(self.result.field);
  std::printf(
      "unsurveyed: sigma0 %.4f px, f %.4f mm, pp %.4f mm, T %.3f mm, angles %.4f deg RMS\n"
      "surveyed:   sigma0 %.4f px, f %.4f mm, pp %.4f mm, T %.3f mm, angles %.4f deg RMS\n",
      self.sigma0_px, self.f_rms_mm, self.pp_rms_mm, self.t_rms_mm, self.angle_rms_deg,
      survey.sigma0_px, survey.f_rms_mm, survey.pp_rms_mm, survey.t_rms_mm, survey.angle_rms_deg);
  EXPECT_NEAR(self.sigma0_px, 0.1, 0.02);

  // The points against the truth, after the similarity that maps the
  // estimate onto it (the object frame is the first plane's).
  const FieldEstimate& field = *self.result.field;
  const auto against_truth = AgainstTruth(*scene, field);
  ASSERT_TRUE(against_truth.ok()) << against_truth.error();
  const double point_rms = against_truth->rms_mm;
  const double ratio_rms = against_truth->error_over_sigma_rms;
  const double scale = 1.0 + 1e-6 * against_truth->scale_ppm;
  std::printf(
      "field: %zu points within %.3f mm RMS of the truth after a similarity (scale %.1f "
      "ppm off, stated sigma %.1f ppm), error/sigma RMS %.2f, largest sigma %.3f mm\n",
      field.points.size(), point_rms, 1e6 * (scale - 1.0), field.scale_sigma_ppm, ratio_rms,
      field.max_sigma_mm());
  for (const FieldEstimate::Plane& p : field.planes)
    std::printf("  plane %s: %d points, flatness %.3f mm\n", p.name.c_str(), p.points,
                p.flatness_rms_mm);
  ASSERT_EQ(field.distances.size(), 1u);
  std::printf("  bar: given %.3f, estimated %.3f mm\n", field.distances[0].given_mm,
              field.distances[0].estimated_mm);
  EXPECT_LT(self.f_rms_mm, 1.5 * survey.f_rms_mm + 1e-3);
  EXPECT_LT(self.t_rms_mm, 1.5 * survey.t_rms_mm + 0.05);
  EXPECT_LT(self.angle_rms_deg, 1.5 * survey.angle_rms_deg + 1e-3);
  // About ten images per camera: many points are seen two or three times and
  // lean on their 3 mm nominal positions.
  EXPECT_LT(point_rms, 1.0);
  // Honest σ (issue 31: error/σ RMS between 0.5 and 2).
  EXPECT_GT(ratio_rms, 0.5);
  EXPECT_LT(ratio_rms, 2.0);
  EXPECT_LT(std::abs(scale - 1.0), 3.0 * 1e-6 * field.scale_sigma_ppm + 5e-6);
  EXPECT_LT(std::abs(scale - 1.0), 100e-6);
  EXPECT_LT(std::abs(field.distances[0].residual_mm()), 3.0 * field.distances[0].sigma_mm);
}

// The field file states sigmas that are not how the markers hang (3 mm in
// the plane, 1.5 mm across): too small by 3, or too large by 3. The
// variance components of the nominal positions find the factor, the points
// are weighted so, and their stated σ stay honest.
TEST(SelfCalibration, MisstatedNominalSigmasAreEstimatedAndTheFieldStaysHonest) {
  SceneOptions options = testing::SmallSceneOptions(5, 1, 6);
  options.field.floor_rows = 0;
  auto scene = MakeSyntheticScene(options);
  ASSERT_TRUE(scene.ok()) << scene.error();
  const auto room = MakeUnsurveyedRoom(&*scene, UnsurveyedOptions{});
  ASSERT_TRUE(room.ok()) << room.error();
  const Observations noisy = NoisyObservations(*scene, 0.1, 11);
  for (const double stated_over_true : {1.0 / 3.0, 3.0}) {
    Field nominal = room->nominal;
    for (FieldMarker& m : nominal.markers) {
      if (!m.on_plane) continue;
      m.on_plane->sigma_mm *= stated_over_true;
      m.on_plane->sigma_n_mm *= stated_over_true;
    }
    CalibrationData data = testing::CalibrationDataFromScene(*scene, noisy);
    data.control = ControlPointsFromField(nominal);
    data.planes = nominal.planes;
    data.distances = nominal.distances;
    const AdjustmentResult result = SelfOrSurveyed(data, scene->rig.master);
    ASSERT_TRUE(result.field);
    const FieldEstimate& field = *result.field;
    const auto against_truth = AgainstTruth(*scene, field);
    ASSERT_TRUE(against_truth.ok()) << against_truth.error();
    std::printf(
        "stated sigma %.2f x true: factors %.3f in the plane (redundancy %.0f), %.3f across "
        "(%.0f); points %.3f mm RMS, error/sigma RMS %.2f\n",
        stated_over_true, field.nominal_sigma_factor_in, field.nominal_redundancy_in,
        field.nominal_sigma_factor_across, field.nominal_redundancy_across, against_truth->rms_mm,
        against_truth->error_over_sigma_rms);
    // The factor that brings the stated σ back to the true one, within 25 %.
    EXPECT_NEAR(field.nominal_sigma_factor_in * stated_over_true, 1.0, 0.25);
    EXPECT_NEAR(field.nominal_sigma_factor_across * stated_over_true, 1.0, 0.25);
    EXPECT_GT(against_truth->error_over_sigma_rms, 0.5);
    EXPECT_LT(against_truth->error_over_sigma_rms, 2.0);
    EXPECT_LT(against_truth->rms_mm, 1.0);
  }
}

}  // namespace
}  // namespace rigcal
