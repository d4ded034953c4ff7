// SPDX-License-Identifier: Apache-2.0
#pragma once
// Cost functors of the adjustment (docs/camera-model.md, paper eq. 1).
//
// The residual of an image point is its lens model's (lens_models.h): for the
// Fraser models the collinearity equation in corrected coordinates, as the
// paper writes it, the measured point corrected by the distortion evaluated
// at the measured point minus the projection of the object point,
//   r = ((x̄ - Δx) - (-f X_cam/Z_cam), (ȳ - Δy) - (-f Y_cam/Z_cam)) / s,
// divided by the pixel pitch s so it reads in pixels; for the other models
// measured minus projected pixel. Either is multiplied by the observation's
// square-root weight.
//
// Each cost is a template on the lens model (LensResidual<Lens>); the names
// without a suffix are the default model's, fraser, whose fixed-point costs
// have their derivatives in closed form.
//
// Parameter blocks:
//   interior: the model's parameters in its order (9 for fraser);
//   pose:     6 doubles, world_from_cam angle-axis (3, radians) then the
//             projection centre Xs (3, mm) - an exterior orientation, or a
//             master_from_cam relative orientation (R_i, T_i);
//   point:    3 doubles, the object point (mm): a block only where it is
//             estimated (weighted control points, check point intersection);
//             fixed points live in the functor (the FixedPoint costs).

#include <ceres/autodiff_cost_function.h>
#include <ceres/evaluation_callback.h>
#include <ceres/jet.h>
#include <ceres/rotation.h>
#include <ceres/sized_cost_function.h>

#include <Eigen/Core>
#include <array>
#include <map>
#include <optional>

#include "calib/model/camera_model.h"
#include "calib/model/lens_models.h"
#include "calib/model/rig.h"
#include "calib/model/rotation.h"

namespace rigcal {

inline constexpr int kPoseSize = 6;

template <typename T>
Rigid3T<T> RigidFromPose(const T* pose) {
  return {RotationFromAngleAxis(pose), Eigen::Map<const Eigen::Matrix<T, 3, 1>>(pose + 3)};
}

inline void PoseFromRigid(const Rigid3d& rigid, double* pose) {
  const Eigen::Vector3d aa = AngleAxisFromRotation(rigid.rotation);
  for (int k = 0; k < 3; ++k) {
    pose[k] = aa(k);
    pose[3 + k] = rigid.translation(k);
  }
}

// A point in the frame of a pose block: for world_from_cam, the camera-frame
// point p_cam = R^T (x - Xs); for master_from_cam, the slave-frame point
// from a master-frame one. R^T is the rotation by the negated angle-axis,
// which costs less than building R in Jets.
template <typename T>
Eigen::Matrix<T, 3, 1> PointInPoseFrame(const T* pose, const Eigen::Matrix<T, 3, 1>& x) {
  const T inverse[3] = {-pose[0], -pose[1], -pose[2]};
  const T d[3] = {x[0] - pose[3], x[1] - pose[4], x[2] - pose[5]};
  Eigen::Matrix<T, 3, 1> p;
  ceres::AngleAxisRotatePoint(inverse, d, p.data());
  return p;
}

// The weighted residual of one image point, in pixels, from the object point
// in camera coordinates: `observed` in the model's measured coordinates
// (MeasuredFromPixel), `scale` the square-root weight times
// PixelsPerMeasuredUnit.
template <typename Lens>
struct LensResidual {
  Eigen::Vector2d observed;
  double scale = 1.0;

  template <typename T>
  bool operator()(const T* interior, const Eigen::Matrix<T, 3, 1>& p_cam, T* residual) const {
    if (!Lens::Residual(interior, observed, p_cam, residual)) return false;
    residual[0] *= scale;
    residual[1] *= scale;
    return true;
  }

