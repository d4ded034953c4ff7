// SPDX-License-Identifier: Apache-2.0
// The numbers the report plots: the projection uncertainty against the
// propagation done by hand, the distortion field against docs/camera-model.md,
// cell counts, contours and the histogram's normal curve.

#include "calib/report/figures.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <random>

#include "calib/model/rig.h"
#include "calib/model/rotation.h"

namespace rigcal {
namespace {

CameraInterior Webcam() {
  CameraInterior c;
  c[kX0] = 0.012;
  c[kY0] = -0.008;
  c[kF] = 3.6;
  c[kK1] = -2.1e-2;
  c[kK2] = 1.5e-3;
  c[kP1] = 2e-4;
  c[kP2] = -1e-4;
  c[kB1] = 1e-4;
  c[kB2] = -5e-5;
  return c;
}

const ImageGeometry kGeometry{1920, 1080, 0.0025};
constexpr double kDeg = 3.14159265358979323846 / 180.0;

// A random symmetric positive definite 15x15 covariance of sensible size.
ParameterCovariance RandomCovariance(unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Matrix<double, 15, 15> a;
  for (int i = 0; i < 15; ++i) {
    for (int j = 0; j < 15; ++j) a(i, j) = n(rng);
  }
  Eigen::Matrix<double, 15, 1> scale;
  scale << 1e-3, 1e-3, 2e-3, 1e-4, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-4, 1e-4, 1e-4, 0.05, 0.05, 0.05;
  const Eigen::Matrix<double, 15, 15> l = scale.asDiagonal() * a;
  return l * l.transpose() / 15.0;
}

double WorstSigma(const Eigen::Matrix2d& s) {
  return std::sqrt(Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(s).eigenvalues().maxCoeff());
}

// At the principal point the ray is the axis: distortion and f do not move
// its image, so only x0, y0 do (and the relative orientation, zero for the
// master): σ is that of the principal point in px.
TEST(ProjectionSigma, AtThePrincipalPointIsTheSigmaOfX0Y0) {
  const CameraInterior c = Webcam();
  ParameterCovariance cov = RandomCovariance(3);
  cov.block<6, 15>(9, 0).setZero();
  cov.block<15, 6>(0, 9).setZero();
  double col = 0, row = 0;
  PixelFromImagePlane(kGeometry, c[kX0], c[kY0], &col, &row);
  const auto sigma = ProjectionSigmaPx(c, kGeometry, Rigid3d(), cov, {col, row}, 2000.0);
  ASSERT_TRUE(sigma);
  const double s2 = kGeometry.pixel_size_mm * kGeometry.pixel_size_mm;
  Eigen::Matrix2d direct = cov.topLeftCorner<2, 2>() / s2;
  direct(0, 1) = -direct(0, 1);  // row runs against y
  direct(1, 0) = -direct(1, 0);
  EXPECT_NEAR(*sigma, WorstSigma(direct), 1e-9 * WorstSigma(direct));
  // And the same at any distance: the master has no relative orientation.
  EXPECT_NEAR(*ProjectionSigmaPx(c, kGeometry, Rigid3d(), cov, {col, row}, 500.0), *sigma,
              1e-9 * *sigma);
}

// Anywhere, and with a slave's relative orientation: the same as J Σ Jᵀ with
// J by central differences of the projection of the fixed rig-frame point.
TEST(ProjectionSigma, MatchesNumericalPropagationForASlave) {
  const CameraInterior c = Webcam();
  const ParameterCovariance cov = RandomCovariance(5);
  Rigid3d master_from_cam;
  master_from_cam.rotation = RotationFromPhiOmegaKappa(40 * kDeg, 3 * kDeg, -2 * kDeg);
  master_from_cam.translation = {120, 10, -60};
  const Eigen::Vector2d pixel(1500, 200);
  const double distance = 800.0;
  double x = 0, y = 0;
  ImagePlaneFromPixel(kGeometry, pixel.x(), pixel.y(), &x, &y);
  const Eigen::Vector3d x_master = master_from_cam * (distance * RayFromMeasured(c.data(), x, y));
  auto project = [&](const Eigen::Matrix<double, 15, 1>& theta) {
    CameraInterior ci;
    for (int k = 0; k < 9; ++k) ci[k] = theta(k);
    Rigid3d m;
    const Eigen::Vector3d aa = theta.segment<3>(9);
    m.rotation = RotationFromAngleAxis(aa.data());
    m.translation = theta.segment<3>(12);
    Eigen::Vector2d p;
    EXPECT_TRUE(ProjectToPixel(ci, kGeometry, m, x_master, &p));
    return p;
  };
  Eigen::Matrix<double, 15, 1> theta;
  for (int k = 0; k < 9; ++k) theta(k) = c[k];
  theta.segment<3>(9) = AngleAxisFromRotation(master_from_cam.rotation);
  theta.segment<3>(12) = master_from_cam.translation;
  Eigen::Matrix<double, 2, 15> jac;
  for (int k = 0; k < 15; ++k) {
    const double h = 1e-6 * std::max(1.0, std::abs(theta(k)));
    Eigen::Matrix<double, 15, 1> a = theta, b = theta;
    a(k) += h;
    b(k) -= h;
    jac.col(k) = (project(a) - project(b)) / (2 * h);
  }
  const Eigen::Matrix2d s = jac * cov * jac.transpose();
  const auto worst = ProjectionSigmaPx(c, kGeometry, master_from_cam, cov, pixel, distance);
  const auto mean = ProjectionSigmaPx(c, kGeometry, master_from_cam, cov, pixel, distance, false);
  ASSERT_TRUE(worst && mean);
  EXPECT_NEAR(*worst, WorstSigma(s), 1e-4 * WorstSigma(s));
  EXPECT_NEAR(*mean, std::sqrt(s.trace() / 2), 1e-4 * std::sqrt(s.trace() / 2));
  // T's uncertainty weighs more on a nearer point.
  EXPECT_GT(*ProjectionSigmaPx(c, kGeometry, master_from_cam, cov, pixel, 200.0), *worst);
}

TEST(DistortionField, IsTheSpecsDeltaInPixels) {
  const CameraInterior c = Webcam();
  const Eigen::Vector2d pixel(100, 900);
  double x = 0, y = 0;
  ImagePlaneFromPixel(kGeometry, pixel.x(), pixel.y(), &x, &y);
  const double xb = x - c[kX0], yb = y - c[kY0], r2 = xb * xb + yb * yb;
  const double radial = c[kK1] * r2 + c[kK2] * r2 * r2;
  const double dx =
      xb * radial + c[kP1] * (r2 + 2 * xb * xb) + 2 * c[kP2] * xb * yb + c[kB1] * xb + c[kB2] * yb;
  const double dy = yb * radial + 2 * c[kP1] * xb * yb + c[kP2] * (r2 + 2 * yb * yb);
  const Eigen::Vector2d d = DistortionPx(c, kGeometry, pixel);
  EXPECT_NEAR(d.x(), dx / kGeometry.pixel_size_mm, 1e-9);
  EXPECT_NEAR(d.y(), -dy / kGeometry.pixel_size_mm, 1e-9);
  // Barrel distortion (k1 < 0): the lens moved this lower-left point
  // towards the centre (right and up).
  EXPECT_GT(d.x(), 1.0);
  EXPECT_LT(d.y(), -1.0);
}

TEST(Contour, FollowsALinearRampAtItsLevel) {
  // v = col: the contour at 50.5 is the vertical line col = 50.5.
  const Grid g = SampleGrid(100, 60, 10, 6, [](const Eigen::Vector2d& p) { return p.x(); });
  const auto segments = ContourSegments(g, 50.0);
  ASSERT_EQ(segments.size(), 5u);  // one per row of squares
  for (const auto& [a, b] : segments) {
    EXPECT_NEAR(a.x(), 50.0, 1e-9);
    EXPECT_NEAR(b.x(), 50.0, 1e-9);
  }
  EXPECT_TRUE(ContourSegments(g, 1000.0).empty());
}

TEST(Histogram, BinsAndTheNormalCurveAddUp) {
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 0.1);
  std::vector<double> v(20000);
  for (double& x : v) x = n(rng);
  const Histogram h = MakeHistogram(v, -0.4, 0.4, 40);
  int inside = 0;
  double expected = 0;
  for (size_t b = 0; b < h.counts.size(); ++b) {
    inside += h.counts[b];
    expected +=
        NormalBinCount(h.lo + (static_cast<double>(b) + 0.5) * h.width, 0.1, h.width, v.size());
  }
  EXPECT_NEAR(inside, 20000 * 0.99994, 20);  // within 4 σ
  EXPECT_NEAR(expected, inside, 0.01 * inside);
  // The central bin holds what the curve says, within sampling noise.
  const double centre = NormalBinCount(0.01, 0.1, h.width, v.size());
  EXPECT_NEAR(h.counts[20], centre, 4 * std::sqrt(centre));
}

}  // namespace
}  // namespace rigcal
