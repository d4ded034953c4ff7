// SPDX-License-Identifier: Apache-2.0
#include "calib/model/rig.h"

#include <gtest/gtest.h>

#include "tests/calib/model/test_cameras.h"

namespace rigcal {
namespace {

Rigid3d Pose(double phi, double omega, double kappa, const Eigen::Vector3d& centre) {
  return {RotationFromPhiOmegaKappa(phi, omega, kappa), centre};
}

TEST(Rig, SlaveOrientationIsEquationThree) {
  const Rigid3d world_from_master = Pose(0.3, -0.1, 1.2, {1200.0, -300.0, 1500.0});
  const Rigid3d master_from_cam = Pose(0.785, 0.02, -0.01, {-60.0, 3.0, -25.0});
  const Rigid3d world_from_cam = WorldFromCam(world_from_master, master_from_cam);
  // Xs_ik = R_0k T_i + Xs_0k, R_ik = R_0k R_i.
  const Eigen::Vector3d xs =
      world_from_master.rotation * master_from_cam.translation + world_from_master.translation;
  EXPECT_TRUE(world_from_cam.translation.isApprox(xs, 1e-14));
  EXPECT_TRUE(world_from_cam.rotation.isApprox(
      world_from_master.rotation * master_from_cam.rotation, 1e-14));
}

TEST(Rig, RelativeOrientationIsEquationFour) {
  const Rigid3d world_from_u = Pose(-0.4, 0.1, 0.2, {100.0, 200.0, 300.0});
  const Rigid3d world_from_v = Pose(0.5, -0.2, 0.1, {-50.0, 20.0, 310.0});
  const Rigid3d v_from_u = RelativeOrientation(world_from_u, world_from_v);
  const Eigen::Matrix3d rv_t = world_from_v.rotation.transpose();
  EXPECT_TRUE(v_from_u.translation.isApprox(
      rv_t * (world_from_u.translation - world_from_v.translation), 1e-14));
  EXPECT_TRUE(v_from_u.rotation.isApprox(rv_t * world_from_u.rotation, 1e-14));
}

TEST(Rig, RelativeOrientationRecoversTheConstantOne) {
  const Rigid3d master_from_cam = Pose(-0.785, 0.01, 0.03, {45.0, -2.0, -30.0});
  for (int k = 0; k < 5; ++k) {
    const Rigid3d world_from_master = Pose(0.2 * k, 0.05 * k, -0.1 * k, {10.0 * k, 5.0, -3.0 * k});
    const Rigid3d world_from_cam = WorldFromCam(world_from_master, master_from_cam);
    const Rigid3d back = RelativeOrientation(world_from_cam, world_from_master);
    EXPECT_TRUE(back.rotation.isApprox(master_from_cam.rotation, 1e-13));
    EXPECT_TRUE(back.translation.isApprox(master_from_cam.translation, 1e-12));
  }
}

TEST(Rig, Rigid3InverseAndComposition) {
  const Rigid3d a = Pose(0.1, 0.2, 0.3, {1, 2, 3});
  const Rigid3d id = a * a.Inverse();
  EXPECT_TRUE(id.rotation.isApprox(Eigen::Matrix3d::Identity(), 1e-14));
  EXPECT_LT(id.translation.norm(), 1e-14);
  const Eigen::Vector3d p(4, -5, 6);
  EXPECT_TRUE((a.Inverse() * (a * p)).isApprox(p, 1e-14));
}

TEST(Projection, MatchesTheWrittenOutCollinearityEquations) {
  const CameraInterior c = rigcal::testing::StronglyDistortedWebcam();
  const Rigid3d world_from_cam = Pose(0.3, -0.15, 0.05, {200.0, -100.0, 2600.0});
  const Eigen::Vector3d world(350.0, 80.0, 40.0);
  double x, y;
  ASSERT_TRUE(ProjectToMeasured(c.data(), world_from_cam, world, &x, &y));
  // Collinearity with the a/b/c elements of R, on the corrected point.
  const Eigen::Matrix3d& r = world_from_cam.rotation;
  const Eigen::Vector3d d = world - world_from_cam.translation;
  const double den = r(0, 2) * d.x() + r(1, 2) * d.y() + r(2, 2) * d.z();
  const double xc = -c[kF] * (r(0, 0) * d.x() + r(1, 0) * d.y() + r(2, 0) * d.z()) / den;
  const double yc = -c[kF] * (r(0, 1) * d.x() + r(1, 1) * d.y() + r(2, 1) * d.z()) / den;
  double xc2, yc2;
  CorrectedFromMeasured(c.data(), x, y, &xc2, &yc2);
  EXPECT_NEAR(xc2, xc, 1e-10);
  EXPECT_NEAR(yc2, yc, 1e-10);
}

TEST(Projection, ToPixelAndBehindTheCamera) {
  const CameraInterior c = CameraInterior::Ideal(4.0);
  const ImageGeometry g = rigcal::testing::WebcamGeometry();
  const Rigid3d world_from_cam;  // at the origin, looking along -Z
  Eigen::Vector2d px;
  ASSERT_TRUE(ProjectToPixel(c, g, world_from_cam, {0.0, 0.0, -1000.0}, &px));
  EXPECT_NEAR(px.x(), 959.5, 1e-12);
  EXPECT_NEAR(px.y(), 539.5, 1e-12);
  // x = 4 * 100/1000 = 0.4 mm = 160 px right of centre; y up = rows up.
  ASSERT_TRUE(ProjectToPixel(c, g, world_from_cam, {100.0, 50.0, -1000.0}, &px));
  EXPECT_NEAR(px.x(), 959.5 + 160.0, 1e-9);
  EXPECT_NEAR(px.y(), 539.5 - 80.0, 1e-9);
  EXPECT_FALSE(ProjectToPixel(c, g, world_from_cam, {0.0, 0.0, 1000.0}, &px));
}

}  // namespace
}  // namespace rigcal
