#include "calib/decode/resection.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "calib/decode/geometry.h"

namespace rigcal::decode {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::infinity();
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

double MedianResidual(const std::vector<Eigen::Vector3d>& world,
                      const std::vector<Eigen::Vector2d>& image, cv::Size size, double k) {
  const auto model = Resection::Fit(world, image, size, k);
  if (!model) return std::numeric_limits<double>::infinity();
  std::vector<double> residual;
  residual.reserve(world.size());
  for (size_t i = 0; i < world.size(); ++i) {
    const auto p = model->Project(world[i]);
    residual.push_back(p ? (*p - image[i]).norm() : std::numeric_limits<double>::infinity());
  }
  return Median(std::move(residual));
}

}  // namespace

std::optional<Resection> Resection::Fit(const std::vector<Eigen::Vector3d>& world,
                                        const std::vector<Eigen::Vector2d>& image, cv::Size size,
                                        double k) {
  const size_t n = world.size();
  if (n < 4 || image.size() != n) return std::nullopt;
  Resection r;
  r.centre_ = Eigen::Vector2d(0.5 * (size.width - 1), 0.5 * (size.height - 1));
  const double d2 = r.centre_.squaredNorm();
  if (!(d2 > 0.0)) return std::nullopt;
  r.inv_d2_ = 1.0 / d2;
  r.k_ = k;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& x : world) mean += x;
  mean /= static_cast<double>(n);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const auto& x : world) cov += (x - mean) * (x - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  r.mean_ = mean;
  r.basis_ = eig.eigenvectors();  // columns: smallest variance first
  const Eigen::Vector3d var = eig.eigenvalues();
  if (!(var(2) > 0.0)) return std::nullopt;
  r.scale_ = 1.0 / std::sqrt(var(2) / static_cast<double>(n));
  r.planar_ = n < 8 || var(0) < 1e-3 * var(2);
  std::vector<Eigen::Vector2d> undistorted;
  undistorted.reserve(n);
  for (const auto& p : image) undistorted.push_back(r.Undistort(p));
  if (r.planar_) {
    std::vector<Eigen::Vector2d> plane;
    for (const auto& x : world) plane.push_back(r.PlaneCoords(x).head<2>());
    const auto h = FitHomography(plane, undistorted);
    if (!h) return std::nullopt;
    r.h_ = *h;
  } else {
    // In image coordinates scaled to the half diagonal, for conditioning.
    const double s = std::sqrt(r.inv_d2_);
    Eigen::Matrix<double, 12, 12> ata = Eigen::Matrix<double, 12, 12>::Zero();
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector4d x = r.PlaneCoords(world[i]).homogeneous();
      const Eigen::Vector2d u = s * (undistorted[i] - r.centre_);
      Eigen::Matrix<double, 1, 12> row_x, row_y;
      row_x << x.transpose(), Eigen::RowVector4d::Zero(), -u.x() * x.transpose();
      row_y << Eigen::RowVector4d::Zero(), x.transpose(), -u.y() * x.transpose();
      ata.noalias() += row_x.transpose() * row_x + row_y.transpose() * row_y;
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 12, 12>> solver(ata);
    if (solver.info() != Eigen::Success) return std::nullopt;
    const Eigen::Matrix<double, 12, 1> v = solver.eigenvectors().col(0);
    for (int row = 0; row < 3; ++row) r.p_.row(row) = v.segment<4>(4 * row).transpose();
    // Back to pixels.
    Eigen::Matrix3d to_pixels;
    to_pixels << 1.0 / s, 0.0, r.centre_.x(), 0.0, 1.0 / s, r.centre_.y(), 0.0, 0.0, 1.0;
    r.p_ = to_pixels * r.p_;
    // Orient so the labelled points are in front (positive depth).
    double sign = 0.0;
    for (const auto& x : world) sign += (r.p_ * r.PlaneCoords(x).homogeneous())(2);
    if (sign < 0.0) r.p_ = -r.p_;
  }
  return r;
}

