// SPDX-License-Identifier: Apache-2.0
#pragma once
// Point covariances of a free network: the S-transformation to the datum of
// inner constraints over all points (minimum trace; Baarda, "S-transformations
// and criterion matrices", 1973).
//
// An unsurveyed field's points come out of the adjustment in the object
// frame of docs/formats.md (the first plane's, its pose held), so their
// covariance carries that frame's uncertainty: how well the first plane's
// nominal positions fix a frame, some tenths of a millimetre that grow with
// the distance from that plane. Whoever compares the field with another
// survey, or uses it as weighted control points, fits a similarity first
// and removes exactly that share. The S-transformation does the same to the
// covariance: with G (3N x 7) the Jacobian of a similarity at the points
// (translation, small rotation, scale, about their centroid),
//
//   S = I - G (Gᵀ G)⁻¹ Gᵀ,   Q_free = S Q Sᵀ,
//
// which leaves the shape of the field and takes out the 7 datum parameters.
// Only the 3x3 blocks on the diagonal are formed, and Q G through a
// product that the caller gives (from a factored Q, in O(N) rather than the
// O(N²) of its blocks): nothing of size (3N)² is held.

#include <Eigen/Core>
#include <functional>
#include <vector>

namespace rigcal {

// The points' covariance (mm², 3 rows per point in order): its diagonal
// blocks, and its product with a 3N x k matrix.
struct PointCovariance {
  std::function<Eigen::Matrix3d(size_t i)> block;
  std::function<Eigen::MatrixXd(const Eigen::MatrixXd& x)> times;
};

struct FreeNetworkCovariance {
  std::vector<Eigen::Matrix3d> points;  // S Q Sᵀ's diagonal blocks, mm²
  // The datum's own share: the covariance of the 7 similarity parameters
  // (translation mm, rotation rad, scale) that best map the estimate onto
  // its truth, (Gᵀ G)⁻¹ Gᵀ Q G (Gᵀ G)⁻¹. Its last element is the variance of
  // the field's scale (relative, unitless).
  Eigen::Matrix<double, 7, 7> datum = Eigen::Matrix<double, 7, 7>::Zero();
};

// Fewer than 3 points, or points on one line: no similarity is determined,
// and the blocks are returned as given.
FreeNetworkCovariance FreeNetworkPointCovariance(const std::vector<Eigen::Vector3d>& xyz_mm,
                                                 const PointCovariance& q);

}  // namespace rigcal
