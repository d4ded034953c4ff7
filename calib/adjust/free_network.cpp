// SPDX-License-Identifier: Apache-2.0
#include "calib/adjust/free_network.h"

#include <Eigen/Cholesky>

namespace rigcal {
namespace {

using Block = Eigen::Matrix<double, 3, 7>;

// The similarity's Jacobian at point x (centred): d(t + ω × x + s x).
Block SimilarityJacobian(const Eigen::Vector3d& x) {
  Block g;
  g.leftCols<3>().setIdentity();
  // ω × x = -[x]× ω.
  g.block<3, 3>(0, 3) << 0.0, x.z(), -x.y(), -x.z(), 0.0, x.x(), x.y(), -x.x(), 0.0;
  g.col(6) = x;
  return g;
}

}  // namespace

FreeNetworkCovariance FreeNetworkPointCovariance(const std::vector<Eigen::Vector3d>& xyz_mm,
                                                 const PointCovariance& q) {
  const size_t n = xyz_mm.size();
  FreeNetworkCovariance out;
  out.points.resize(n);
  for (size_t i = 0; i < n; ++i) out.points[i] = q.block(i);
  if (n < 3) return out;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& x : xyz_mm) centroid += x;
  centroid /= static_cast<double>(n);
  std::vector<Block> g(n);
  Eigen::Matrix<double, 7, 7> gtg = Eigen::Matrix<double, 7, 7>::Zero();
  for (size_t i = 0; i < n; ++i) {
    g[i] = SimilarityJacobian(xyz_mm[i] - centroid);
    gtg += g[i].transpose() * g[i];
  }
  const Eigen::LDLT<Eigen::Matrix<double, 7, 7>> ldlt(gtg);
  // Collinear points leave a rotation about their line undetermined.
  if (ldlt.info() != Eigen::Success ||
      !(ldlt.vectorD().minCoeff() > 1e-12 * ldlt.vectorD().maxCoeff()))
    return out;
  const Eigen::Matrix<double, 7, 7> a = ldlt.solve(Eigen::Matrix<double, 7, 7>::Identity());
  Eigen::MatrixXd gs(3 * static_cast<Eigen::Index>(n), 7);
  for (size_t i = 0; i < n; ++i) gs.middleRows<3>(3 * static_cast<Eigen::Index>(i)) = g[i];
  const Eigen::MatrixXd qg_all = q.times(gs);
  std::vector<Block> qg(n);
  Eigen::Matrix<double, 7, 7> gtqg = Eigen::Matrix<double, 7, 7>::Zero();
  for (size_t i = 0; i < n; ++i) {
    qg[i] = qg_all.middleRows<3>(3 * static_cast<Eigen::Index>(i));
    gtqg += g[i].transpose() * qg[i];
  }
  out.datum = a * gtqg * a;
  // (S Q Sᵀ)_ii = Q_ii - G_i A (QG)_iᵀ - (QG)_i A G_iᵀ + G_i A GᵀQG A G_iᵀ.
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Matrix<double, 3, 7> gi_a = g[i] * a;
    Eigen::Matrix3d s = out.points[i] - gi_a * qg[i].transpose() - qg[i] * gi_a.transpose() +
                        gi_a * gtqg * gi_a.transpose();
    out.points[i] = 0.5 * (s + s.transpose());
  }
  return out;
}

}  // namespace rigcal
