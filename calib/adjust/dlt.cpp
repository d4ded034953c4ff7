// SPDX-License-Identifier: Apache-2.0
#include "calib/adjust/dlt.h"

#include <Eigen/Dense>
#include <cmath>

namespace rigcal {
namespace {

// Similarity that moves the points' centroid to the origin and their mean
// distance from it to sqrt(dim) (Hartley).
template <int D>
Eigen::Matrix<double, D + 1, D + 1> NormalisingTransform(
    const std::vector<Eigen::Matrix<double, D, 1>>& points) {
  Eigen::Matrix<double, D, 1> centroid = Eigen::Matrix<double, D, 1>::Zero();
  for (const auto& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  double mean_dist = 0.0;
  for (const auto& p : points) mean_dist += (p - centroid).norm();
  mean_dist /= static_cast<double>(points.size());
  const double s = mean_dist > 0.0 ? std::sqrt(static_cast<double>(D)) / mean_dist : 1.0;
  Eigen::Matrix<double, D + 1, D + 1> t = Eigen::Matrix<double, D + 1, D + 1>::Identity();
  t.template topLeftCorner<D, D>() *= s;
  t.template topRightCorner<D, 1>() = -s * centroid;
  return t;
}

}  // namespace

namespace {

// Eigenvalues of the centred points' scatter matrix, ascending.
Eigen::Vector3d ScatterEigenvalues(const std::vector<Eigen::Vector3d>& world) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : world) centroid += p;
  centroid /= static_cast<double>(world.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& p : world) scatter += (p - centroid) * (p - centroid).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  return eig.eigenvalues().cwiseMax(0.0);
}

}  // namespace

double NonCoplanarity(const std::vector<Eigen::Vector3d>& world) {
  if (world.size() < 4) return 0.0;
  const Eigen::Vector3d ev = ScatterEigenvalues(world);
  return ev(2) > 0.0 ? std::sqrt(ev(0) / ev(2)) : 0.0;
}

double NonCollinearity(const std::vector<Eigen::Vector3d>& world) {
  if (world.size() < 3) return 0.0;
  const Eigen::Vector3d ev = ScatterEigenvalues(world);
  return ev(2) > 0.0 ? std::sqrt(ev(1) / ev(2)) : 0.0;
}

Expected<PinholeStart> SolveDlt(const std::vector<Eigen::Vector3d>& world,
                                const std::vector<Eigen::Vector2d>& image_mm) {
  const size_t n = world.size();
  if (n < 6 || image_mm.size() != n) {
    return MakeError("DLT needs at least 6 points, got " + std::to_string(n));
  }
  if (NonCoplanarity(world) < 0.02) return MakeError("DLT needs non-coplanar points");

  const Eigen::Matrix4d tw = NormalisingTransform<3>(world);
  const Eigen::Matrix3d ti = NormalisingTransform<2>(image_mm);
  Eigen::MatrixXd a(2 * n, 12);
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector4d xw = tw * world[k].homogeneous();
    const Eigen::Vector3d xi = ti * image_mm[k].homogeneous();
    const auto r = static_cast<Eigen::Index>(2 * k);
    a.row(r) << xw.transpose(), Eigen::RowVector4d::Zero(), -xi.x() * xw.transpose();
    a.row(r + 1) << Eigen::RowVector4d::Zero(), xw.transpose(), -xi.y() * xw.transpose();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd v = svd.matrixV().col(11);
  Eigen::Matrix<double, 3, 4> pn;
  pn << v.segment<4>(0).transpose(), v.segment<4>(4).transpose(), v.segment<4>(8).transpose();
  Eigen::Matrix<double, 3, 4> p = ti.inverse() * pn * tw;

  // p = λ K D Rᵀ (I | -Xs) with K = [[f,0,x0],[0,f,y0],[0,0,1]] and
  // D = diag(1,1,-1) (the camera looks along -z): det(K D Rᵀ) < 0 for λ > 0.
  if (p.leftCols<3>().determinant() > 0.0) p = -p;
  const Eigen::Matrix3d m = p.leftCols<3>();
  if (std::abs(m.determinant()) < 1e-300) return MakeError("DLT is degenerate");

  // RQ decomposition m = U Q via QR of the row-reversed transpose.
  Eigen::Matrix3d j = Eigen::Matrix3d::Zero();
  j(0, 2) = j(1, 1) = j(2, 0) = 1.0;
  const Eigen::HouseholderQR<Eigen::Matrix3d> qr((j * m).transpose());
  const Eigen::Matrix3d q1 = qr.householderQ();
  const Eigen::Matrix3d r1 = qr.matrixQR().triangularView<Eigen::Upper>();
  Eigen::Matrix3d u = j * r1.transpose() * j;
  Eigen::Matrix3d q = j * q1.transpose();
  const Eigen::Vector3d signs = u.diagonal().cwiseSign();
  u = u * signs.asDiagonal();
  q = signs.asDiagonal() * q;
  // Now det(q) = -1; q = D Rᵀ' with a proper rotation.
  const Eigen::Matrix3d d = Eigen::Vector3d(1.0, 1.0, -1.0).asDiagonal();
  const Eigen::Matrix3d r_transpose = d * q;
  if (r_transpose.determinant() < 0.0) return MakeError("DLT decomposition is not a rotation");

  const double lambda = u(2, 2);
  PinholeStart start;
  start.f = 0.5 * (u(0, 0) + u(1, 1)) / lambda;
  start.x0 = u(0, 2) / lambda;
  start.y0 = u(1, 2) / lambda;
  start.world_from_cam.rotation = r_transpose.transpose();
  start.world_from_cam.translation = -m.inverse() * p.col(3);
  if (!(start.f > 0.0)) return MakeError("DLT gives a non-positive principal distance");

  // Every point must lie in front of the camera.
  int behind = 0;
  for (const auto& x : world) {
    const Eigen::Vector3d pc = start.world_from_cam.Inverse() * x;
    behind += pc.z() >= 0.0;
  }
  if (behind > 0)
    return MakeError("DLT puts " + std::to_string(behind) + " points behind the camera");
  return start;
}

