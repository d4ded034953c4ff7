// SPDX-License-Identifier: Apache-2.0
#include "calib/decode/resection.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include <opencv2/calib3d.hpp>

#include "calib/decode/geometry.h"

namespace rigcal::decode {
namespace {

// How far from the plane of a plane model a point may lie, in the units of
// PlaneCoords (the points' spread).
constexpr double kOnPlane = 0.02;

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
                                        double k, bool physical) {
  const size_t n = world.size();
  if (n < 4 || image.size() != n) return std::nullopt;
  Resection r;
  r.centre_ = Eigen::Vector2d(0.5 * (size.width - 1), 0.5 * (size.height - 1));
  const double d2 = r.centre_.squaredNorm();
  if (!(d2 > 0.0)) return std::nullopt;
  r.inv_d2_ = 1.0 / d2;
  r.k_ = k;
  // The points' plane: the principal axes of all of them, then of those
  // near the plane found (a point or two on a second plane tilts it).
  std::vector<bool> use(n, true);
  const size_t rounds = 3;
  for (size_t round = 0; round < rounds; ++round) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    size_t used = 0;
    for (size_t i = 0; i < n; ++i) {
      if (use[i]) mean += world[i], ++used;
    }
    mean /= static_cast<double>(used);
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    for (size_t i = 0; i < n; ++i) {
      if (use[i]) cov += (world[i] - mean) * (world[i] - mean).transpose();
    }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
    const Eigen::Vector3d var = eig.eigenvalues();
    if (!(var(2) > 0.0)) return std::nullopt;
    r.mean_ = mean;
    r.basis_ = eig.eigenvectors();  // columns: smallest variance first
    r.scale_ = 1.0 / std::sqrt(var(2) / static_cast<double>(used));
    if (round + 1 == rounds) break;
    std::vector<double> offset;
    for (size_t i = 0; i < n; ++i) offset.push_back(std::abs(r.PlaneCoords(world[i]).z()));
    const double keep = std::max(kOnPlane, 3.0 * Median(offset));
    size_t kept = 0;
    for (size_t i = 0; i < n; ++i) kept += offset[i] <= keep;
    if (kept < 4 || kept == used) break;
    for (size_t i = 0; i < n; ++i) use[i] = offset[i] <= keep;
  }
  // A projection that spans space needs at least three points off the plane
  // (the plane gives 8 of its 11 parameters) and eight in all.
  size_t off = 0;
  for (const auto& x : world) off += std::abs(r.PlaneCoords(x).z()) > kOnPlane;
  r.planar_ = n < 8 || off < 3;
  std::vector<Eigen::Vector2d> undistorted;
  undistorted.reserve(n);
  for (const auto& p : image) undistorted.push_back(r.Undistort(p));
  if (r.planar_) {
    // The homography from the points on the plane.
    std::vector<Eigen::Vector2d> plane, on_image;
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d x = r.PlaneCoords(world[i]);
      if (std::abs(x.z()) > kOnPlane) continue;
      plane.push_back(x.head<2>());
      on_image.push_back(undistorted[i]);
    }
    if (plane.size() < 4) {
      if (!physical) return std::nullopt;
      r.planar_ = false;
      if (r.RefinePhysical(world, undistorted)) return r;
      return std::nullopt;
    }
    const auto h = FitHomography(plane, on_image);
    if (!h) return std::nullopt;
    r.h_ = *h;
    // Points off the plane (too few, or too close to it, for the DLT) are
    // still placed by a physical camera, and so, with every point on the
    // plane, is the rest of the field: a plane seen in perspective fixes the
    // focal length and the pose (PredictionSigma says how well).
    if (physical) {
      Resection refined = r;
      refined.planar_ = false;
      if (refined.RefinePhysical(world, undistorted)) return refined;
    }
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
    if (physical) {
      Resection refined = r;
      if (refined.RefinePhysical(world, undistorted)) return refined;
    }
  }
  return r;
}

