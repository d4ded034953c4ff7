// SPDX-License-Identifier: Apache-2.0
// The cost functors against the model's transforms (rig.h, eq. 3): the
// angle-axis shortcut of PointInPoseFrame must give the same camera-frame
// point as world_from_cam of rigid3.h, and the fixed-point costs the same
// residuals and Jacobians as those with a point block.

#include "calib/adjust/cost.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <memory>
#include <vector>

#include "tests/calib/adjust/fixture.h"

namespace rigcal {
namespace {

Rigid3d Pose(double phi, double omega, double kappa, const Eigen::Vector3d& t) {
  Rigid3d r;
  r.rotation = RotationFromPhiOmegaKappa(phi, omega, kappa);
  r.translation = t;
  return r;
}

TEST(Cost, PointInPoseFrameIsCamFromWorldOfTheRigidTransform) {
  const Rigid3d world_from_cam = Pose(0.4, -0.2, 1.1, {100.0, -50.0, 1500.0});
  std::array<double, kPoseSize> pose;
  PoseFromRigid(world_from_cam, pose.data());
  const Eigen::Vector3d x(300.0, 200.0, -100.0);
  const Eigen::Vector3d expected =
      world_from_cam.rotation.transpose() * (x - world_from_cam.translation);
  EXPECT_LT((PointInPoseFrame(pose.data(), x) - expected).norm(), 1e-9);
}

TEST(Cost, SlaveResidualFollowsEquation3) {
  const CameraInterior interior = testing::WebcamInterior(4.2);
  const Rigid3d world_from_master = Pose(0.1, 0.05, -0.3, {0.0, 0.0, 1300.0});
  const Rigid3d master_from_cam = Pose(0.785, 0.01, 0.02, {80.0, 3.0, -40.0});
  const Rigid3d world_from_cam = WorldFromCam(world_from_master, master_from_cam);
  // An object point in front of the slave: 2 m along its viewing axis, off-axis.
  Eigen::Vector3d x =
      world_from_cam.translation + world_from_cam.rotation * Eigen::Vector3d(150.0, -90.0, -2000.0);
  const Eigen::Vector2d observed(0.31, -0.18);
  const double scale = 1.0 / 0.003;
  std::array<double, kPoseSize> master, relative;
  PoseFromRigid(world_from_master, master.data());
  PoseFromRigid(master_from_cam, relative.data());

  double expected[2], slave[2], fixed[2];
  const CollinearityResidual residual{observed, scale};
  ASSERT_TRUE(residual(interior.data(), world_from_cam, x, expected));
  ASSERT_TRUE(
      (SlaveCost{residual})(interior.data(), master.data(), relative.data(), x.data(), slave));
  ASSERT_TRUE(
      (FixedPointSlaveCost{residual, x})(interior.data(), master.data(), relative.data(), fixed));
  for (int k = 0; k < 2; ++k) {
    EXPECT_NEAR(slave[k], expected[k], 1e-9);
    EXPECT_NEAR(fixed[k], expected[k], 1e-9);
  }

  // Jacobians of the shared blocks agree between the two forms.
  std::unique_ptr<ceres::CostFunction> with_point(SlaveCost::Create(observed, scale));
  std::unique_ptr<ceres::CostFunction> without(FixedPointSlaveCost::Create(observed, scale, x));
  const double* params4[] = {interior.data(), master.data(), relative.data(), x.data()};
  const double* params3[] = {interior.data(), master.data(), relative.data()};
  std::array<double, 2 * 9> ji4, ji3;
  std::array<double, 2 * 6> jm4, jm3, jr4, jr3;
  std::array<double, 2 * 3> jp4;
  double* jac4[] = {ji4.data(), jm4.data(), jr4.data(), jp4.data()};
  double* jac3[] = {ji3.data(), jm3.data(), jr3.data()};
  double r4[2], r3[2];
  ASSERT_TRUE(with_point->Evaluate(params4, r4, jac4));
  ASSERT_TRUE(without->Evaluate(params3, r3, jac3));
  for (size_t k = 0; k < ji4.size(); ++k)
    EXPECT_NEAR(ji4[k], ji3[k], 1e-9 * (1.0 + std::abs(ji4[k])));
  for (size_t k = 0; k < jm4.size(); ++k)
    EXPECT_NEAR(jm4[k], jm3[k], 1e-9 * (1.0 + std::abs(jm4[k])));
  for (size_t k = 0; k < jr4.size(); ++k)
    EXPECT_NEAR(jr4[k], jr3[k], 1e-9 * (1.0 + std::abs(jr4[k])));
}

// The chain-rule forms give the residuals and Jacobians of the automatic
// ones to rounding (the same residuals with and without Jacobians), and fail
// where they fail.
TEST(Cost, ChainRuleCostsMatchAutomaticDifferentiation) {
  CameraInterior interior = testing::WebcamInterior(4.2);
  interior[kX0] = 0.012;
  interior[kP1] = 2e-4;
  interior[kB1] = 1e-4;
  const Rigid3d world_from_master = Pose(0.1, 0.05, -0.3, {10.0, -20.0, 1300.0});
  const Rigid3d master_from_cam = Pose(0.785, 0.01, 0.02, {80.0, 3.0, -40.0});
  const Rigid3d world_from_cam = WorldFromCam(world_from_master, master_from_cam);
  const Eigen::Vector3d x =
      world_from_cam.translation + world_from_cam.rotation * Eigen::Vector3d(150.0, -90.0, -2000.0);
  const Eigen::Vector3d y = world_from_master.translation +
                            world_from_master.rotation * Eigen::Vector3d(-300.0, 200.0, -1800.0);
  const Eigen::Vector2d observed(0.31, -0.18);
  const double scale = 0.7 / 0.003;
  std::array<double, kPoseSize> master, relative;
  PoseFromRigid(world_from_master, master.data());
  PoseFromRigid(master_from_cam, relative.data());
  // `b`'s residuals and Jacobians are `a`'s to `tolerance` (relative), with
  // and without Jacobians asked for; with `constant_first`, also when the
  // first block is constant (its Jacobian not asked for).
  const auto expect_same = [](ceres::CostFunction& a, ceres::CostFunction& b,
                              const std::vector<const double*>& params,
                              const std::vector<int>& sizes, double tolerance,
                              bool constant_first) {
    std::vector<std::vector<double>> ja, jb;
    std::vector<double*> pa, pb;
    for (int n : sizes) {
      ja.emplace_back(2 * static_cast<size_t>(n));
      jb.emplace_back(2 * static_cast<size_t>(n));
      pa.push_back(ja.back().data());
      pb.push_back(jb.back().data());
    }
    double ra[2], rb[2], plain[2];
    ASSERT_TRUE(a.Evaluate(params.data(), ra, pa.data()));
    ASSERT_TRUE(b.Evaluate(params.data(), rb, pb.data()));
    ASSERT_TRUE(b.Evaluate(params.data(), plain, nullptr));
    for (int k = 0; k < 2; ++k) {
      EXPECT_NEAR(rb[k], ra[k], tolerance * (1.0 + std::abs(ra[k])));
      EXPECT_EQ(plain[k], rb[k]);
    }
    for (size_t i = 0; i < sizes.size(); ++i) {
      for (size_t k = 0; k < ja[i].size(); ++k)
        EXPECT_NEAR(jb[i][k], ja[i][k], tolerance * (1.0 + std::abs(ja[i][k]))) << i << " " << k;
    }
    if (!constant_first) return;
    pb[0] = nullptr;
    ASSERT_TRUE(b.Evaluate(params.data(), rb, pb.data()));
    for (size_t k = 0; k < ja.back().size(); ++k)
      EXPECT_NEAR(jb.back()[k], ja.back()[k], tolerance * (1.0 + std::abs(ja.back()[k])));
  };
  {
    std::unique_ptr<ceres::CostFunction> automatic(FixedPointSlaveCost::Create(observed, scale, x));
    FixedPointSlaveChainCost chain(observed, scale, x);
    // The chain-rule costs evaluate in doubles, which round unlike Jets.
    expect_same(*automatic, chain, {interior.data(), master.data(), relative.data()}, {9, 6, 6},
                1e-12, true);
  }
  {
    std::unique_ptr<ceres::CostFunction> automatic(FixedPointShotCost::Create(observed, scale, y));
    FixedPointShotChainCost chain(observed, scale, y);
    expect_same(*automatic, chain, {interior.data(), master.data()}, {9, 6}, 1e-12, true);
  }
  // The frame costs: the same to rounding (the rotation by its matrix, not
  // the angle-axis formula), with frames that hold the poses and with
  // frames of other values (made on the spot then).
  std::array<double, kPoseSize> other_master = master, other_relative = relative;
  other_master[1] += 0.1;
  other_relative[5] -= 3.0;
  for (const bool current : {true, false}) {
    const PoseFrame master_frame(current ? master.data() : other_master.data());
    const PoseFrame relative_frame(current ? relative.data() : other_relative.data());
    EXPECT_EQ(master_frame.Holds(master.data()), current);
    std::unique_ptr<ceres::CostFunction> slave(FixedPointSlaveCost::Create(observed, scale, x));
    FixedPointSlaveFrameCost slave_frame(observed, scale, x, &master_frame, &relative_frame);
    expect_same(*slave, slave_frame, {interior.data(), master.data(), relative.data()}, {9, 6, 6},
                1e-10, false);
    std::unique_ptr<ceres::CostFunction> shot(FixedPointShotCost::Create(observed, scale, y));
    FixedPointShotFrameCost shot_frame(observed, scale, y, &master_frame);
    expect_same(*shot, shot_frame, {interior.data(), master.data()}, {9, 6}, 1e-10, false);
  }

  // Behind the camera both fail.
  const Eigen::Vector3d behind =
      world_from_master.translation + world_from_master.rotation * Eigen::Vector3d(0, 0, 500.0);
  FixedPointShotChainCost chain(observed, scale, behind);
  std::array<double, 18> ji;
  std::array<double, 12> jp;
  double* jac[] = {ji.data(), jp.data()};
  const double* params[] = {interior.data(), master.data()};
  double r[2];
  EXPECT_FALSE(chain.Evaluate(params, r, jac));
  EXPECT_FALSE(chain.Evaluate(params, r, nullptr));
}

TEST(Cost, PointBehindTheCameraFailsTheResidual) {
  const CameraInterior interior = testing::WebcamInterior(4.2);
  std::array<double, kPoseSize> pose{};
  const Eigen::Vector3d behind(0.0, 0.0, 100.0);  // the camera looks along -z
  double r[2];
  EXPECT_FALSE((FixedPointShotCost{{Eigen::Vector2d::Zero(), 1.0}, behind})(interior.data(),
                                                                            pose.data(), r));
  EXPECT_TRUE((FixedPointShotCost{{Eigen::Vector2d::Zero(), 1.0}, -behind})(interior.data(),
                                                                            pose.data(), r));
}

}  // namespace
}  // namespace rigcal
