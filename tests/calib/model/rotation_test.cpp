// SPDX-License-Identifier: Apache-2.0
#include "calib/model/rotation.h"

#include <gtest/gtest.h>

#include <random>

namespace rigcal {
namespace {

Eigen::Matrix3d AboutX(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).matrix(); }
Eigen::Matrix3d AboutY(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).matrix(); }
Eigen::Matrix3d AboutZ(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).matrix(); }

TEST(PhiOmegaKappa, ElementsByHand) {
  const double phi = 0.1, omega = 0.2, kappa = 0.3;
  const Eigen::Matrix3d r = RotationFromPhiOmegaKappa(phi, omega, kappa);
  using std::cos;
  using std::sin;
  EXPECT_NEAR(r(0, 0), cos(phi) * cos(kappa) - sin(phi) * sin(omega) * sin(kappa), 1e-15);
  EXPECT_NEAR(r(0, 2), -sin(phi) * cos(omega), 1e-15);
  EXPECT_NEAR(r(1, 2), -sin(omega), 1e-15);
  EXPECT_NEAR(r(2, 1), -sin(phi) * sin(kappa) + cos(phi) * sin(omega) * cos(kappa), 1e-15);
  // Numbers worked out by hand for (0.1, 0.2, 0.3).
  EXPECT_NEAR(r(1, 0), 0.2896294776, 1e-9);  // cos 0.2 sin 0.3
  EXPECT_NEAR(r(2, 2), 0.9751703272, 1e-9);  // cos 0.1 cos 0.2
}

TEST(PhiOmegaKappa, IsThePrimaryRotationsProduct) {
  // R_φ about Y in the photogrammetric sense (a3 = -sinφ) is Eigen's
  // rotation by -φ; ω about X and κ about Z are the usual ones.
  const double phi = -0.7, omega = 0.4, kappa = 2.1;
  const Eigen::Matrix3d expected = AboutY(-phi) * AboutX(omega) * AboutZ(kappa);
  EXPECT_TRUE(RotationFromPhiOmegaKappa(phi, omega, kappa).isApprox(expected, 1e-14));
}

TEST(PhiOmegaKappa, RoundTripOverTheWholeRange) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> any(-M_PI + 1e-6, M_PI - 1e-6);
  std::uniform_real_distribution<double> tilt(-M_PI / 2 + 1e-3, M_PI / 2 - 1e-3);
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d angles(any(rng), tilt(rng), any(rng));
    const Eigen::Matrix3d r = RotationFromPhiOmegaKappa(angles[0], angles[1], angles[2]);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
    EXPECT_TRUE((r * r.transpose()).isApprox(Eigen::Matrix3d::Identity(), 1e-12));
    const Eigen::Vector3d back = PhiOmegaKappaFromRotation(r);
    EXPECT_NEAR((back - angles).norm(), 0.0, 1e-9) << angles.transpose();
  }
}

TEST(PhiOmegaKappa, GimbalLockGivesAnEquivalentRotation) {
  for (const double omega : {M_PI / 2, -M_PI / 2}) {
    const Eigen::Matrix3d r = RotationFromPhiOmegaKappa(0.4, omega, 0.3);
    const Eigen::Vector3d a = PhiOmegaKappaFromRotation(r);
    EXPECT_DOUBLE_EQ(a[2], 0.0);
    EXPECT_TRUE(RotationFromPhiOmegaKappa(a[0], a[1], a[2]).isApprox(r, 1e-12));
  }
}

TEST(PhiOmegaKappa, DegreesReport) {
  const Eigen::Matrix3d r = RotationFromPhiOmegaKappa(M_PI / 4, 0.0, -M_PI / 6);
  const Eigen::Vector3d deg = PhiOmegaKappaDegFromRotation(r);
  EXPECT_NEAR(deg[0], 45.0, 1e-12);
  EXPECT_NEAR(deg[1], 0.0, 1e-12);
  EXPECT_NEAR(deg[2], -30.0, 1e-12);
}

TEST(SolverParameterisation, AngleAxisRoundTrip) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Matrix3d r = RotationFromPhiOmegaKappa(3 * u(rng), 1.5 * u(rng), 3 * u(rng));
    const Eigen::Vector3d aa = AngleAxisFromRotation(r);
    EXPECT_TRUE(RotationFromAngleAxis(aa.data()).isApprox(r, 1e-12));
    const Eigen::Vector4d q = QuaternionFromRotation(r);
    EXPECT_TRUE(RotationFromQuaternion(q.data()).isApprox(r, 1e-12));
  }
  const Eigen::Vector3d aa(0.0, 0.0, M_PI / 2);
  EXPECT_TRUE(RotationFromAngleAxis(aa.data()).isApprox(AboutZ(M_PI / 2), 1e-14));
}

TEST(SolverParameterisation, NearestRotationRepairsDrift) {
  const Eigen::Matrix3d r = RotationFromPhiOmegaKappa(0.3, -0.2, 1.0);
  Eigen::Matrix3d noisy = r;
  noisy(0, 1) += 1e-4;
  noisy(2, 0) -= 2e-4;
  const Eigen::Matrix3d fixed = NearestRotation(noisy);
  EXPECT_NEAR(fixed.determinant(), 1.0, 1e-12);
  EXPECT_TRUE(fixed.isApprox(r, 1e-3));
}

}  // namespace
}  // namespace rigcal