bool Resection::RefinePhysical(const std::vector<Eigen::Vector3d>& world,
                               const std::vector<Eigen::Vector2d>& undistorted) {
  // PlaneCoords x = s B^T (X - mean) with B = [b2 b1 b0]: X = T x.
  Eigen::Matrix3d b;
  b << basis_.col(2), basis_.col(1), basis_.col(0);
  Eigen::Matrix4d t_from = Eigen::Matrix4d::Identity();
  t_from.topLeftCorner<3, 3>() = b / scale_;
  t_from.topRightCorner<3, 1>() = mean_;
  // Initial cameras: the DLT's, decomposed (poor when the points are
  // nearly coplanar), and a PnP solution for each of a few focal lengths.
  struct Camera {
    Eigen::Matrix3d r;
    Eigen::Vector3d t;
    double f;
  };
  std::vector<Camera> starts;
  {
    // World-frame projection P = p_ T^-1, then P = K [R | t] by RQ of its
    // left block (QR of the row- and column-reversed transpose).
    const Eigen::Matrix<double, 3, 4> p = p_ * t_from.inverse();
    Eigen::Matrix3d flip = Eigen::Matrix3d::Zero();
    flip(0, 2) = flip(1, 1) = flip(2, 0) = 1.0;
    const Eigen::Matrix3d m = p.leftCols<3>();
    Eigen::HouseholderQR<Eigen::Matrix3d> qr((flip * m).transpose());
    const Eigen::Matrix3d q = qr.householderQ();
    const Eigen::Matrix3d upper = qr.matrixQR().triangularView<Eigen::Upper>();
    Eigen::Matrix3d kk = flip * upper.transpose() * flip;
    Eigen::Matrix3d rot = flip * q.transpose();
    for (int i = 0; i < 3; ++i) {  // positive diagonal of K
      if (kk(i, i) < 0.0) {
        kk.col(i) = -kk.col(i);
        rot.row(i) = -rot.row(i);
      }
    }
    const double f0 = std::abs(kk(2, 2)) > 0.0 ? 0.5 * (kk(0, 0) + kk(1, 1)) / kk(2, 2) : 0.0;
    if (!p_.isZero() && f0 > 0.0 && rot.determinant() > 0.0)
      starts.push_back({rot, kk.inverse() * p.col(3), f0});
  }
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> pixels;
  for (size_t i = 0; i < world.size(); ++i) {
    object.emplace_back(world[i].x(), world[i].y(), world[i].z());
    pixels.emplace_back(undistorted[i].x(), undistorted[i].y());
  }
  const double half_width = centre_.x() + 0.5;
  for (const double hfov_deg : {40.0, 60.0, 80.0, 100.0, 120.0}) {
    const double fs = half_width / std::tan(0.5 * hfov_deg * M_PI / 180.0);
    const cv::Matx33d k(fs, 0.0, centre_.x(), 0.0, fs, centre_.y(), 0.0, 0.0, 1.0);
    cv::Vec3d rvec, tvec;
    try {
      if (!cv::solvePnP(object, pixels, k, cv::noArray(), rvec, tvec, false, cv::SOLVEPNP_SQPNP)) {
        continue;
      }
    } catch (const cv::Exception&) {
      continue;
    }
    cv::Matx33d rm;
    cv::Rodrigues(rvec, rm);
    Eigen::Matrix3d r;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) r(i, j) = rm(i, j);
    }
    starts.push_back({r, Eigen::Vector3d(tvec[0], tvec[1], tvec[2]), fs});
  }
  const size_t n = world.size();
  constexpr double kHuber = 2.0;  // px
  auto residuals = [&](const Camera& c, Eigen::VectorXd* out) {
    out->resize(static_cast<Eigen::Index>(2 * n));
    for (size_t i = 0; i < n; ++i) {
      const Eigen::Vector3d x = c.r * world[i] + c.t;
      // A point behind the camera (a wrong label) gets a large constant
      // residual, which the Huber weight makes harmless.
      out->segment<2>(static_cast<Eigen::Index>(2 * i)) =
          x.z() > 1e-9 * c.t.norm()
              ? Eigen::Vector2d(centre_ + c.f * x.head<2>() / x.z() - undistorted[i])
              : Eigen::Vector2d(1e4, 1e4);
    }
    return out->allFinite();
  };
  auto huber_cost = [&](const Eigen::VectorXd& e) {
    double cost = 0.0;
    for (size_t i = 0; i < n; ++i) {
      const double ri = e.segment<2>(static_cast<Eigen::Index>(2 * i)).norm();
      cost += ri <= kHuber ? ri * ri : 2.0 * kHuber * ri - kHuber * kHuber;
    }
    return cost;
  };
  // Parameters: rotation increment (3), translation (3), log focal length.
  auto apply = [](const Camera& c, const Eigen::Matrix<double, 7, 1>& d) {
    const double angle = d.head<3>().norm();
    const Eigen::Matrix3d inc =
        angle > 0.0 ? Eigen::AngleAxisd(angle, d.head<3>() / angle).toRotationMatrix()
                    : Eigen::Matrix3d::Identity();
    return Camera{inc * c.r, c.t + d.segment<3>(3), c.f * std::exp(d(6))};
  };
  // Levenberg-Marquardt on the Huber cost (iteratively reweighted).
  auto refine = [&](Camera* c) {
    Eigen::VectorXd e;
    if (!residuals(*c, &e)) return std::numeric_limits<double>::infinity();
    double cost = huber_cost(e);
    double lambda = 1e-3;
    const double t_scale = std::max(1.0, c->t.norm());
    bool converged = false;
    for (int iter = 0; iter < 15 && !converged; ++iter) {
      Eigen::VectorXd w(static_cast<Eigen::Index>(2 * n));
      for (size_t i = 0; i < n; ++i) {
        const double ri = e.segment<2>(static_cast<Eigen::Index>(2 * i)).norm();
        w.segment<2>(static_cast<Eigen::Index>(2 * i))
            .setConstant(ri <= kHuber ? 1.0 : kHuber / ri);
      }
      Eigen::MatrixXd jac(static_cast<Eigen::Index>(2 * n), 7);
      for (int k = 0; k < 7; ++k) {
        Eigen::Matrix<double, 7, 1> d = Eigen::Matrix<double, 7, 1>::Zero();
        const double h = k >= 3 && k < 6 ? 1e-6 * t_scale : 1e-6;
        d(k) = h;
        Eigen::VectorXd ep;
        if (!residuals(apply(*c, d), &ep)) return std::numeric_limits<double>::infinity();
        jac.col(k) = (ep - e) / h;
      }
      const Eigen::MatrixXd wj = w.asDiagonal() * jac;
      const Eigen::Matrix<double, 7, 7> jtj = jac.transpose() * wj;
      const Eigen::Matrix<double, 7, 1> jte = -(wj.transpose() * e);
      bool improved = false;
      for (int attempt = 0; attempt < 8 && !improved; ++attempt) {
        Eigen::Matrix<double, 7, 7> a = jtj;
        a.diagonal() *= 1.0 + lambda;
        const Eigen::Matrix<double, 7, 1> d = a.ldlt().solve(jte);
        if (!d.allFinite()) break;
        const Camera next = apply(*c, d);
        Eigen::VectorXd en;
        if (residuals(next, &en)) {
          const double next_cost = huber_cost(en);
          if (next_cost < cost) {
            converged = cost - next_cost < 1e-9 * cost;
            *c = next, e = en, cost = next_cost;
            lambda = std::max(1e-7, 0.3 * lambda);
            improved = true;
            break;
          }
        }
        lambda *= 10.0;
      }
      if (!improved) break;
    }
    return cost;
  };
  // The two best starts by their initial cost are refined; the better wins.
  std::vector<std::pair<double, size_t>> ranked;
  for (size_t s = 0; s < starts.size(); ++s) {
    Eigen::VectorXd e;
    if (starts[s].f > 0.0 && residuals(starts[s], &e)) ranked.push_back({huber_cost(e), s});
  }
  std::sort(ranked.begin(), ranked.end());
  double best_cost = std::numeric_limits<double>::infinity();
  Camera best{};
  for (size_t k = 0; k < std::min<size_t>(2, ranked.size()); ++k) {
    Camera c = starts[ranked[k].second];
    const double cost = refine(&c);
    if (cost < best_cost && c.f > 0.0 && std::isfinite(c.f)) best_cost = cost, best = c;
  }
  if (!std::isfinite(best_cost)) return false;
  // The parameters' covariance from the Huber-weighted normal equations:
  // points the fit treats as outliers do not determine it.
  {
    Eigen::VectorXd e;
    if (!residuals(best, &e)) return false;
    const double t_scale = std::max(1.0, best.t.norm());
    Eigen::Matrix<double, 7, 7> jtj = Eigen::Matrix<double, 7, 7>::Zero();
    double weighted = 0.0, weights = 0.0;
    std::vector<Eigen::Matrix<double, 2, 7>> jac(n);
    for (int k = 0; k < 7; ++k) {
      Eigen::Matrix<double, 7, 1> d = Eigen::Matrix<double, 7, 1>::Zero();
      const double h = k >= 3 && k < 6 ? 1e-6 * t_scale : 1e-6;
      d(k) = h;
      Eigen::VectorXd ep;
      if (!residuals(apply(best, d), &ep)) return false;
      for (size_t i = 0; i < n; ++i) {
        jac[i].col(k) = (ep.segment<2>(static_cast<Eigen::Index>(2 * i)) -
                         e.segment<2>(static_cast<Eigen::Index>(2 * i))) /
                        h;
      }
    }
    for (size_t i = 0; i < n; ++i) {
      const double ri = e.segment<2>(static_cast<Eigen::Index>(2 * i)).norm();
      const double wi = ri <= kHuber ? 1.0 : kHuber / ri;
      jtj += wi * jac[i].transpose() * jac[i];
      weighted += wi * ri * ri;
      weights += wi;
    }
    const double dof = std::max(1.0, 2.0 * weights - 7.0);
    const double sigma0_sq = std::max(0.25, weighted / dof);  // at least 0.5 px
    Eigen::FullPivLU<Eigen::Matrix<double, 7, 7>> lu(jtj);
    if (!lu.isInvertible()) return false;
    cov_ = sigma0_sq * lu.inverse();
    cam_r_ = best.r;
    cam_t_ = best.t;
    cam_f_ = best.f;
  }
  const Eigen::Matrix3d r = best.r;
  const Eigen::Vector3d t = best.t;
  const double f = best.f;
  Eigen::Matrix3d k_mat;
  k_mat << f, 0.0, centre_.x(), 0.0, f, centre_.y(), 0.0, 0.0, 1.0;
  Eigen::Matrix<double, 3, 4> world_p;
  world_p << k_mat * r, k_mat * t;
  p_ = world_p * t_from;
  physical_ = true;
  return true;
}