  // The same from a world_from_cam transform (reports, evaluation).
  bool operator()(const double* interior, const Rigid3d& world_from_cam,
                  const Eigen::Vector3d& x_world, double* residual) const {
    const Eigen::Vector3d p_cam =
        world_from_cam.rotation.transpose() * (x_world - world_from_cam.translation);
    return (*this)(interior, p_cam, residual);
  }
};

using CollinearityResidual = LensResidual<FraserLens>;

// An image point of a camera whose own exterior orientation is a block:
// method A, and the master in method B. Blocks: interior, pose, point (a
// weighted control point or an intersected check point).
template <typename Lens>
struct ShotCostT {
  LensResidual<Lens> residual;

  template <typename T>
  bool operator()(const T* interior, const T* world_from_cam, const T* point, T* r) const {
    return residual(
        interior,
        PointInPoseFrame(world_from_cam, Eigen::Map<const Eigen::Matrix<T, 3, 1>>(point).eval()),
        r);
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed_mm, double scale) {
    return new ceres::AutoDiffCostFunction<ShotCostT, 2, Lens::kNumParams, kPoseSize, 3>(
        new ShotCostT{{observed_mm, scale}});
  }
};
using ShotCost = ShotCostT<FraserLens>;

// ShotCost of a point held fixed: the point is kept in the functor, so no
// derivatives are taken with respect to it. Blocks: interior, pose.
template <typename Lens>
struct FixedPointShotCostT {
  LensResidual<Lens> residual;
  Eigen::Vector3d point;

  template <typename T>
  bool operator()(const T* interior, const T* world_from_cam, T* r) const {
    return residual(interior, PointInPoseFrame(world_from_cam, point.cast<T>().eval()), r);
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed_mm, double scale,
                                     const Eigen::Vector3d& point) {
    return new ceres::AutoDiffCostFunction<FixedPointShotCostT, 2, Lens::kNumParams, kPoseSize>(
        new FixedPointShotCostT{{observed_mm, scale}, point});
  }
};
using FixedPointShotCost = FixedPointShotCostT<FraserLens>;

// An image point of a slave in method B (eq. 3): its exterior orientation is
// world_from_master_k * master_from_cam_i. Blocks: interior, master pose of
// the epoch, relative orientation of the slave, point.
template <typename Lens>
struct SlaveCostT {
  LensResidual<Lens> residual;

  template <typename T>
  bool operator()(const T* interior, const T* world_from_master, const T* master_from_cam,
                  const T* point, T* r) const {
    const Eigen::Matrix<T, 3, 1> p_master =
        PointInPoseFrame(world_from_master, Eigen::Map<const Eigen::Matrix<T, 3, 1>>(point).eval());
    return residual(interior, PointInPoseFrame(master_from_cam, p_master), r);
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed_mm, double scale) {
    return new ceres::AutoDiffCostFunction<SlaveCostT, 2, Lens::kNumParams, kPoseSize, kPoseSize,
                                           3>(new SlaveCostT{{observed_mm, scale}});
  }
};
using SlaveCost = SlaveCostT<FraserLens>;

// SlaveCost of a point held fixed. Blocks: interior, master pose, relative
// orientation.
template <typename Lens>
struct FixedPointSlaveCostT {
  LensResidual<Lens> residual;
  Eigen::Vector3d point;