double Resection::EstimateRadial(const std::vector<Eigen::Vector3d>& world,
                                 const std::vector<Eigen::Vector2d>& image, cv::Size size) {
  // A coarse scan, then golden-section refinement about the best.
  constexpr double kLow = -0.3, kHigh = 0.5, kStep = 0.05;
  double best_k = 0.0, best = MedianResidual(world, image, size, 0.0);
  for (double k = kLow; k <= kHigh + 1e-9; k += kStep) {
    const double m = MedianResidual(world, image, size, k);
    if (m < best) best = m, best_k = k;
  }
  if (!std::isfinite(best)) return 0.0;
  double a = best_k - kStep, b = best_k + kStep;
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double c = b - g * (b - a), d = a + g * (b - a);
  double fc = MedianResidual(world, image, size, c), fd = MedianResidual(world, image, size, d);
  for (int i = 0; i < 10; ++i) {
    if (fc < fd) {
      b = d, d = c, fd = fc;
      c = b - g * (b - a);
      fc = MedianResidual(world, image, size, c);
    } else {
      a = c, c = d, fc = fd;
      d = a + g * (b - a);
      fd = MedianResidual(world, image, size, d);
    }
  }
  const double refined = 0.5 * (a + b);
  return MedianResidual(world, image, size, refined) <= best ? refined : best_k;
}

std::optional<Eigen::Vector3d> Resection::CameraCentre() const {
  if (planar_) return std::nullopt;
  // The null vector of P, in the normalised coordinates of PlaneCoords.
  Eigen::FullPivLU<Eigen::Matrix<double, 3, 4>> lu(p_);
  const Eigen::MatrixXd kernel = lu.kernel();
  if (kernel.cols() != 1 || std::abs(kernel(3, 0)) < 1e-12) return std::nullopt;
  const Eigen::Vector3d x = kernel.col(0).head<3>() / kernel(3, 0);
  const Eigen::Vector3d d = x.x() * basis_.col(2) + x.y() * basis_.col(1) + x.z() * basis_.col(0);
  return Eigen::Vector3d(mean_ + d / scale_);
}

Eigen::Vector3d Resection::PlaneCoords(const Eigen::Vector3d& world) const {
  const Eigen::Vector3d d = scale_ * (world - mean_);
  return {d.dot(basis_.col(2)), d.dot(basis_.col(1)), d.dot(basis_.col(0))};
}

Eigen::Vector2d Resection::Undistort(const Eigen::Vector2d& measured) const {
  const Eigen::Vector2d d = measured - centre_;
  return centre_ + d * (1.0 + k_ * d.squaredNorm() * inv_d2_);
}

Eigen::Vector2d Resection::Distort(const Eigen::Vector2d& undistorted) const {
  // Solve r (1 + k r²) = r_u for the measured radius r (Newton).
  const Eigen::Vector2d d = undistorted - centre_;
  const double ru = d.norm() * std::sqrt(inv_d2_);
  if (ru == 0.0 || k_ == 0.0) return undistorted;
  double r = ru;
  for (int i = 0; i < 8; ++i) {
    const double slope = 1.0 + 3.0 * k_ * r * r;
    if (!(slope > 0.1)) break;  // beyond where the model turns back
    r -= (r * (1.0 + k_ * r * r) - ru) / slope;
  }
  return centre_ + d * (r / ru);
}

std::optional<Eigen::Vector2d> Resection::Project(const Eigen::Vector3d& world) const {
  const Eigen::Vector3d x = PlaneCoords(world);
  Eigen::Vector3d q;
  if (planar_) {
    if (std::abs(x.z()) > 0.02) return std::nullopt;  // not on the resected plane
    q = h_ * Eigen::Vector3d(x.x(), x.y(), 1.0);
    if (!(q.z() > 0.0) && !(q.z() < 0.0)) return std::nullopt;
  } else {
    q = p_ * x.homogeneous();
    if (!(q.z() > 0.0)) return std::nullopt;
  }
  const Eigen::Vector2d p = Distort(q.hnormalized());
  if (!p.allFinite()) return std::nullopt;
  return p;
}

}  // namespace rigcal::decode
