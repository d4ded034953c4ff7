// SPDX-License-Identifier: Apache-2.0
#include "calib/adjust/free_network.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <functional>

namespace rigcal {
namespace {

// Q from its blocks, as a dense product.
PointCovariance FromBlocks(size_t n, std::function<Eigen::Matrix3d(size_t, size_t)> q) {
  PointCovariance out;
  out.block = [q](size_t i) { return q(i, i); };
  out.times = [n, q](const Eigen::MatrixXd& x) {
    Eigen::MatrixXd y = Eigen::MatrixXd::Zero(x.rows(), x.cols());
    for (size_t i = 0; i < n; ++i)
      for (size_t j = 0; j < n; ++j)
        y.middleRows<3>(3 * static_cast<Eigen::Index>(i)) +=
            q(i, j) * x.middleRows<3>(3 * static_cast<Eigen::Index>(j));
    return y;
  };
  return out;
}

std::vector<Eigen::Vector3d> Points() {
  std::vector<Eigen::Vector3d> xyz;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 4; ++j) xyz.emplace_back(300.0 * i, 250.0 * j, (i % 2) * 500.0 + 40.0 * j);
  return xyz;
}

// A covariance that is all datum (the points move together by a random
// similarity) has no shape left.
TEST(FreeNetwork, ACovarianceOfTheFrameAloneVanishes) {
  const auto xyz = Points();
  const size_t n = xyz.size();
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& x : xyz) centroid += x;
  centroid /= static_cast<double>(n);
  // Q = G C Gᵀ with C the covariance of (t, ω, s).
  Eigen::Matrix<double, 7, 7> c = Eigen::Matrix<double, 7, 7>::Zero();
  c.diagonal() << 0.3, 0.2, 0.4, 1e-7, 2e-7, 1e-7, 1e-9;
  std::vector<Eigen::Matrix<double, 3, 7>> g(n);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d x = xyz[i] - centroid;
    g[i].leftCols<3>().setIdentity();
    g[i].block<3, 3>(0, 3) << 0.0, x.z(), -x.y(), -x.z(), 0.0, x.x(), x.y(), -x.x(), 0.0;
    g[i].col(6) = x;
  }
  const auto free =
      FreeNetworkPointCovariance(xyz, FromBlocks(n, [&](size_t i, size_t j) -> Eigen::Matrix3d {
                                   return g[i] * c * g[j].transpose();
                                 }));
  for (const Eigen::Matrix3d& q : free.points) EXPECT_LT(q.norm(), 1e-9);
  EXPECT_NEAR(free.datum(6, 6), 1e-9, 1e-15);
  EXPECT_NEAR(free.datum(0, 0), 0.3, 1e-9);
}

// Independent points (Q = σ² I) keep most of their variance: the 7 datum
// parameters take 7 of the 3N degrees of freedom, so the trace falls by
// exactly 7σ²; and the blocks stay symmetric and positive semi-definite.
TEST(FreeNetwork, IndependentPointsLoseSevenDegreesOfFreedom) {
  const auto xyz = Points();
  const double s2 = 0.25;
  const auto free = FreeNetworkPointCovariance(
      xyz, FromBlocks(xyz.size(), [&](size_t i, size_t j) -> Eigen::Matrix3d {
        return i == j ? Eigen::Matrix3d(s2 * Eigen::Matrix3d::Identity()) : Eigen::Matrix3d::Zero();
      }));
  double trace = 0.0;
  for (const Eigen::Matrix3d& q : free.points) {
    trace += q.trace();
    EXPECT_LT((q - q.transpose()).norm(), 1e-12);
    EXPECT_GE(Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(q).eigenvalues().minCoeff(), -1e-12);
    EXPECT_LT(q.trace(), 3.0 * s2);
  }
  EXPECT_NEAR(trace, s2 * (3.0 * static_cast<double>(xyz.size()) - 7.0), 1e-9);
}

TEST(FreeNetwork, TooFewPointsAreReturnedAsGiven) {
  const std::vector<Eigen::Vector3d> xyz = {{0, 0, 0}, {1, 0, 0}};
  const auto free = FreeNetworkPointCovariance(
      xyz,
      FromBlocks(2, [](size_t, size_t) -> Eigen::Matrix3d { return Eigen::Matrix3d::Identity(); }));
  ASSERT_EQ(free.points.size(), 2u);
  EXPECT_EQ(free.points[0], Eigen::Matrix3d::Identity());
}

}  // namespace
}  // namespace rigcal