  template <typename T>
  bool operator()(const T* interior, const T* world_from_master, const T* master_from_cam,
                  T* r) const {
    const Eigen::Matrix<T, 3, 1> p_master =
        PointInPoseFrame(world_from_master, point.cast<T>().eval());
    return residual(interior, PointInPoseFrame(master_from_cam, p_master), r);
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& observed_mm, double scale,
                                     const Eigen::Vector3d& point) {
    return new ceres::AutoDiffCostFunction<FixedPointSlaveCostT, 2, Lens::kNumParams, kPoseSize,
                                           kPoseSize>(
        new FixedPointSlaveCostT{{observed_mm, scale}, point});
  }
};
using FixedPointSlaveCost = FixedPointSlaveCostT<FraserLens>;

// The fixed-point costs with their Jacobians by the chain rule through the
// frames of the point: the pose transforms differentiated automatically in
// their own few dual components (6 and 9), the collinearity residual in
// closed form, instead of all 15 or 21 parameters at once. The residuals and
// Jacobians of FixedPointShotCost and FixedPointSlaveCost under
// AutoDiffCostFunction to rounding, in a fraction of the time: the
// Jacobians are most of the adjustment's time.
namespace chain_rule {

// Columns offset .. offset + N - 1 of the dual parts of a point of Jets.
template <int N, int M>
Eigen::Matrix<double, 3, N> Derivatives(const Eigen::Matrix<ceres::Jet<double, M>, 3, 1>& p,
                                        int offset) {
  Eigen::Matrix<double, 3, N> d;
  for (int i = 0; i < 3; ++i) d.row(i) = p(i).v.template segment<N>(offset).transpose();
  return d;
}

template <int M>
Eigen::Vector3d Values(const Eigen::Matrix<ceres::Jet<double, M>, 3, 1>& p) {
  return {p(0).a, p(1).a, p(2).a};
}

// The residual at the camera-frame point p_cam, its Jacobian with respect
// to the interior (2 x N row-major, N the model's parameters; when null, the
// interior is not differentiated) and to p_cam. For any model by automatic
// differentiation in N + 3 dual components.
template <typename Lens>
bool Residual(const LensResidual<Lens>& residual, const double* interior,
              const Eigen::Vector3d& p_cam, double* r, double* interior_jacobian,
              Eigen::Matrix<double, 2, 3>* dr_dp) {
  constexpr int N = Lens::kNumParams;
  using J = ceres::Jet<double, N + 3>;
  J q[N];
  for (int k = 0; k < N; ++k) q[k] = interior_jacobian ? J(interior[k], k) : J(interior[k]);
  Eigen::Matrix<J, 3, 1> p;
  for (int i = 0; i < 3; ++i) p(i) = J(p_cam(i), N + i);
  J rj[2];
  if (!residual(q, p, rj)) return false;
  for (int i = 0; i < 2; ++i) {
    r[i] = rj[i].a;
    for (int k = 0; k < 3; ++k) (*dr_dp)(i, k) = rj[i].v[N + k];
    if (interior_jacobian) {
      for (int k = 0; k < N; ++k) interior_jacobian[i * N + k] = rj[i].v[k];
    }
  }
  return true;
}

// The same for fraser, in closed form (the distortion's polynomial, the
// projection's quotient; cost_test holds them to automatic
// differentiation's).
inline bool Residual(const CollinearityResidual& residual, const double* interior,
                     const Eigen::Vector3d& p_cam, double* r, double* interior_jacobian,
                     Eigen::Matrix<double, 2, 3>* dr_dp) {
  if (!residual(interior, p_cam, r)) return false;
  const double s = residual.scale;
  const double f = interior[kF];
  const double iz = 1.0 / p_cam.z();
  const double u = p_cam.x() * iz, v = p_cam.y() * iz;  // proj = -f (u, v)
  *dr_dp << s * f * iz, 0.0, -s * f * u * iz, 0.0, s * f * iz, -s * f * v * iz;
  if (!interior_jacobian) return true;
  // obs = (x̄ - Δx, ȳ - Δy) with x̄ = x - x0, ȳ = y - y0.
  const double xb = residual.observed.x() - interior[kX0];
  const double yb = residual.observed.y() - interior[kY0];
  double jd[4];
  DistortionJacobian(interior, xb, yb, jd);
  const double r2 = xb * xb + yb * yb;
  double* jx = interior_jacobian;
  double* jy = interior_jacobian + FraserLens::kNumParams;
  jx[kX0] = s * (jd[0] - 1.0);
  jy[kX0] = s * jd[2];
  jx[kY0] = s * jd[1];
  jy[kY0] = s * (jd[3] - 1.0);
  jx[kF] = s * u;
  jy[kF] = s * v;
  jx[kK1] = -s * xb * r2;
  jy[kK1] = -s * yb * r2;
  jx[kK2] = -s * xb * r2 * r2;
  jy[kK2] = -s * yb * r2 * r2;
  jx[kP1] = -s * (r2 + 2.0 * xb * xb);
  jy[kP1] = -s * 2.0 * xb * yb;
  jx[kP2] = -s * 2.0 * xb * yb;
  jy[kP2] = -s * (r2 + 2.0 * yb * yb);
  jx[kB1] = -s * xb;
  jy[kB1] = 0.0;
  jx[kB2] = -s * yb;
  jy[kB2] = 0.0;
  return true;
}

// The point in the frame of `pose` with its derivatives with respect to the
// pose (dual components 0-5).
template <typename Point>
Eigen::Matrix<ceres::Jet<double, kPoseSize>, 3, 1> InPoseFrame(const double* pose, const Point& x) {
  using J = ceres::Jet<double, kPoseSize>;
  J p[kPoseSize];
  for (int k = 0; k < kPoseSize; ++k) p[k] = J(pose[k], k);
  return PointInPoseFrame(p, x.template cast<J>().eval());
}

}  // namespace chain_rule

// FixedPointShotCost. Blocks: interior, pose.
template <typename Lens>
class FixedPointShotChainCostT final
    : public ceres::SizedCostFunction<2, Lens::kNumParams, kPoseSize> {
 public:
  FixedPointShotChainCostT(const Eigen::Vector2d& observed_mm, double scale,
                           const Eigen::Vector3d& point)
      : cost_{{observed_mm, scale}, point} {}

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    if (!jacobians) return cost_(parameters[0], parameters[1], residuals);
    const auto p_cam = chain_rule::InPoseFrame(parameters[1], cost_.point);
    Eigen::Matrix<double, 2, 3> dr_dp;
    if (!chain_rule::Residual(cost_.residual, parameters[0], chain_rule::Values(p_cam), residuals,
                              jacobians[0], &dr_dp)) {
      return false;
    }
    if (jacobians[1]) {
      Eigen::Map<Eigen::Matrix<double, 2, kPoseSize, Eigen::RowMajor>> jacobian(jacobians[1]);
      jacobian = dr_dp * chain_rule::Derivatives<kPoseSize>(p_cam, 0);
    }
    return true;
  }

