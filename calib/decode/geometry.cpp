// SPDX-License-Identifier: Apache-2.0
#include "calib/decode/geometry.h"

#include <Eigen/Dense>
#include <cmath>
#include <vector>

namespace rigcal::decode {
namespace {

// Similarity moving the centroid to 0 and the mean distance to sqrt(2).
Eigen::Matrix3d NormalisingTransform(std::span<const Eigen::Vector2d> pts) {
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : pts) mean += p;
  mean /= static_cast<double>(pts.size());
  double spread = 0.0;
  for (const auto& p : pts) spread += (p - mean).norm();
  spread /= static_cast<double>(pts.size());
  const double s = spread > 1e-12 ? std::sqrt(2.0) / spread : 1.0;
  Eigen::Matrix3d t;
  t << s, 0, -s * mean.x(), 0, s, -s * mean.y(), 0, 0, 1;
  return t;
}

}  // namespace

std::optional<Eigen::Matrix3d> FitHomography(std::span<const Eigen::Vector2d> from,
                                             std::span<const Eigen::Vector2d> to) {
  const size_t n = from.size();
  if (n < 4 || to.size() != n) return std::nullopt;
  const Eigen::Matrix3d tf = NormalisingTransform(from);
  const Eigen::Matrix3d tt = NormalisingTransform(to);
  Eigen::MatrixXd a(2 * n, 9);
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d p = Apply(tf, from[i]);
    const Eigen::Vector2d q = Apply(tt, to[i]);
    const auto r = static_cast<Eigen::Index>(2 * i);
    a.row(r) << p.x(), p.y(), 1, 0, 0, 0, -q.x() * p.x(), -q.x() * p.y(), -q.x();
    a.row(r + 1) << 0, 0, 0, p.x(), p.y(), 1, -q.y() * p.x(), -q.y() * p.y(), -q.y();
  }
  Eigen::Matrix<double, 9, 9> ata = a.transpose() * a;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> eig(ata);
  if (eig.info() != Eigen::Success) return std::nullopt;
  // Smallest eigenvalue must be separated from the next: else degenerate.
  if (eig.eigenvalues()(1) < 1e-10 * eig.eigenvalues()(8)) return std::nullopt;
  const Eigen::Matrix<double, 9, 1> v = eig.eigenvectors().col(0);
  Eigen::Matrix3d hn;
  hn << v(0), v(1), v(2), v(3), v(4), v(5), v(6), v(7), v(8);
  Eigen::Matrix3d h = tt.inverse() * hn * tf;
  if (std::abs(h(2, 2)) < 1e-15) return std::nullopt;
  h /= h(2, 2);
  if (!h.allFinite()) return std::nullopt;
  return h;
}

std::optional<Eigen::Vector2d> ProjectedCircleCentre(const Eigen::Matrix3d& h, double radius) {
  const Eigen::Matrix3d c = Eigen::Vector3d(1.0, 1.0, -radius * radius).asDiagonal();
  const Eigen::Matrix3d hinv = h.inverse();
  const Eigen::Matrix3d ci = hinv.transpose() * c * hinv;
  const Eigen::Matrix2d m = ci.topLeftCorner<2, 2>();
  if (std::abs(m.determinant()) < 1e-300) return std::nullopt;
  const Eigen::Vector2d centre = -m.inverse() * ci.topRightCorner<2, 1>();
  if (!centre.allFinite()) return std::nullopt;
  return centre;
}

Eigen::Vector2d Ellipse::PointAt(double t) const {
  const Eigen::Vector2d e1(std::cos(angle), std::sin(angle));
  const Eigen::Vector2d e2(-e1.y(), e1.x());
  return centre + a * std::cos(t) * e1 + b * std::sin(t) * e2;
}

Eigen::Vector2d Ellipse::NormalAt(double t) const {
  const Eigen::Vector2d e1(std::cos(angle), std::sin(angle));
  const Eigen::Vector2d e2(-e1.y(), e1.x());
  return (b * std::cos(t) * e1 + a * std::sin(t) * e2).normalized();
}