Expected<Eigen::Matrix3d> SolveHomography(const std::vector<Eigen::Vector2d>& plane,
                                          const std::vector<Eigen::Vector2d>& image_mm) {
  const size_t n = plane.size();
  if (n < 4 || image_mm.size() != n) {
    return MakeError("a homography needs at least 4 points, got " + std::to_string(n));
  }
  const Eigen::Matrix3d tp = NormalisingTransform<2>(plane);
  const Eigen::Matrix3d ti = NormalisingTransform<2>(image_mm);
  Eigen::MatrixXd a(2 * n, 9);
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d xp = tp * plane[k].homogeneous();
    const Eigen::Vector3d xi = ti * image_mm[k].homogeneous();
    const auto r = static_cast<Eigen::Index>(2 * k);
    a.row(r) << xp.transpose(), Eigen::RowVector3d::Zero(), -xi.x() * xp.transpose();
    a.row(r + 1) << Eigen::RowVector3d::Zero(), xp.transpose(), -xi.y() * xp.transpose();
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a, Eigen::ComputeFullV);
  const Eigen::VectorXd sv = svd.singularValues();
  if (sv(7) < 1e-9 * sv(0)) return MakeError("homography is degenerate (collinear points)");
  const Eigen::VectorXd v = svd.matrixV().col(8);
  Eigen::Matrix3d hn;
  hn << v.segment<3>(0).transpose(), v.segment<3>(3).transpose(), v.segment<3>(6).transpose();
  Eigen::Matrix3d h = ti.inverse() * hn * tp;
  return Eigen::Matrix3d(h / h.norm());
}

Expected<CameraInterior> InteriorFromHomographies(
    const std::vector<Eigen::Matrix3d>& homographies) {
  if (homographies.empty()) return MakeError("no planar view to start the interior from");
  // B = K^-T K^-1 ∝ [[1,0,-x0],[0,1,-y0],[-x0,-y0,x0²+y0²+f²]]; unknowns
  // b = (B11, B13, B23, B33). h_iᵀ B h_j for columns i, j of each homography:
  // h1ᵀBh2 = 0 and h1ᵀBh1 - h2ᵀBh2 = 0.
  auto row = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return Eigen::RowVector4d(a(0) * b(0) + a(1) * b(1), a(0) * b(2) + a(2) * b(0),
                              a(1) * b(2) + a(2) * b(1), a(2) * b(2));
  };
  const auto n = static_cast<Eigen::Index>(homographies.size());
  Eigen::MatrixXd v(2 * n, 4);
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Matrix3d& h = homographies[static_cast<size_t>(k)];
    v.row(2 * k) = row(h.col(0), h.col(1));
    v.row(2 * k + 1) = row(h.col(0), h.col(0)) - row(h.col(1), h.col(1));
  }
  CameraInterior interior;
  if (n >= 2) {
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(v, Eigen::ComputeFullV);
    const Eigen::Vector4d b = svd.matrixV().col(3);
    const bool well_posed = svd.singularValues()(2) > 1e-6 * svd.singularValues()(0);
    if (well_posed && std::abs(b(0)) > 0.0) {
      const double x0 = -b(1) / b(0);
      const double y0 = -b(2) / b(0);
      const double f2 = b(3) / b(0) - x0 * x0 - y0 * y0;
      if (f2 > 0.0) {
        interior[kX0] = x0;
        interior[kY0] = y0;
        interior[kF] = std::sqrt(f2);
        return interior;
      }
    }
  }
  // Principal point at the centre: B13 = B23 = 0, unknowns (B11, B33).
  Eigen::MatrixXd v2(2 * n, 2);
  v2.col(0) = v.col(0);
  v2.col(1) = v.col(3);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd2(v2, Eigen::ComputeFullV);
  const Eigen::Vector2d b = svd2.matrixV().col(1);
  if (!(std::abs(b(0)) > 0.0) || !(b(1) / b(0) > 0.0)) {
    return MakeError("the planar views do not determine a principal distance (fronto-parallel?)");
  }
  interior[kF] = std::sqrt(b(1) / b(0));
  return interior;
}

}  // namespace rigcal
