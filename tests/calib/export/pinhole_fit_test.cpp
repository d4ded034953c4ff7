// SPDX-License-Identifier: Apache-2.0
#include "calib/export/pinhole_fit.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include "tests/calib/export/export_test_support.h"

namespace rigcal {
namespace {

TEST(PinholeFit, AnUndistortedCameraIsExact) {
  CameraInterior interior = CameraInterior::Ideal(4.0);
  interior[kX0] = 0.05;
  interior[kY0] = -0.03;
  const ImageGeometry geometry{1280, 720, 0.003};
  const auto fit = FitPinhole(interior, geometry, DistortionModel::kPlumbBob5);
  ASSERT_TRUE(fit.ok()) << fit.error();
  EXPECT_LT(fit->max_px, 1e-8);
  // docs/formats.md: fx = f/s, cx = (W-1)/2 + x0/s, cy = (H-1)/2 - y0/s.
  EXPECT_NEAR(fit->camera.fx(), 4.0 / 0.003, 1e-6);
  EXPECT_NEAR(fit->camera.fy(), 4.0 / 0.003, 1e-6);
  EXPECT_NEAR(fit->camera.cx(), 639.5 + 0.05 / 0.003, 1e-6);
  EXPECT_NEAR(fit->camera.cy(), 359.5 + 0.03 / 0.003, 1e-6);
  for (double d : fit->camera.distortion()) EXPECT_NEAR(d, 0.0, 1e-9);
}

TEST(PinholeFit, AffinityB1GoesIntoFx) {
  // Δx = b1 x̄: the measured x̄ is xc / (1 - b1), so fx = f / (s (1 - b1)).
  CameraInterior interior = CameraInterior::Ideal(4.0);
  interior[kB1] = 2e-3;
  const ImageGeometry geometry{1280, 720, 0.003};
  const auto fit = FitPinhole(interior, geometry, DistortionModel::kRadTan4);
  ASSERT_TRUE(fit.ok()) << fit.error();
  EXPECT_LT(fit->max_px, 1e-8);
  EXPECT_NEAR(fit->camera.fx(), 4.0 / 0.003 / (1.0 - 2e-3), 1e-6);
  EXPECT_NEAR(fit->camera.fy(), 4.0 / 0.003, 1e-6);
}

TEST(PinholeFit, ShearB2IsNotRepresentableAndShowsInTheError) {
  // No target model has a skew: Δx = b2 ȳ stays as error, b2 ȳ at the
  // top and bottom rows (360 px from the centre) at worst.
  CameraInterior interior = CameraInterior::Ideal(4.0);
  interior[kB2] = 1e-3;
  const ImageGeometry geometry{1280, 720, 0.003};
  const auto fit = FitPinhole(interior, geometry, DistortionModel::kRational8);
  ASSERT_TRUE(fit.ok()) << fit.error();
  EXPECT_GT(fit->max_px, 0.2);
  EXPECT_LT(fit->max_px, 1e-3 * 360.0 * 1.2);
}

// The part of rigcal's model no pinhole model holds: the shear b2 leaves
// about |b2| (H-1)/2 px at the top and bottom rows.
double ShearPx(const ResultCamera& camera) {
  return std::abs(camera.interior[kB2]) * 0.5 * (camera.geometry.height - 1);
}

TEST(PinholeFit, DefaultRing) {
  const CalibrationResult ring = testing::DefaultRingResult();
  std::vector<double> five_max;
  for (const DistortionModel model :
       {DistortionModel::kRadTan4, DistortionModel::kPlumbBob5, DistortionModel::kRational8}) {
    double worst = 0.0, worst_rms = 0.0;
    for (const ResultCamera& camera : ring.cameras) {
      const auto fit = FitPinhole(camera.interior, camera.geometry, model);
      ASSERT_TRUE(fit.ok()) << fit.error();
      std::cout << fmt::format(
          "{:>24} cam{}: RMS {:.4f} px, max {:.4f} px (shear b2 {:+.2e}: {:.4f} px), {} px "
          "checked\n",
          DistortionModelName(model), camera.index, fit->rms_px, fit->max_px, camera.interior[kB2],
          ShearPx(camera), fit->points);
      EXPECT_LE(fit->rms_px, fit->max_px);
      EXPECT_EQ(fit->folded_points, 0);
      EXPECT_GT(fit->points, 30000);
      // 5 and 8 coefficients: within 0.05 px beside the shear they cannot hold.
      if (model != DistortionModel::kRadTan4) {
        EXPECT_LE(fit->max_px, 0.05 + ShearPx(camera)) << "cam" << camera.index;
      }
      EXPECT_LE(fit->max_px, 0.15) << "cam" << camera.index;
      // The rational model is no worse than the 5 coefficients it contains.
      if (model == DistortionModel::kPlumbBob5) five_max.push_back(fit->max_px);
      if (model == DistortionModel::kRational8) {
        EXPECT_LE(fit->max_px, five_max.at(static_cast<size_t>(camera.index)) + 1e-12);
      }
      worst = std::max(worst, fit->max_px);
      worst_rms = std::max(worst_rms, fit->rms_px);
    }
    std::cout << fmt::format("{:>24}: worst RMS {:.4f} px, worst max {:.4f} px\n",
                             DistortionModelName(model), worst_rms, worst);
  }
}

TEST(PinholeFit, DefaultRingWithoutShearFitsTo5HundredthsOfAPixel) {
  CalibrationResult ring = testing::DefaultRingResult();
  for (const DistortionModel model : {DistortionModel::kPlumbBob5, DistortionModel::kRational8}) {
    for (ResultCamera& camera : ring.cameras) {
      camera.interior[kB2] = 0.0;
      const auto fit = FitPinhole(camera.interior, camera.geometry, model);
      ASSERT_TRUE(fit.ok()) << fit.error();
      std::cout << fmt::format("{:>24} cam{} without b2: RMS {:.4f} px, max {:.4f} px\n",
                               DistortionModelName(model), camera.index, fit->rms_px, fit->max_px);
      EXPECT_LE(fit->max_px, 0.05) << "cam" << camera.index;
    }
  }
}

TEST(PinholeFit, BadInputIsRefused) {
  const ImageGeometry geometry{1280, 720, 0.003};
  EXPECT_FALSE(FitPinhole(CameraInterior::Ideal(0.0), geometry, DistortionModel::kRadTan4).ok());
  EXPECT_FALSE(
      FitPinhole(CameraInterior::Ideal(4.0), {0, 720, 0.003}, DistortionModel::kRadTan4).ok());
  PinholeFitOptions options;
  options.fit_intervals = 2;
  EXPECT_FALSE(
      FitPinhole(CameraInterior::Ideal(4.0), geometry, DistortionModel::kRadTan4, options).ok());
}

TEST(PinholeFit, WhereTheDistortionFoldsThePixelsAreLeftOutAndCounted) {
  // Strong barrel distortion at the measured point folds the image's corners.
  CameraInterior interior = CameraInterior::Ideal(4.0);
  interior[kK1] = 0.12;
  const ImageGeometry geometry{1280, 720, 0.003};
  const auto fit = FitPinhole(interior, geometry, DistortionModel::kRational8);
  ASSERT_TRUE(fit.ok()) << fit.error();
  EXPECT_GT(fit->folded_points, 0);
  EXPECT_GT(fit->points, 0);
}

}  // namespace
}  // namespace rigcal