 private:
  FixedPointShotCostT<Lens> cost_;
};
using FixedPointShotChainCost = FixedPointShotChainCostT<FraserLens>;

// FixedPointSlaveCost. Blocks: interior, master pose, relative orientation.
template <typename Lens>
class FixedPointSlaveChainCostT final
    : public ceres::SizedCostFunction<2, Lens::kNumParams, kPoseSize, kPoseSize> {
 public:
  FixedPointSlaveChainCostT(const Eigen::Vector2d& observed_mm, double scale,
                            const Eigen::Vector3d& point)
      : cost_{{observed_mm, scale}, point} {}

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    if (!jacobians) return cost_(parameters[0], parameters[1], parameters[2], residuals);
    // p_master(master pose), then p_slave(relative orientation, p_master).
    const auto p_master = chain_rule::InPoseFrame(parameters[1], cost_.point);
    using J = ceres::Jet<double, kPoseSize + 3>;
    J relative[kPoseSize];
    for (int k = 0; k < kPoseSize; ++k) relative[k] = J(parameters[2][k], k);
    Eigen::Matrix<J, 3, 1> in_master;
    for (int i = 0; i < 3; ++i) in_master(i) = J(p_master(i).a, kPoseSize + i);
    const Eigen::Matrix<J, 3, 1> p_slave = PointInPoseFrame(relative, in_master);
    Eigen::Matrix<double, 2, 3> dr_dp;
    if (!chain_rule::Residual(cost_.residual, parameters[0], chain_rule::Values(p_slave), residuals,
                              jacobians[0], &dr_dp)) {
      return false;
    }
    if (jacobians[2]) {
      Eigen::Map<Eigen::Matrix<double, 2, kPoseSize, Eigen::RowMajor>> jacobian(jacobians[2]);
      jacobian = dr_dp * chain_rule::Derivatives<kPoseSize>(p_slave, 0);
    }
    if (jacobians[1]) {
      Eigen::Map<Eigen::Matrix<double, 2, kPoseSize, Eigen::RowMajor>> jacobian(jacobians[1]);
      jacobian = (dr_dp * chain_rule::Derivatives<3>(p_slave, kPoseSize)) *
                 chain_rule::Derivatives<kPoseSize>(p_master, 0);
    }
    return true;
  }

 private:
  FixedPointSlaveCostT<Lens> cost_;
};
using FixedPointSlaveChainCost = FixedPointSlaveChainCostT<FraserLens>;

