// SPDX-License-Identifier: Apache-2.0
#include "calib/model/camera_model.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "tests/calib/model/test_cameras.h"

namespace rigcal {
namespace {

using rigcal::testing::StronglyDistortedWebcam;
using rigcal::testing::WebcamGeometry;

TEST(ImagePlane, CornersAndCentreByHand) {
  const ImageGeometry g = WebcamGeometry();
  double x, y;
  ImagePlaneFromPixel(g, 0.0, 0.0, &x, &y);
  EXPECT_DOUBLE_EQ(x, -959.5 * 0.0025);
  EXPECT_DOUBLE_EQ(y, 539.5 * 0.0025);
  ImagePlaneFromPixel(g, 1919.0, 1079.0, &x, &y);
  EXPECT_DOUBLE_EQ(x, 959.5 * 0.0025);
  EXPECT_DOUBLE_EQ(y, -539.5 * 0.0025);
  ImagePlaneFromPixel(g, 959.5, 539.5, &x, &y);
  EXPECT_DOUBLE_EQ(x, 0.0);
  EXPECT_DOUBLE_EQ(y, 0.0);
}

TEST(ImagePlane, UnknownPitchMeansPixels) {
  const ImageGeometry g{640, 480, 1.0};
  double x, y;
  ImagePlaneFromPixel(g, 10.0, 20.0, &x, &y);
  EXPECT_DOUBLE_EQ(x, 10.0 - 319.5);
  EXPECT_DOUBLE_EQ(y, 239.5 - 20.0);
}

TEST(ImagePlane, RoundTrip) {
  const ImageGeometry g = WebcamGeometry();
  for (double col = -3.0; col < 1925.0; col += 37.3) {
    for (double row = -2.0; row < 1085.0; row += 29.9) {
      double x, y, c, r;
      ImagePlaneFromPixel(g, col, row, &x, &y);
      PixelFromImagePlane(g, x, y, &c, &r);
      EXPECT_NEAR(c, col, 1e-9);
      EXPECT_NEAR(r, row, 1e-9);
    }
  }
}

TEST(Distortion, HandComputedCase) {
  CameraInterior c;
  c[kK1] = 0.01;
  c[kK2] = 0.001;
  c[kP1] = 0.001;
  c[kP2] = 0.002;
  c[kB1] = 0.0005;
  c[kB2] = 0.0003;
  double dx, dy;
  // x̄ = 1, ȳ = 2: r² = 5, k1 r² + k2 r⁴ = 0.075.
  Distortion(c.data(), 1.0, 2.0, &dx, &dy);
  // 0.075 + 0.001 (5 + 2) + 2 (0.002)(2) + 0.0005 + 0.0003 (2)
  EXPECT_NEAR(dx, 0.0911, 1e-15);
  // 2 (0.075) + 2 (0.001)(2) + 0.002 (5 + 8)
  EXPECT_NEAR(dy, 0.18, 1e-15);
}

TEST(Distortion, AffinityActsOnXOnlyAndShearUsesY) {
  // Fraser's b2 multiplies ȳ in Δx (the paper misprints it as x̄).
  CameraInterior c;
  c[kB2] = 0.01;
  double dx, dy;
  Distortion(c.data(), 0.0, 3.0, &dx, &dy);
  EXPECT_DOUBLE_EQ(dx, 0.03);
  EXPECT_DOUBLE_EQ(dy, 0.0);
  c[kB2] = 0.0;
  c[kB1] = 0.01;
  Distortion(c.data(), 2.0, 3.0, &dx, &dy);
  EXPECT_DOUBLE_EQ(dx, 0.02);
  EXPECT_DOUBLE_EQ(dy, 0.0);
}

TEST(Distortion, AnalyticJacobianMatchesFiniteDifferences) {
  const CameraInterior c = StronglyDistortedWebcam();
  const double h = 1e-6;
  for (const auto& [xb, yb] : {std::pair{0.3, -0.7}, std::pair{-2.3, 1.2}, std::pair{2.4, 1.35}}) {
    double j[4];
    DistortionJacobian(c.data(), xb, yb, j);
    double dxp, dyp, dxm, dym;
    Distortion(c.data(), xb + h, yb, &dxp, &dyp);
    Distortion(c.data(), xb - h, yb, &dxm, &dym);
    EXPECT_NEAR(j[0], (dxp - dxm) / (2 * h), 1e-8);
    EXPECT_NEAR(j[2], (dyp - dym) / (2 * h), 1e-8);
    Distortion(c.data(), xb, yb + h, &dxp, &dyp);
    Distortion(c.data(), xb, yb - h, &dxm, &dym);
    EXPECT_NEAR(j[1], (dxp - dxm) / (2 * h), 1e-8);
    EXPECT_NEAR(j[3], (dyp - dym) / (2 * h), 1e-8);
  }
}

TEST(Distortion, CorrectedFromMeasuredUsesThePrincipalPoint) {
  CameraInterior c;
  c[kX0] = 0.1;
  c[kY0] = -0.2;
  c[kK1] = 0.01;
  double xc, yc;
  // x̄ = 1, ȳ = 2 after removing the principal point.
  CorrectedFromMeasured(c.data(), 1.1, 1.8, &xc, &yc);
  EXPECT_NEAR(xc, 1.0 - 1.0 * 0.05, 1e-15);
  EXPECT_NEAR(yc, 2.0 - 2.0 * 0.05, 1e-15);
}

// Measured -> corrected -> measured, every 4th pixel of the whole image.
TEST(Newton, RoundTripOverTheWholeImageUnderStrongDistortion) {
  const CameraInterior c = StronglyDistortedWebcam();
  const ImageGeometry g = WebcamGeometry();
  double worst = 0.0;
  for (int row = 0; row < g.height; row += 4) {
    for (int col = 0; col < g.width; col += 4) {
      double x, y, xc, yc, x2, y2;
      ImagePlaneFromPixel(g, static_cast<double>(col), static_cast<double>(row), &x, &y);
      CorrectedFromMeasured(c.data(), x, y, &xc, &yc);
      ASSERT_TRUE(MeasuredFromCorrected(c.data(), xc, yc, &x2, &y2)) << col << "," << row;
      worst = std::max({worst, std::abs(x2 - x), std::abs(y2 - y)});
    }
  }
  EXPECT_LT(worst, 1e-9);
}

// Corrected -> measured -> corrected, including the corners.
TEST(Newton, InverseRoundTrip) {
  const CameraInterior c = StronglyDistortedWebcam();
  for (double xc = -2.8; xc <= 2.8; xc += 0.05) {
    for (double yc = -1.6; yc <= 1.6; yc += 0.05) {
      double x, y, xc2, yc2;
      ASSERT_TRUE(MeasuredFromCorrected(c.data(), xc, yc, &x, &y));
      CorrectedFromMeasured(c.data(), x, y, &xc2, &yc2);
      EXPECT_NEAR(xc2, xc, 1e-9);
      EXPECT_NEAR(yc2, yc, 1e-9);
    }
  }
}

TEST(Newton, ReportsFailureBeyondTheFold) {
  // With k1 > 0 the corrected radius r (1 - k1 r²) peaks at r = 1/sqrt(3 k1):
  // for k1 = 0.1 at 1.217 mm; nothing measured maps to 2 mm.
  CameraInterior c;
  c[kF] = 4.0;
  c[kK1] = 0.1;
  double x, y;
  EXPECT_TRUE(MeasuredFromCorrected(c.data(), 1.0, 0.0, &x, &y));
  EXPECT_FALSE(MeasuredFromCorrected(c.data(), 2.0, 0.0, &x, &y));
  EXPECT_FALSE(MeasuredFromCorrected(c.data(), 1.0, 1.5, &x, &y));
}

TEST(Newton, ReportsFailureWhenIterationsRunOut) {
  const CameraInterior c = StronglyDistortedWebcam();
  double x, y;
  NewtonOptions one_step;
  one_step.max_iterations = 1;
  EXPECT_FALSE(MeasuredFromCorrected(c.data(), 2.5, 1.3, &x, &y, one_step));
}

TEST(Collinearity, HandComputedPoint) {
  const CameraInterior c = CameraInterior::Ideal(4.0);
  double xc, yc;
  ASSERT_TRUE(CorrectedFromCamera(c.data(), Eigen::Vector3d(1, 2, -10), &xc, &yc));
  EXPECT_DOUBLE_EQ(xc, 0.4);
  EXPECT_DOUBLE_EQ(yc, 0.8);
  EXPECT_FALSE(CorrectedFromCamera(c.data(), Eigen::Vector3d(1, 2, 10), &xc, &yc));
  EXPECT_FALSE(CorrectedFromCamera(c.data(), Eigen::Vector3d(1, 2, 0), &xc, &yc));
}

TEST(Collinearity, RayFromMeasuredPointsBackAtTheObjectPoint) {
  const CameraInterior c = StronglyDistortedWebcam();
  const Eigen::Vector3d p_cam(-310.0, 170.0, -900.0);
  double x, y;
  ASSERT_TRUE(MeasuredFromCamera(c.data(), p_cam, &x, &y));
  const Eigen::Vector3d ray = RayFromMeasured(c.data(), x, y);
  EXPECT_NEAR(ray.cross(p_cam.normalized()).norm(), 0.0, 1e-12);
  EXPECT_GT(ray.dot(p_cam), 0.0);
}

}  // namespace
}  // namespace rigcal
