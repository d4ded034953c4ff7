// SPDX-License-Identifier: Apache-2.0
// Methods A and B on the hand-made box fixture: noise-free data must be
// reproduced exactly, gross errors rejected, fixed parameters kept; the
// solver's outcome recorded, and its settings validated.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "calib/adjust/adjustment.h"
#include "calib/adjust/calibrate.h"
#include "calib/present/calibration_result.h"
#include "calib/present/summary.h"
#include "calib/result/result.h"
#include "tests/calib/adjust/fixture.h"

namespace rigcal {
namespace {

struct TinyRig {
  CalibrationData data;
  std::vector<CameraInterior> interiors;
  std::vector<Rigid3d> master_from_cam;
};

TinyRig MakeTinyRig(double noise_px, unsigned seed) {
  TinyRig rig;
  const ImageGeometry g{1920, 1080, 0.0025};
  rig.data.cameras = {g, g};
  rig.interiors = {testing::WebcamInterior(4.1), testing::WebcamInterior(4.25)};
  rig.interiors[1][kX0] = -0.01;
  Rigid3d rel;
  rel.rotation = RotationFromPhiOmegaKappa(0.35, 0.02, -0.01);
  rel.translation = {150.0, 5.0, -20.0};
  rig.master_from_cam = {Rigid3d(), rel};
  rig.data.batch_names = {"tiny"};
  const auto points = testing::BoxPoints();
  for (size_t k = 0; k < points.size(); ++k) {
    rig.data.control[static_cast<uint16_t>(k)] =
        ControlPoint{static_cast<uint16_t>(k), points[k], {}};
  }
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  int epoch_no = 0;
  for (const Eigen::Vector3d& centre :
       {Eigen::Vector3d(400.0, 450.0, 2200.0), Eigen::Vector3d(800.0, 350.0, 2500.0),
        Eigen::Vector3d(600.0, 600.0, 1900.0), Eigen::Vector3d(300.0, 300.0, 2700.0),
        Eigen::Vector3d(900.0, 500.0, 2100.0), Eigen::Vector3d(600.0, 200.0, 2400.0)}) {
    for (double yaw : {-0.25, 0.05}) {
      ObservedEpoch epoch;
      epoch.id = "e" + std::to_string(epoch_no++);
      Rigid3d world_from_master = testing::LookAt(centre, {600.0, 400.0, 300.0});
      Rigid3d turn;
      turn.rotation = RotationFromPhiOmegaKappa(yaw, 0.0, 0.1 * yaw);
      world_from_master = world_from_master * turn;
      for (int cam = 0; cam < 2; ++cam) {
        const Rigid3d world_from_cam =
            world_from_master * rig.master_from_cam[static_cast<size_t>(cam)];
        Shot shot;
        shot.camera = cam;
        for (const auto& [code, cp] : rig.data.control) {
          Eigen::Vector2d px;
          if (!ProjectToPixel(rig.interiors[static_cast<size_t>(cam)], g, world_from_cam,
                              cp.position, &px))
            continue;
          if (px.x() < 0 || px.y() < 0 || px.x() > 1919 || px.y() > 1079) continue;
          shot.points.push_back({code, px + Eigen::Vector2d(noise(rng), noise(rng))});
        }
        epoch.shots.push_back(shot);
      }
      rig.data.epochs.push_back(epoch);
    }
  }
  return rig;
}

// The adjustment of `rig` from its closed-form start by each method, with
// `options` otherwise; the failures are reported and left out.
std::vector<std::pair<Method, Expected<AdjustmentResult>>> AdjustByEachMethod(
    const TinyRig& rig, AdjustmentOptions options = {}) {
  std::vector<std::pair<Method, Expected<AdjustmentResult>>> results;
  const auto start = Initialise(rig.data, 0);
  EXPECT_TRUE(start.ok()) << start.error();
  if (!start.ok()) return results;
  for (Method method : {Method::kRig, Method::kSingle}) {
    options.method = method;
    auto result = Adjust(rig.data, *start, options);
    EXPECT_TRUE(result.ok()) << MethodName(method) << ": " << result.error();
    if (result.ok()) results.emplace_back(method, std::move(result));
  }
  return results;
}

TEST(AdjustTiny, MethodBReproducesNoiseFreeData) {
  const TinyRig rig = MakeTinyRig(0.0, 1);
  const auto start = Initialise(rig.data, 0);
  ASSERT_TRUE(start.ok()) << start.error();
  AdjustmentOptions options;
  const auto result = Adjust(rig.data, *start, options);
  ASSERT_TRUE(result.ok()) << result.error();
  for (int cam = 0; cam < 2; ++cam) {
    const CameraAdjustment& c = result->cameras[static_cast<size_t>(cam)];
    for (int k = 0; k < kNumInteriorParams; ++k) {
      EXPECT_NEAR(c.interior[k], rig.interiors[static_cast<size_t>(cam)][k],
                  1e-6 * std::max(1.0, std::abs(rig.interiors[static_cast<size_t>(cam)][k])))
          << "camera " << cam << " " << kInteriorParamNames[static_cast<size_t>(k)];
    }
    EXPECT_LT(
        (c.master_from_cam->translation - rig.master_from_cam[static_cast<size_t>(cam)].translation)
            .norm(),
        1e-4);
    EXPECT_LT(c.rms_xy_px, 1e-5);
  }
  EXPECT_EQ(result->unknowns, 9 * 2 + 6 * 12 + 6);
  EXPECT_EQ(result->dof, result->observations - result->unknowns);
}

TEST(AdjustTiny, BothMethodsGiveSigmasAndRejectGrossErrors) {
  TinyRig rig = MakeTinyRig(0.1, 2);
  // Three gross errors of 5 px in one camera.
  rig.data.epochs[1].shots[1].points[3].pixel.x() += 5.0;
  rig.data.epochs[4].shots[1].points[7].pixel.y() -= 6.0;
  rig.data.epochs[7].shots[1].points[2].pixel += Eigen::Vector2d(4.0, 4.0);
  const auto results = AdjustByEachMethod(rig);
  ASSERT_EQ(results.size(), 2u);
  for (const auto& [method, result] : results) {
    EXPECT_TRUE(result->covariance_ok);
    EXPECT_NEAR(result->sigma0_px, 0.1, 0.02) << MethodName(method);
    EXPECT_GE(result->rejected.size(), 3u) << MethodName(method);
    EXPECT_LE(result->rejected.size(), 6u) << MethodName(method);
    for (const CameraAdjustment& c : result->cameras) {
      EXPECT_NEAR(c.sigma_px, 0.1, 0.02);
      EXPECT_GT(c.interior_sigma[kF], 0.0);
      EXPECT_LT(std::abs(c.interior[kF] - rig.interiors[static_cast<size_t>(c.index)][kF]),
                5.0 * c.interior_sigma[kF] + 1e-9);
    }
    const int h_expected = method == Method::kRig ? 9 * 2 + 6 * 12 + 6 : 9 * 2 + 6 * 24;
    EXPECT_EQ(result->unknowns, h_expected);
  }
}

TEST(AdjustTiny, HeldParametersStayAtTheirStart) {
  const TinyRig rig = MakeTinyRig(0.1, 3);
  const auto start = Initialise(rig.data, 0);
  ASSERT_TRUE(start.ok()) << start.error();
  AdjustmentOptions options;
  options.fixed_for_all[kB1] = options.fixed_for_all[kB2] = true;
  options.fixed_per_camera = {InteriorMask{}, InteriorMask{}};
  options.fixed_per_camera[1][kK2] = true;
  const auto result = Adjust(rig.data, *start, options);
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_EQ(result->cameras[0].interior[kB1], 0.0);
  EXPECT_EQ(result->cameras[1].interior[kB2], 0.0);
  EXPECT_EQ(result->cameras[1].interior[kK2], 0.0);
  EXPECT_NE(result->cameras[0].interior[kK2], 0.0);
  EXPECT_EQ(result->cameras[1].interior_sigma[kK2], 0.0);
  EXPECT_EQ(result->unknowns, 9 * 2 - 5 + 6 * 12 + 6);
}

int CountContaining(const std::vector<std::string>& lines, const std::string& what) {
  int n = 0;
  for (const std::string& line : lines) n += line.find(what) != std::string::npos;
  return n;
}

TEST(AdjustTiny, RecordsTheSolversConvergence) {
  const TinyRig rig = MakeTinyRig(0.1, 4);
  const auto results = AdjustByEachMethod(rig);
  ASSERT_EQ(results.size(), 2u);
  for (const auto& [method, result] : results) {
    EXPECT_EQ(result->termination, "CONVERGENCE") << MethodName(method);
    EXPECT_TRUE(result->termination_message.empty()) << result->termination_message;
    EXPECT_EQ(result->TerminationText(), "CONVERGENCE");
    EXPECT_TRUE(result->converged());
    EXPECT_EQ(result->solves_not_converged, 0);
    EXPECT_GE(result->solves, result->reweightings);
    EXPECT_EQ(CountContaining(result->warnings, "convergence"), 0);
  }
}

// One Ceres iteration per solve cannot converge from the closed-form start:
// the result says so, in the termination and in a warning, and the report
// and result.json carry it.
TEST(AdjustTiny, OneIterationPerSolveIsNoConvergenceAndAWarning) {
  const TinyRig rig = MakeTinyRig(0.1, 4);
  const auto start = Initialise(rig.data, 0);
  ASSERT_TRUE(start.ok()) << start.error();
  AdjustmentOptions options;
  options.max_solver_iterations = 1;
  options.max_reweighting = 2;
  const auto result = Adjust(rig.data, *start, options);
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_EQ(result->termination, "NO_CONVERGENCE");
  EXPECT_FALSE(result->converged());
  EXPECT_NE(result->termination_message.find("iterations"), std::string::npos)
      << result->termination_message;
  EXPECT_EQ(result->TerminationText(), "NO_CONVERGENCE: " + result->termination_message);
  EXPECT_EQ(result->solves_not_converged, result->solves);
  EXPECT_EQ(CountContaining(result->warnings, "stopped before convergence (NO_CONVERGENCE: "), 1);

  CalibrateOptions calibrate;
  calibrate.adjustment = options;
  const auto report = Calibrate(rig.data, calibrate);
  ASSERT_TRUE(report.ok()) << report.error();
  EXPECT_EQ(CountContaining(report->warnings, "stopped before convergence"), 1);
  const CalibrationResult out = MakeCalibrationResult(rig.data, *report);
  EXPECT_EQ(out.adjustment.extra.value("termination", std::string()),
            report->adjustment.TerminationText());
  EXPECT_EQ(CountContaining(out.adjustment.extra.at("warnings").get<std::vector<std::string>>(),
                            "stopped before convergence"),
            1);
  EXPECT_NE(FormatSummary(rig.data, *report).find("Solver: NO_CONVERGENCE: "), std::string::npos);
}

// result.json's `termination` is written by MakeCalibrationResult and read
// back as written.
TEST(AdjustTiny, TerminationRoundTripsThroughResultJson) {
  const TinyRig rig = MakeTinyRig(0.1, 5);
  for (const int iterations : {100, 1}) {
    CalibrateOptions options;
    options.adjustment.max_solver_iterations = iterations;
    options.adjustment.max_reweighting = 2;
    const auto report = Calibrate(rig.data, options);
    ASSERT_TRUE(report.ok()) << report.error();
    const std::string expected =
        iterations == 1 ? report->adjustment.TerminationText() : std::string("CONVERGENCE");
    EXPECT_EQ(expected.rfind(iterations == 1 ? "NO_CONVERGENCE: " : "CONVERGENCE", 0), 0u)
        << expected;
    const nlohmann::json written =
        CalibrationResultToJson(MakeCalibrationResult(rig.data, *report));
    EXPECT_EQ(written.at("adjustment").at("termination"), expected);
    const auto back =
        CalibrationResultFromJson(nlohmann::json::parse(written.dump(2)), "result.json");
    ASSERT_TRUE(back.ok()) << back.error();
    EXPECT_EQ(back->adjustment.extra.value("termination", std::string()), expected);
    EXPECT_EQ(CalibrationResultToJson(*back), written);
    if (iterations == 100) {
      EXPECT_NE(FormatSummary(rig.data, *report).find("Solver: CONVERGENCE\n"), std::string::npos);
    }
  }
}

TEST(AdjustTiny, EveryLossKindRejectsTheGrossErrors) {
  TinyRig rig = MakeTinyRig(0.1, 2);
  rig.data.epochs[1].shots[1].points[3].pixel.x() += 5.0;
  rig.data.epochs[4].shots[1].points[7].pixel.y() -= 6.0;
  rig.data.epochs[7].shots[1].points[2].pixel += Eigen::Vector2d(4.0, 4.0);
  const auto start = Initialise(rig.data, 0);
  ASSERT_TRUE(start.ok()) << start.error();
  for (LossKind kind :
       {LossKind::kTrivial, LossKind::kHuber, LossKind::kSoftL1, LossKind::kCauchy}) {
    AdjustmentOptions options;
    options.loss = kind;
    options.loss_scale = 1.5;
    const auto result = Adjust(rig.data, *start, options);
    ASSERT_TRUE(result.ok()) << LossKindName(kind) << ": " << result.error();
    EXPECT_TRUE(result->converged()) << LossKindName(kind);
    EXPECT_NEAR(result->sigma0_px, 0.1, 0.02) << LossKindName(kind);
    EXPECT_GE(result->rejected.size(), 3u) << LossKindName(kind);
  }
}

// Noise-free image points fit to round-off: the reweighting's estimate of
// each camera's σ falls towards zero (it stopped at 1e-6 px, and weights that
// far apart stalled the soak's solves). It is floored at min_sigma_px, the
// camera named in a warning, and nothing is rejected.
TEST(AdjustTiny, NoiseFreeSigmasStopAtTheFloor) {
  const TinyRig rig = MakeTinyRig(0.0, 1);
  const AdjustmentOptions options;
  const auto results = AdjustByEachMethod(rig, options);
  ASSERT_EQ(results.size(), 2u);
  for (const auto& [method, result] : results) {
    EXPECT_TRUE(result->converged()) << result->TerminationText();
    EXPECT_TRUE(result->covariance_ok) << MethodName(method);
    EXPECT_TRUE(result->rejected.empty()) << result->rejected.size();
    for (const CameraAdjustment& c : result->cameras) {
      EXPECT_EQ(c.sigma_px, options.min_sigma_px) << MethodName(method) << " camera " << c.index;
      EXPECT_EQ(c.downweighted, 0);
      EXPECT_LT(c.rms_xy_px, 1e-5);
      EXPECT_EQ(CountContaining(result->warnings,
                                "camera " + std::to_string(c.index) + ": its image points fit to"),
                1);
      EXPECT_NEAR(c.interior[kF], rig.interiors[static_cast<size_t>(c.index)][kF], 1e-6);
    }
    // The reported precision follows the residuals, not the floor.
    EXPECT_LT(result->sigma0_px, 1e-4);
  }
}

// One camera noise-free, the other with 0.1 px: the noise-free one is
// weighted with the floor, not with a σ a hundred thousand times below the
// other's, and the noisy one's σ is still estimated.
TEST(AdjustTiny, ANoiseFreeCameraDoesNotSwampANoisyOne) {
  TinyRig rig = MakeTinyRig(0.0, 7);
  const TinyRig noisy = MakeTinyRig(0.1, 7);
  for (size_t e = 0; e < rig.data.epochs.size(); ++e)
    rig.data.epochs[e].shots[1] = noisy.data.epochs[e].shots[1];
  const auto start = Initialise(rig.data, 0);
  ASSERT_TRUE(start.ok()) << start.error();
  AdjustmentOptions options;
  const auto result = Adjust(rig.data, *start, options);
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_TRUE(result->converged()) << result->TerminationText();
  EXPECT_TRUE(result->covariance_ok);
  EXPECT_EQ(result->cameras[0].sigma_px, options.min_sigma_px);
  EXPECT_NEAR(result->cameras[1].sigma_px, 0.1, 0.02);
  EXPECT_LE(result->rejected.size(), 2u);
  EXPECT_EQ(CountContaining(result->warnings, "camera 0: its image points fit to"), 1);
  EXPECT_EQ(CountContaining(result->warnings, "camera 1: its image points fit to"), 0);
  EXPECT_NEAR(result->cameras[1].interior[kF], rig.interiors[1][kF],
              5.0 * result->cameras[1].interior_sigma[kF]);
}

// The tiny rig's data with epoch 5 cut down to `points` image points of
// camera 0 (method B: camera 1's image dropped; method A: camera 1 keeps its
// image), adjusted from the full data's start: Initialise would leave such
// an image out itself.
struct CutEpoch {
  TinyRig rig;
  InitialState start;
};
CutEpoch CutEpochFive(int points, bool keep_camera_1) {
  CutEpoch cut{MakeTinyRig(0.1, 8), {}};
  auto start = Initialise(cut.rig.data, 0);
  if (!start.ok()) throw std::runtime_error(start.error());
  cut.start = *start;
  ObservedEpoch& epoch = cut.rig.data.epochs[5];
  epoch.shots[0].points.resize(static_cast<size_t>(points));
  if (!keep_camera_1) epoch.shots.pop_back();
  return cut;
}

// A pose with 1 or 2 image points (2 or 4 equations for 6 unknowns) is
// undetermined: before, it stayed in, and the covariance found the normal
// matrix rank deficient (the soak's e0015 after its rejections). It is taken
// out with a warning naming it, and the rest is the adjustment without it.
TEST(AdjustTiny, APoseWithTooFewImagePointsIsTakenOut) {
  for (Method method : {Method::kRig, Method::kSingle}) {
    for (int points : {1, 2, 3}) {
      const CutEpoch cut = CutEpochFive(points, method == Method::kSingle);
      AdjustmentOptions options;
      options.method = method;
      const auto result = Adjust(cut.rig.data, cut.start, options);
      ASSERT_TRUE(result.ok()) << result.error();
      const std::string what = std::string(MethodName(method)) + " " + std::to_string(points);
      EXPECT_TRUE(result->converged()) << what;
      EXPECT_TRUE(result->covariance_ok) << what;
      const std::string named =
          method == Method::kRig ? "epoch e5: pose taken out of the adjustment with its "
                                 : "epoch e5, camera 0: pose taken out of the adjustment with its ";
      EXPECT_EQ(CountContaining(result->warnings, named + std::to_string(points) + " image points"),
                1)
          << what << ": " << (result->warnings.empty() ? "" : result->warnings.front());
      EXPECT_EQ(CountContaining(result->warnings, "pose taken out"), 1) << what;
      EXPECT_FALSE(result->world_from_cam[5][0].has_value()) << what;
      if (method == Method::kRig) {
        EXPECT_FALSE(result->world_from_master[5].has_value());
      } else {
        EXPECT_TRUE(result->world_from_cam[5][1].has_value());
      }
      for (const ObservationResidual& r : result->residuals)
        EXPECT_FALSE(r.epoch == 5 && r.camera == 0) << what;

      // The same as the data without that image.
      TinyRig without = cut.rig;
      auto& shots = without.data.epochs[5].shots;
      shots.erase(shots.begin());
      const auto reference = Adjust(without.data, cut.start, options);
      ASSERT_TRUE(reference.ok()) << reference.error();
      EXPECT_EQ(result->observations, reference->observations) << what;
      EXPECT_EQ(result->unknowns, reference->unknowns) << what;
      EXPECT_EQ(result->rejected.size(), reference->rejected.size()) << what;
      for (int cam = 0; cam < 2; ++cam) {
        const auto& a = result->cameras[static_cast<size_t>(cam)];
        const auto& b = reference->cameras[static_cast<size_t>(cam)];
        EXPECT_NEAR(a.interior[kF], b.interior[kF], 1e-9) << what;
        EXPECT_NEAR(a.sigma_px, b.sigma_px, 1e-9) << what;
      }
    }
  }
}

// Three image points fix a pose exactly, and add nothing to the rest at given
// weights: kept (min_pose_points 3), the solution differs from that without
// them only by their zero residuals in the σ estimates (0.1 %, f by 0.005 σ).
TEST(AdjustTiny, AThreePointPoseAddsNothingToTheRest) {
  const CutEpoch cut = CutEpochFive(3, false);
  AdjustmentOptions keep;
  keep.min_pose_points = 3;
  const auto kept = Adjust(cut.rig.data, cut.start, keep);
  ASSERT_TRUE(kept.ok()) << kept.error();
  EXPECT_EQ(CountContaining(kept->warnings, "pose taken out"), 0);
  EXPECT_TRUE(kept->world_from_master[5].has_value());
  const auto dropped = Adjust(cut.rig.data, cut.start, AdjustmentOptions());
  ASSERT_TRUE(dropped.ok()) << dropped.error();
  EXPECT_EQ(kept->dof, dropped->dof);
  // Kept, the pose's zero redundancy left the covariance to round-off (it
  // failed on some runs); taken out, it is there.
  EXPECT_TRUE(dropped->covariance_ok);
  for (int cam = 0; cam < 2; ++cam) {
    const auto& a = kept->cameras[static_cast<size_t>(cam)];
    const auto& b = dropped->cameras[static_cast<size_t>(cam)];
    EXPECT_NEAR(a.interior[kF], b.interior[kF], 0.02 * b.interior_sigma[kF]);
    EXPECT_NEAR(a.sigma_px, b.sigma_px, 3e-3 * a.sigma_px);
  }
}

TEST(AdjustmentOptions, ValidateRejectsTooFewPosePoints) {
  for (const int bad : {2, 0, -1}) {
    AdjustmentOptions options;
    options.min_pose_points = bad;
    const Status s = options.Validate(2);
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_NE(s.error().find("min_pose_points"), std::string::npos) << s.error();
  }
  AdjustmentOptions three;
  three.min_pose_points = 3;
  EXPECT_TRUE(three.Validate(2).ok());
}

TEST(AdjustmentOptions, ValidateRejectsABadSigmaFloor) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (const double bad : {0.0, -0.01, kNaN, kInf}) {
    AdjustmentOptions options;
    options.min_sigma_px = bad;
    const Status s = options.Validate(2);
    ASSERT_FALSE(s.ok()) << bad;
    EXPECT_NE(s.error().find("min_sigma_px"), std::string::npos) << s.error();
  }
  AdjustmentOptions small;
  small.min_sigma_px = 1e-6;
  EXPECT_TRUE(small.Validate(2).ok());
}

TEST(AdjustmentOptions, ValidateRejectsABadLossScaleOrTolerance) {
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  constexpr double kInf = std::numeric_limits<double>::infinity();
  EXPECT_TRUE(AdjustmentOptions().Validate(2).ok());
  for (const double scale : {0.0, -2.0, kNaN, kInf}) {
    AdjustmentOptions options;
    options.loss_scale = scale;
    const Status s = options.Validate(2);
    ASSERT_FALSE(s.ok()) << scale;
    EXPECT_NE(s.error().find("loss scale"), std::string::npos) << s.error();
  }
  AdjustmentOptions unknown;
  unknown.loss = static_cast<LossKind>(17);
  EXPECT_FALSE(unknown.Validate(2).ok());
  for (const double bad : {-1e-6, kNaN, kInf, 1.0}) {
    for (int which = 0; which < 3; ++which) {
      AdjustmentOptions options;
      (which == 0   ? options.function_tolerance
       : which == 1 ? options.gradient_tolerance
                    : options.parameter_tolerance) = bad;
      const Status s = options.Validate(2);
      ASSERT_FALSE(s.ok()) << which << " " << bad;
      EXPECT_NE(s.error().find(which == 0   ? "function tolerance"
                               : which == 1 ? "gradient tolerance"
                                            : "parameter tolerance"),
                std::string::npos)
          << s.error();
    }
  }
  AdjustmentOptions zero;
  zero.function_tolerance = zero.gradient_tolerance = zero.parameter_tolerance = 0.0;
  zero.loss = LossKind::kTrivial;
  EXPECT_TRUE(zero.Validate(2).ok());

  // Adjust and Calibrate refuse them with the message.
  const TinyRig rig = MakeTinyRig(0.1, 6);
  const auto start = Initialise(rig.data, 0);
  ASSERT_TRUE(start.ok()) << start.error();
  AdjustmentOptions bad;
  bad.loss_scale = -1.0;
  const auto result = Adjust(rig.data, *start, bad);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.error().find("loss scale"), std::string::npos) << result.error();
}