// A pose block's rotation with its derivatives, computed once per
// evaluation point for all the residuals that share the pose (PoseFrames
// below, a Ceres EvaluationCallback, keeps them current): the point x in
// the pose's frame is p = M (x - t) with M = R(aa)ᵀ = R(-aa), so
// dp/dt = -M and dp/daa_k = (dM/daa_k) (x - t).
class PoseFrame {
 public:
  explicit PoseFrame(const double* pose) : pose_(pose) { Update(); }

  void Update() {
    using J = ceres::Jet<double, 3>;
    J negated[3];
    for (int k = 0; k < 3; ++k) {
      negated[k] = -J(pose_[k], k);
      values_[static_cast<size_t>(k)] = pose_[k];
      values_[static_cast<size_t>(k) + 3] = pose_[k + 3];
      t_(k) = pose_[k + 3];
    }
    J r[9];
    ceres::AngleAxisToRotationMatrix(negated, ceres::ColumnMajorAdapter3x3(r));
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        const J& e = r[i + 3 * j];
        m_(i, j) = e.a;
        for (int k = 0; k < 3; ++k) dm_[static_cast<size_t>(k)](i, j) = e.v[k];
      }
    }
  }

  // Whether it was computed from these pose values.
  bool Holds(const double* pose) const {
    for (int k = 0; k < kPoseSize; ++k) {
      if (values_[static_cast<size_t>(k)] != pose[k]) return false;
    }
    return true;
  }

  const Eigen::Matrix3d& m() const { return m_; }
  Eigen::Vector3d Apply(const Eigen::Vector3d& x) const { return m_ * (x - t_); }
  // d(Apply(x))/d(pose): angle-axis, then translation.
  Eigen::Matrix<double, 3, kPoseSize> Derivatives(const Eigen::Vector3d& x) const {
    const Eigen::Vector3d d = x - t_;
    Eigen::Matrix<double, 3, kPoseSize> j;
    for (int k = 0; k < 3; ++k) j.col(k) = dm_[static_cast<size_t>(k)] * d;
    j.rightCols<3>() = -m_;
    return j;
  }

 private:
  const double* pose_;
  std::array<double, kPoseSize> values_{};
  Eigen::Vector3d t_;
  Eigen::Matrix3d m_;
  std::array<Eigen::Matrix3d, 3> dm_;
};

// The frames of a problem's pose blocks, brought to every new evaluation
// point before Ceres evaluates the residuals (Problem::Options::
// evaluation_callback; the problem does not own it).
class PoseFrames final : public ceres::EvaluationCallback {
 public:
  // The frame of a pose block, made on first use; the address stays.
  const PoseFrame* Of(const double* pose) { return &frames_.try_emplace(pose, pose).first->second; }
  void UpdateAll() {
    for (auto& [pose, frame] : frames_) frame.Update();
  }
  void PrepareForEvaluation(bool /*evaluate_jacobians*/, bool new_evaluation_point) override {
    if (new_evaluation_point) UpdateAll();
  }