Eigen::Vector2d Ellipse::Normalise(const Eigen::Vector2d& p) const {
  const Eigen::Vector2d d = p - centre;
  const double ca = std::cos(angle), sa = std::sin(angle);
  return {(ca * d.x() + sa * d.y()) / a, (-sa * d.x() + ca * d.y()) / b};
}

std::optional<Ellipse> FitEllipse(std::span<const Eigen::Vector2d> points) {
  if (points.size() < 6) return std::nullopt;
  const Eigen::Matrix3d t = NormalisingTransform(points);
  // A x² + B xy + C y² + D x + E y + F = 0 with A + C = 1: linear least
  // squares in (A, B, D, E, F). Adequate for points all round the ellipse.
  Eigen::Matrix<double, 5, 5> ata = Eigen::Matrix<double, 5, 5>::Zero();
  Eigen::Matrix<double, 5, 1> atb = Eigen::Matrix<double, 5, 1>::Zero();
  for (const auto& p0 : points) {
    const Eigen::Vector2d p = Apply(t, p0);
    const double x = p.x(), y = p.y();
    Eigen::Matrix<double, 5, 1> row;
    row << x * x - y * y, x * y, x, y, 1.0;
    ata.noalias() += row * row.transpose();
    atb += row * (-y * y);
  }
  const Eigen::Matrix<double, 5, 1> s = ata.ldlt().solve(atb);
  if (!s.allFinite()) return std::nullopt;
  Eigen::Matrix3d cn;
  const double a_ = s(0), b_ = s(1), c_ = 1.0 - s(0), d_ = s(2), e_ = s(3), f_ = s(4);
  cn << a_, b_ / 2, d_ / 2, b_ / 2, c_, e_ / 2, d_ / 2, e_ / 2, f_;
  // Back to pixel coordinates: C = Tᵀ Cn T.
  const Eigen::Matrix3d c = t.transpose() * cn * t;
  const Eigen::Matrix2d m = c.topLeftCorner<2, 2>();
  if (m.determinant() <= 0.0) return std::nullopt;
  Ellipse e;
  e.centre = -m.inverse() * c.topRightCorner<2, 1>();
  const double k = c(2, 2) + c.topRightCorner<2, 1>().dot(e.centre);  // value at centre
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(m);
  const Eigen::Vector2d lambda = eig.eigenvalues();
  const double a2 = -k / lambda(0), b2 = -k / lambda(1);
  if (!(a2 > 0.0) || !(b2 > 0.0)) return std::nullopt;
  // Larger axis first.
  e.a = std::sqrt(a2);
  e.b = std::sqrt(b2);
  const Eigen::Vector2d v = eig.eigenvectors().col(0);
  e.angle = std::atan2(v.y(), v.x());
  if (e.a < e.b) {
    std::swap(e.a, e.b);
    e.angle += M_PI / 2;
  }
  if (!e.centre.allFinite() || !std::isfinite(e.a) || !std::isfinite(e.b)) return std::nullopt;
  return e;
}

double Line2::Distance(const Eigen::Vector2d& p) const {
  const Eigen::Vector2d d = p - point;
  return std::abs(d.x() * direction.y() - d.y() * direction.x());
}

std::optional<Line2> FitLine(std::span<const Eigen::Vector2d> points) {
  if (points.size() < 2) return std::nullopt;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  for (const auto& p : points) mean += p;
  mean /= static_cast<double>(points.size());
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (const auto& p : points) cov += (p - mean) * (p - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
  if (!(eig.eigenvalues()(1) > 0.0)) return std::nullopt;
  Line2 line;
  line.point = mean;
  line.direction = eig.eigenvectors().col(1).normalized();
  return line;
}

std::optional<Eigen::Vector2d> Intersect(const Line2& l1, const Line2& l2) {
  const Eigen::Vector2d d1 = l1.direction, d2 = l2.direction;
  const double den = d1.x() * d2.y() - d1.y() * d2.x();
  if (std::abs(den) < 1e-6) return std::nullopt;
  const Eigen::Vector2d w = l2.point - l1.point;
  const double s = (w.x() * d2.y() - w.y() * d2.x()) / den;
  return Eigen::Vector2d(l1.point + s * d1);
}

}  // namespace rigcal::decode