TEST(ResectionOptions, ValidateRejectsABadLossScaleOrTolerance) {
  EXPECT_TRUE(ResectionOptions().Validate().ok());
  ResectionOptions scale;
  scale.loss_scale = 0.0;
  EXPECT_FALSE(scale.Validate().ok());
  ResectionOptions tolerance;
  tolerance.function_tolerance = -1.0;
  EXPECT_FALSE(tolerance.Validate().ok());
  ResectionOptions iterations;
  iterations.max_num_iterations = 0;
  EXPECT_FALSE(iterations.Validate().ok());
  const TinyRig rig = MakeTinyRig(0.1, 6);
  const auto start = Initialise(rig.data, 0, scale);
  ASSERT_FALSE(start.ok());
  EXPECT_NE(start.error().find("resection: the loss scale"), std::string::npos) << start.error();
  CalibrateOptions calibrate;
  calibrate.resection = tolerance;
  EXPECT_FALSE(calibrate.Validate(2).ok());
  // Another loss for the resections still starts the adjustment.
  ResectionOptions cauchy;
  cauchy.loss = LossKind::kCauchy;
  cauchy.loss_scale = 1.0;
  const auto other = Initialise(rig.data, 0, cauchy);
  ASSERT_TRUE(other.ok()) << other.error();
  EXPECT_TRUE(Adjust(rig.data, *other, AdjustmentOptions()).ok());
}

}  // namespace
}  // namespace rigcal