double Resection::PredictionSigma(const Eigen::Vector3d& world) const {
  if (!physical_) return 0.0;
  auto project = [&](const Eigen::Matrix3d& r, const Eigen::Vector3d& t, double f) {
    const Eigen::Vector3d x = r * world + t;
    return Eigen::Vector2d(f * x.head<2>() / x.z());
  };
  const Eigen::Vector2d p0 = project(cam_r_, cam_t_, cam_f_);
  const double t_scale = std::max(1.0, cam_t_.norm());
  Eigen::Matrix<double, 2, 7> jac;
  for (int k = 0; k < 7; ++k) {
    Eigen::Matrix<double, 7, 1> d = Eigen::Matrix<double, 7, 1>::Zero();
    const double h = k >= 3 && k < 6 ? 1e-6 * t_scale : 1e-6;
    d(k) = h;
    const double angle = d.head<3>().norm();
    const Eigen::Matrix3d inc =
        angle > 0.0 ? Eigen::AngleAxisd(angle, d.head<3>() / angle).toRotationMatrix()
                    : Eigen::Matrix3d::Identity();
    jac.col(k) =
        (project(inc * cam_r_, cam_t_ + d.segment<3>(3), cam_f_ * std::exp(d(6))) - p0) / h;
  }
  const double var = (jac * cov_ * jac.transpose()).trace();
  return var > 0.0 && std::isfinite(var) ? std::sqrt(var) : std::numeric_limits<double>::infinity();
}

double Resection::EstimateRadial(const std::vector<Eigen::Vector3d>& world,
                                 const std::vector<Eigen::Vector2d>& image, cv::Size size,
                                 std::optional<double> about) {
  // A coarse scan, then golden-section refinement about the best. From an
  // estimate on a subset (the labels of the round before) the coarse scan
  // is skipped: more labels move the estimate by far less than a step.
  constexpr double kLow = -0.3, kHigh = 0.5, kStep = 0.05;
  double best_k = about.value_or(0.0), best = MedianResidual(world, image, size, best_k);
  for (double k = kLow; !about && k <= kHigh + 1e-9; k += kStep) {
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
    if (std::abs(x.z()) > kOnPlane) return std::nullopt;  // not on the resected plane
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
