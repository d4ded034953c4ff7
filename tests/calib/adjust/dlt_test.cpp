// SPDX-License-Identifier: Apache-2.0
#include "calib/adjust/dlt.h"

#include <gtest/gtest.h>

#include "calib/adjust/rotation_average.h"
#include "tests/calib/adjust/fixture.h"

namespace rigcal {
namespace {

CameraInterior Pinhole() {
  CameraInterior c;
  c[kX0] = 0.03;
  c[kY0] = -0.02;
  c[kF] = 4.2;
  return c;
}

void Project(const CameraInterior& c, const Rigid3d& world_from_cam,
             const std::vector<Eigen::Vector3d>& world, std::vector<Eigen::Vector3d>* kept,
             std::vector<Eigen::Vector2d>* image) {
  for (const auto& x : world) {
    double u, v;
    if (ProjectToMeasured(c.data(), world_from_cam, x, &u, &v) && std::abs(u) < 2.4 &&
        std::abs(v) < 1.35) {
      kept->push_back(x);
      image->emplace_back(u, v);
    }
  }
}

TEST(Dlt, RecoversPinholeAndPoseFromNonCoplanarPoints) {
  const CameraInterior c = Pinhole();
  const Rigid3d truth = testing::LookAt({700.0, 500.0, 2600.0}, {600.0, 400.0, 300.0});
  std::vector<Eigen::Vector3d> world;
  std::vector<Eigen::Vector2d> image;
  Project(c, truth, testing::BoxPoints(), &world, &image);
  ASSERT_GE(world.size(), 30u);
  const auto dlt = SolveDlt(world, image);
  ASSERT_TRUE(dlt.ok()) << dlt.error();
  EXPECT_NEAR(dlt->f, c[kF], 1e-6);
  EXPECT_NEAR(dlt->x0, c[kX0], 1e-6);
  EXPECT_NEAR(dlt->y0, c[kY0], 1e-6);
  EXPECT_LT((dlt->world_from_cam.translation - truth.translation).norm(), 1e-3);
  EXPECT_LT(RotationAngleBetween(dlt->world_from_cam.rotation, truth.rotation), 1e-8);
}

TEST(Dlt, RefusesCoplanarPointsAndTooFewPoints) {
  std::vector<Eigen::Vector3d> plane;
  std::vector<Eigen::Vector2d> image;
  for (int i = 0; i < 10; ++i) {
    plane.emplace_back(100.0 * i, 37.0 * (i % 3), 0.0);
    image.emplace_back(0.1 * i, 0.05 * (i % 3));
  }
  EXPECT_FALSE(SolveDlt(plane, image).ok());
  plane.resize(5);
  image.resize(5);
  const auto few = SolveDlt(plane, image);
  ASSERT_FALSE(few.ok());
  EXPECT_NE(few.error().find("at least 6"), std::string::npos);
}

TEST(Zhang, RecoversInteriorFromPlanarViews) {
  const CameraInterior c = Pinhole();
  std::vector<Eigen::Vector3d> board;
  for (int i = 0; i < 9; ++i) {
    for (int j = 0; j < 6; ++j) board.emplace_back(30.0 * i, 30.0 * j, 0.0);
  }
  std::vector<Eigen::Matrix3d> hs;
  for (const Eigen::Vector3d& centre :
       {Eigen::Vector3d(300.0, 200.0, 600.0), Eigen::Vector3d(-150.0, 50.0, 500.0),
        Eigen::Vector3d(120.0, -250.0, 550.0), Eigen::Vector3d(0.0, 300.0, 450.0)}) {
    const Rigid3d pose = testing::LookAt(centre, {120.0, 75.0, 0.0});
    std::vector<Eigen::Vector3d> kept;
    std::vector<Eigen::Vector2d> image;
    Project(c, pose, board, &kept, &image);
    std::vector<Eigen::Vector2d> plane;
    for (const auto& p : kept) plane.push_back(p.head<2>());
    const auto h = SolveHomography(plane, image);
    ASSERT_TRUE(h.ok()) << h.error();
    hs.push_back(*h);
  }
  const auto interior = InteriorFromHomographies(hs);
  ASSERT_TRUE(interior.ok()) << interior.error();
  EXPECT_NEAR((*interior)[kF], c[kF], 1e-5);
  EXPECT_NEAR((*interior)[kX0], c[kX0], 1e-5);
  EXPECT_NEAR((*interior)[kY0], c[kY0], 1e-5);

  const auto one = InteriorFromHomographies({hs[0]});
  ASSERT_TRUE(one.ok()) << one.error();
  EXPECT_NEAR((*one)[kF], c[kF], 0.05 * c[kF]);  // principal point assumed at the centre
}

TEST(RotationAverage, IsRobustToAnOutlier) {
  const Eigen::Matrix3d truth = RotationFromPhiOmegaKappa(0.3, -0.1, 0.2);
  std::vector<Eigen::Matrix3d> rs;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d d(1e-3 * std::sin(k), 1e-3 * std::cos(3 * k), 1e-3 * std::sin(5 * k + 1));
    rs.push_back(truth * RotationFromAngleAxis(d.data()));
  }
  rs.push_back(RotationFromPhiOmegaKappa(1.3, 0.5, -0.4));
  EXPECT_LT(RotationAngleBetween(AverageRotations(rs), truth), 1.5e-3);
}

}  // namespace
}  // namespace rigcal