 private:
  std::map<const double*, PoseFrame> frames_;
};

// FixedPointShotCost and FixedPointSlaveCost with the poses' rotations from
// their PoseFrames: the residual's chain rule only (chain_rule::Residual)
// and a few 3 x 3 products per image point. Where a frame does not hold the
// pose values Ceres evaluates at (evaluated outside the callback's care), it
// is made on the spot.
template <typename Lens>
class FixedPointShotFrameCostT final
    : public ceres::SizedCostFunction<2, Lens::kNumParams, kPoseSize> {
 public:
  FixedPointShotFrameCostT(const Eigen::Vector2d& observed_mm, double scale,
                           const Eigen::Vector3d& point, const PoseFrame* frame)
      : residual_{observed_mm, scale}, point_(point), frame_(frame) {}

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const std::optional<PoseFrame> local =
        frame_->Holds(parameters[1]) ? std::nullopt : std::optional<PoseFrame>(parameters[1]);
    const PoseFrame& frame = local ? *local : *frame_;
    const Eigen::Vector3d p_cam = frame.Apply(point_);
    if (!jacobians) return residual_(parameters[0], p_cam, residuals);
    Eigen::Matrix<double, 2, 3> dr_dp;
    if (!chain_rule::Residual(residual_, parameters[0], p_cam, residuals, jacobians[0], &dr_dp))
      return false;
    if (jacobians[1]) {
      Eigen::Map<Eigen::Matrix<double, 2, kPoseSize, Eigen::RowMajor>> jacobian(jacobians[1]);
      jacobian = dr_dp * frame.Derivatives(point_);
    }
    return true;
  }

 private:
  LensResidual<Lens> residual_;
  Eigen::Vector3d point_;
  const PoseFrame* frame_;
};
using FixedPointShotFrameCost = FixedPointShotFrameCostT<FraserLens>;

template <typename Lens>
class FixedPointSlaveFrameCostT final
    : public ceres::SizedCostFunction<2, Lens::kNumParams, kPoseSize, kPoseSize> {
 public:
  FixedPointSlaveFrameCostT(const Eigen::Vector2d& observed_mm, double scale,
                            const Eigen::Vector3d& point, const PoseFrame* master,
                            const PoseFrame* relative)
      : residual_{observed_mm, scale}, point_(point), master_(master), relative_(relative) {}

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const std::optional<PoseFrame> local_master =
        master_->Holds(parameters[1]) ? std::nullopt : std::optional<PoseFrame>(parameters[1]);
    const std::optional<PoseFrame> local_relative =
        relative_->Holds(parameters[2]) ? std::nullopt : std::optional<PoseFrame>(parameters[2]);
    const PoseFrame& master = local_master ? *local_master : *master_;
    const PoseFrame& relative = local_relative ? *local_relative : *relative_;
    const Eigen::Vector3d p_master = master.Apply(point_);
    const Eigen::Vector3d p_slave = relative.Apply(p_master);
    if (!jacobians) return residual_(parameters[0], p_slave, residuals);
    Eigen::Matrix<double, 2, 3> dr_dp;
    if (!chain_rule::Residual(residual_, parameters[0], p_slave, residuals, jacobians[0], &dr_dp))
      return false;
    if (jacobians[2]) {
      Eigen::Map<Eigen::Matrix<double, 2, kPoseSize, Eigen::RowMajor>> jacobian(jacobians[2]);
      jacobian = dr_dp * relative.Derivatives(p_master);
    }
    if (jacobians[1]) {
      Eigen::Map<Eigen::Matrix<double, 2, kPoseSize, Eigen::RowMajor>> jacobian(jacobians[1]);
      jacobian = (dr_dp * relative.m()) * master.Derivatives(point_);
    }
    return true;
  }

 private:
  LensResidual<Lens> residual_;
  Eigen::Vector3d point_;
  const PoseFrame* master_;
  const PoseFrame* relative_;
};
using FixedPointSlaveFrameCost = FixedPointSlaveFrameCostT<FraserLens>;

