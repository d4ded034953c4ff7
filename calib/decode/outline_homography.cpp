// SPDX-License-Identifier: Apache-2.0
#include "calib/decode/outline_homography.h"

#include <Eigen/Dense>
#include <cmath>
#include <vector>

namespace rigcal::decode {
namespace {

// Unit circle -> the outline ellipse.
Eigen::Matrix3d EllipseFrame(const Ellipse& e) {
  const Eigen::Vector2d e1(std::cos(e.angle), std::sin(e.angle));
  const Eigen::Vector2d e2(-e1.y(), e1.x());
  Eigen::Matrix3d a = Eigen::Matrix3d::Identity();
  a.block<2, 1>(0, 0) = e.a * e1;
  a.block<2, 1>(0, 1) = e.b * e2;
  a.block<2, 1>(0, 2) = e.centre;
  return a;
}

// The projective map that keeps the unit circle x² + y² = w² and moves its
// centre to s / sqrt(1 + |s|²) (a Lorentz boost of (x, y, w)).
Eigen::Matrix3d Boost(const Eigen::Vector2d& s) {
  const double c = std::sqrt(1.0 + s.squaredNorm());
  Eigen::Matrix3d b;
  b.topLeftCorner<2, 2>() = Eigen::Matrix2d::Identity() + s * s.transpose() / (1.0 + c);
  b.topRightCorner<2, 1>() = s;
  b.bottomLeftCorner<1, 2>() = s.transpose();
  b(2, 2) = c;
  return b;
}

// Lattice units (p = R / 2) -> unit circle (R = 1).
const Eigen::Matrix3d kLatticeToUnit = Eigen::Vector3d(0.5, 0.5, 1.0).asDiagonal();

// (s_x, s_y, rho) -> marker plane (lattice units) -> image.
Eigen::Matrix3d Compose(const Eigen::Matrix3d& frame, const Eigen::Vector3d& x) {
  Eigen::Matrix3d rot = Eigen::Matrix3d::Identity();
  const double c = std::cos(x.z()), s = std::sin(x.z());
  rot(0, 0) = c, rot(0, 1) = -s, rot(1, 0) = s, rot(1, 1) = c;
  return frame * Boost(x.head<2>()) * rot * kLatticeToUnit;
}

// Where the blob of `dot` is centred under `h`: the centre of the dot's
// image ellipse.
Eigen::Vector2d PredictDot(const Eigen::Matrix3d& h, const DotSighting& dot) {
  Eigen::Matrix3d at = Eigen::Matrix3d::Identity();
  at.topRightCorner<2, 1>() = dot.lattice;
  const Eigen::Matrix3d local = h * at;
  if (const auto c = ProjectedCircleCentre(local, dot.radius)) return *c;
  return Apply(local, Eigen::Vector2d::Zero());
}

double Residuals(const Eigen::Matrix3d& frame, const Eigen::Vector3d& x,
                 std::span<const DotSighting> dots, Eigen::VectorXd* r) {
  const Eigen::Matrix3d h = Compose(frame, x);
  r->resize(static_cast<Eigen::Index>(2 * dots.size()));
  for (size_t k = 0; k < dots.size(); ++k) {
    r->segment<2>(static_cast<Eigen::Index>(2 * k)) = PredictDot(h, dots[k]) - dots[k].image;
  }
  return r->squaredNorm();
}

}  // namespace

std::optional<Eigen::Matrix3d> FitOutlineHomography(const Ellipse& outline,
                                                    std::span<const DotSighting> dots,
                                                    const Eigen::Matrix3d& initial) {
  if (dots.size() < 3 || !(outline.a > 0.0) || !(outline.b > 0.0)) return std::nullopt;
  const Eigen::Matrix3d frame = EllipseFrame(outline);
  // Start: the boost that puts the centre where `initial` does, and the
  // rotation left over.
  const Eigen::Matrix3d g = frame.inverse() * initial * kLatticeToUnit.inverse();
  Eigen::Vector2d centre = Apply(g, Eigen::Vector2d::Zero());
  if (!centre.allFinite()) return std::nullopt;
  if (centre.norm() > 0.9) centre *= 0.9 / centre.norm();
  const Eigen::Vector2d s0 = centre / std::sqrt(1.0 - centre.squaredNorm());
  const Eigen::Matrix3d rot = Boost(s0).inverse() * g;
  Eigen::Vector3d x(s0.x(), s0.y(), std::atan2(rot(1, 0), rot(0, 0)));

  // Levenberg-Marquardt on three unknowns, numeric derivatives.
  Eigen::VectorXd r, r_step;
  double cost = Residuals(frame, x, dots, &r);
  double lambda = 1e-6;
  for (int iteration = 0; iteration < 20; ++iteration) {
    Eigen::MatrixXd j(r.size(), 3);
    for (int p = 0; p < 3; ++p) {
      const double step = 1e-6;
      Eigen::Vector3d xp = x;
      xp(p) += step;
      Residuals(frame, xp, dots, &r_step);
      j.col(p) = (r_step - r) / step;
    }
    const Eigen::Matrix3d jtj = j.transpose() * j;
    const Eigen::Vector3d jtr = j.transpose() * r;
    bool improved = false;
    while (lambda < 1e6) {
      Eigen::Matrix3d a = jtj;
      a.diagonal() *= 1.0 + lambda;
      const Eigen::Vector3d dx = a.ldlt().solve(-jtr);
      if (!dx.allFinite()) return std::nullopt;
      const Eigen::Vector3d trial = x + dx;
      const double trial_cost = Residuals(frame, trial, dots, &r_step);
      if (trial_cost < cost) {
        const bool converged = dx.norm() < 1e-9 || cost - trial_cost < 1e-12 * cost;
        x = trial;
        cost = trial_cost;
        r = r_step;
        lambda = std::max(1e-9, lambda * 0.1);
        improved = !converged;
        break;
      }
      lambda *= 10.0;
    }
    if (!improved) break;
  }
  const Eigen::Matrix3d h = Compose(frame, x);
  if (!h.allFinite()) return std::nullopt;
  return h / h(2, 2);
}

}  // namespace rigcal::decode
