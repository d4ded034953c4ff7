// SPDX-License-Identifier: Apache-2.0
// Unit tests of the detector's plane geometry (calib/decode/geometry.h) and
// of the coded marker's outline homography (outline_homography.h).

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "calib/decode/geometry.h"
#include "calib/decode/markers.h"
#include "calib/decode/outline_homography.h"

namespace rigcal::decode {
namespace {

// Marker plane (units of p) -> image of a camera of focal length f px that
// sees the plane at `tilt_deg`, `distance` p away, rolled by `roll_deg`.
Eigen::Matrix3d ObliqueView(double f, double tilt_deg, double roll_deg, double distance) {
  const double t = tilt_deg * M_PI / 180.0, r = roll_deg * M_PI / 180.0;
  const Eigen::Matrix3d rot = (Eigen::AngleAxisd(r, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(t, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
  Eigen::Matrix3d m;
  m.col(0) = rot.col(0);
  m.col(1) = rot.col(1);
  m.col(2) = Eigen::Vector3d(3.0, -2.0, distance);  // the plane origin, off the axis
  Eigen::Matrix3d k;
  k << f, 0, 960, 0, f, 540, 0, 0, 1;
  return k * m;
}

std::vector<Eigen::Vector2d> CirclePoints(const Eigen::Matrix3d& h, double radius, int n) {
  std::vector<Eigen::Vector2d> out;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * M_PI * i / n;
    out.push_back(Apply(h, Eigen::Vector2d(radius * std::cos(a), radius * std::sin(a))));
  }
  return out;
}

TEST(FitHomography, RecoversAPerspectiveMapAndRefusesDegenerateInput) {
  const Eigen::Matrix3d h = ObliqueView(1500.0, 50.0, 20.0, 60.0);
  std::vector<Eigen::Vector2d> from, to;
  for (int i = -1; i <= 1; ++i) {
    for (int j = -1; j <= 1; ++j) {
      from.emplace_back(i, j);
      to.push_back(Apply(h, from.back()));
    }
  }
  const auto fitted = FitHomography(from, to);
  ASSERT_TRUE(fitted);
  for (const auto& p : from) EXPECT_LT((Apply(*fitted, p) - Apply(h, p)).norm(), 1e-6);
  const std::vector<Eigen::Vector2d> line = {{0, 0}, {1, 0}, {2, 0}, {3, 0}};
  EXPECT_FALSE(FitHomography(line, line));
}

TEST(FitEllipse, RecoversAnImagedCircleAndItsBiasedCentre) {
  const Eigen::Matrix3d h = ObliqueView(1500.0, 60.0, 35.0, 40.0);
  const auto e = FitEllipse(CirclePoints(h, 2.0, 48));
  ASSERT_TRUE(e);
  for (const auto& p : CirclePoints(h, 2.0, 7)) {
    EXPECT_NEAR(e->Normalise(p).norm(), 1.0, 1e-9);
  }
  const auto centre = ProjectedCircleCentre(h, 2.0);
  ASSERT_TRUE(centre);
  EXPECT_LT((*centre - e->centre).norm(), 1e-6);
  // Under perspective the ellipse centre is not the image of the circle's.
  EXPECT_GT((e->centre - Apply(h, Eigen::Vector2d::Zero())).norm(), 0.5);
}

TEST(FitLine, IntersectsTwoLines) {
  const std::vector<Eigen::Vector2d> a = {{0, 0}, {1, 1}, {2, 2}}, b = {{0, 2}, {2, 0}};
  const auto la = FitLine(a), lb = FitLine(b);
  ASSERT_TRUE(la && lb);
  const auto x = Intersect(*la, *lb);
  ASSERT_TRUE(x);
  EXPECT_LT((*x - Eigen::Vector2d(1, 1)).norm(), 1e-12);
  EXPECT_NEAR(la->Distance({0, 2}), std::sqrt(2.0), 1e-12);
}

// The outline homography puts the disk centre where the true homography
// does, from the exact outline and the dots' blob centres, starting from a
// homography of the dots alone that is a pixel or more off.
TEST(FitOutlineHomography, FindsTheDiskCentreUnderStrongPerspective) {
  for (const double tilt : {0.0, 30.0, 50.0, 70.0}) {
    SCOPED_TRACE("tilt " + std::to_string(tilt));
    const Eigen::Matrix3d h = ObliqueView(1800.0, tilt, 117.0, 25.0);
    const auto outline = FitEllipse(CirclePoints(h, 2.0, 64));
    ASSERT_TRUE(outline);
    std::vector<DotSighting> dots;
    std::vector<Eigen::Vector2d> lattice, image;
    const double positions[5][2] = {{1, 0}, {1, -1}, {-1, -1}, {0, 1}, {-1, 0}};
    for (int k = 0; k < 5; ++k) {
      const Eigen::Vector2d l(positions[k][0], positions[k][1]);
      const double radius = k < 3 ? kOrientationDotRadius : kCodeDotRadius;
      Eigen::Matrix3d at = Eigen::Matrix3d::Identity();
      at.topRightCorner<2, 1>() = l;
      const auto blob = ProjectedCircleCentre(h * at, radius);
      ASSERT_TRUE(blob);
      dots.push_back({l, radius, *blob});
      lattice.push_back(l);
      image.push_back(*blob + Eigen::Vector2d(0.3 * (k % 2), -0.2 * (k % 3)));  // a rough start
    }
    const auto start = FitHomography(lattice, image);
    ASSERT_TRUE(start);
    const auto fitted = FitOutlineHomography(*outline, dots, *start);
    ASSERT_TRUE(fitted);
    const Eigen::Vector2d truth = Apply(h, Eigen::Vector2d::Zero());
    EXPECT_LT((Apply(*fitted, Eigen::Vector2d::Zero()) - truth).norm(), 1e-4);
    for (const auto& p : CirclePoints(*fitted, 2.0, 5)) {
      EXPECT_NEAR(outline->Normalise(p).norm(), 1.0, 1e-9);
    }
  }
  Ellipse e;
  e.a = e.b = 10.0;
  EXPECT_FALSE(FitOutlineHomography(e, {}, Eigen::Matrix3d::Identity()));
}

}  // namespace
}  // namespace rigcal::decode