// A surveyed control point with a-priori standard deviation sigma_mm, as a
// weighted observation of the point block: r = (X - X_surveyed) / sigma.
// The weak priors of a lens model's nearly repeated terms (lens_models.h,
// PriorSigma): q_k / σ_k times the reference σ, as the control points'.
template <typename Lens>
struct InteriorPriorT {
  double sigma_ref = 1.0;

  template <typename T>
  bool operator()(const T* interior, T* r) const {
    for (int k = 0; k < Lens::kNumParams; ++k) {
      const double sigma = Lens::PriorSigma(k);
      r[k] = sigma > 0.0 ? interior[k] * (sigma_ref / sigma) : T(0.0);
    }
    return true;
  }
  static constexpr int NumPriors() {
    int n = 0;
    for (int k = 0; k < Lens::kNumParams; ++k) n += Lens::PriorSigma(k) > 0.0;
    return n;
  }

  static ceres::CostFunction* Create(double sigma_ref) {
    return new ceres::AutoDiffCostFunction<InteriorPriorT, Lens::kNumParams, Lens::kNumParams>(
        new InteriorPriorT{sigma_ref});
  }
};

// An unsurveyed field's nominal position of a point on its plane
// (docs/formats.md, "Unsurveyed fields"): the point in the plane's frame
// minus (u, -v, 0), over sigma_mm in the plane and sigma_n_mm across it, times
// the reference σ. Blocks: world_from_plane (pose), point.
struct PlanePointPrior {
  Eigen::Vector3d nominal;
  double scale_in = 1.0;      // sigma_ref / sigma_mm
  double scale_across = 1.0;  // sigma_ref / sigma_n_mm

  template <typename T>
  bool operator()(const T* world_from_plane, const T* point, T* r) const {
    const Eigen::Matrix<T, 3, 1> local =
        PointInPoseFrame(world_from_plane, Eigen::Map<const Eigen::Matrix<T, 3, 1>>(point).eval());
    r[0] = (local.x() - nominal.x()) * scale_in;
    r[1] = (local.y() - nominal.y()) * scale_in;
    r[2] = (local.z() - nominal.z()) * scale_across;
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& nominal, double scale_in,
                                     double scale_across) {
    return new ceres::AutoDiffCostFunction<PlanePointPrior, 3, kPoseSize, 3>(
        new PlanePointPrior{nominal, scale_in, scale_across});
  }
};

// A measured distance between two points: (|a - b| - length) times
// sigma_ref / sigma_mm.
struct DistanceCost {
  double length_mm = 0.0;
  double scale = 1.0;

  template <typename T>
  bool operator()(const T* a, const T* b, T* r) const {
    using std::sqrt;
    const T dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    r[0] = (sqrt(dx * dx + dy * dy + dz * dz) - length_mm) * scale;
    return true;
  }

  static ceres::CostFunction* Create(double length_mm, double scale) {
    return new ceres::AutoDiffCostFunction<DistanceCost, 1, 3, 3>(
        new DistanceCost{length_mm, scale});
  }
};

struct ControlPointPrior {
  Eigen::Vector3d surveyed;
  double sigma_mm = 1.0;

  template <typename T>
  bool operator()(const T* point, T* r) const {
    for (int k = 0; k < 3; ++k) r[k] = (point[k] - surveyed(k)) / sigma_mm;
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector3d& surveyed, double sigma_mm) {
    return new ceres::AutoDiffCostFunction<ControlPointPrior, 3, 3>(
        new ControlPointPrior{surveyed, sigma_mm});
  }
};

}  // namespace rigcal
