// SPDX-License-Identifier: Apache-2.0
#include "calib/adjust/adjustment.h"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <sstream>

#include "calib/adjust/adjuster.h"
#include "calib/adjust/cost.h"
#include "calib/adjust/quiet_logging.h"
#include "calib/adjust/rotation_average.h"
#include "calib/model/rotation.h"

namespace rigcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// A camera whose image points still miss by this much (RMS) after the
// adjustment was not solved, whatever the solver says: a gross error the
// robust weighting could not isolate, or a start in the wrong place.
constexpr double kMaxPlausibleRmsPx = 10.0;
// Initial trust region radii of the first solve and of the later, warm
// started ones (Run).
constexpr double kFirstTrustRegionRadius = 1e6;
constexpr double kWarmTrustRegionRadius = 1e8;
// Steps that cannot be evaluated, one after the other, before a solve fails
// (Ceres's default: 5, for its default radius of 1e4).
constexpr int kMaxConsecutiveInvalidSteps = 10;

}  // namespace

namespace adjust_internal {

void Adjuster::ComputeResiduals() {
  for (Observation& o : obs_) {
    const auto cam = static_cast<size_t>(o.camera);
    const CameraInterior& interior = x_.interiors[cam];
    Rigid3d world_from_cam = RigidFromPose(PoseOf(o));
    if (rig() && o.camera != options_.master) {
      world_from_cam = world_from_cam * RigidFromPose(x_.relative[cam].data());
    }
    double r[2];
    const bool projects = VisitLensModel(interior.model, [&]<typename Lens>(LensTag<Lens>) {
      const LensResidual<Lens> res{o.measured,
                                   PixelsPerMeasuredUnit(interior.model, data_.cameras[cam])};
      return res(interior.data(), world_from_cam, x_.points.at(o.code), r);
    });
    o.projects = projects;
    if (projects) {
      o.residual_px = {r[0], r[1]};
    } else {
      o.residual_px = {1e6, 1e6};
    }
  }
}

// New variance components and robust weights from the current residuals.
// Each camera's redundancy is taken as its share of the total, r_i = n_i T / n
// (the exact redundancy numbers need the full Q_vv). Returns true when the
// weights have settled.
bool Adjuster::Reweight(const std::vector<double>& sigma_before) {
  const double share =
      equations_ > 0 ? std::max(redundancy_, 1) / static_cast<double>(equations_) : 1.0;
  std::vector<double> sum(static_cast<size_t>(m_), 0.0), count(static_cast<size_t>(m_), 0.0);
  for (const Observation& o : obs_) {
    if (o.robust_weight <= 0.0) continue;
    const auto cam = static_cast<size_t>(o.camera);
    sum[cam] += o.robust_weight * o.residual_px.squaredNorm();
    count[cam] += 2.0;
  }
  double pooled_sum = 0.0, pooled_count = 0.0;
  for (int i = 0; i < m_; ++i) {
    pooled_sum += sum[static_cast<size_t>(i)];
    pooled_count += count[static_cast<size_t>(i)];
  }
  const double pooled = std::sqrt(pooled_sum / std::max(pooled_count * share, 1.0));
  // Estimates below min_sigma_px are not believed (adjustment.h): they are
  // the reweighting feeding on itself, not the detector's precision.
  for (int i = 0; i < m_; ++i) {
    const auto cam = static_cast<size_t>(i);
    const double s = count[cam] > 0 ? std::sqrt(sum[cam] / (count[cam] * share)) : pooled;
    sigma_estimate_[cam] = options_.variance_components ? s : pooled;
    sigma_[cam] = std::max(sigma_estimate_[cam], options_.min_sigma_px);
  }
  sigma_ref_ = std::max(pooled, options_.min_sigma_px);

  bool changed = false;
  if (options_.robust) {
    for (Observation& o : obs_) {
      const double sigma = sigma_[static_cast<size_t>(o.camera)];
      const double t = o.residual_px.norm() / (sigma * std::sqrt(2.0 * share));
      double w = 1.0;
      if (t > options_.reject_above) {
        w = 0.0;
      } else if (t > options_.downweight_above) {
        w = options_.downweight_above / t;
      }
      if ((w == 0.0) != (o.robust_weight == 0.0) || std::abs(w - o.robust_weight) > 0.05)
        changed = true;
      o.robust_weight = w;
    }
  }
  for (int i = 0; i < m_; ++i) {
    const auto cam = static_cast<size_t>(i);
    if (std::abs(sigma_[cam] / sigma_before[cam] - 1.0) > 0.01) changed = true;
  }
  if (options_.variance_components && ReweightNominal()) changed = true;
  return !changed;
}

double Adjuster::NominalSigmaIn(const ControlPoint& cp) const {
  return cp.on_plane->sigma_mm * nominal_factor_in_;
}

double Adjuster::NominalSigmaAcross(const ControlPoint& cp) const {
  return cp.on_plane->sigma_n_mm * nominal_factor_across_;
}

// Two variance components, σ̂² = vᵀPv / r over the nominal positions' in-plane
// and across-plane equations. The redundancy of a point's nominal position is
// what the images leave to it: in the plane's axes, r_k = 1 - p_k Q_kk with
// Q = (N_rays + N_nominal)⁻¹ the point's covariance from its own rays (each
// 2x3 Jacobian of its pixel by the point, numerically, at the camera's
// weight) and its nominal position, the cameras' and planes' poses taken as
// known. That overstates r a little where the poses are weak: the factors
// err low, never towards the stated σ's own optimism. Estimated only when
// the nominal positions have redundancy to estimate from (10 equations'
// worth), and kept within [0.05, 20] of the stated σ.
bool Adjuster::ReweightNominal() {
  constexpr double kMinRedundancy = 10.0;
  constexpr double kStepMm = 1.0;  // numerical derivative of a pixel by the point
  struct Rays {
    Eigen::Matrix3d information = Eigen::Matrix3d::Zero();  // mm^-2
  };
  std::map<uint16_t, Rays> rays;
  for (const Observation& o : obs_) {
    if (o.robust_weight <= 0.0 || !o.projects) continue;
    const ControlPoint* cp = data_.FindControl(o.code);
    if (!cp || !cp->on_plane) continue;
    const auto cam = static_cast<size_t>(o.camera);
    const CameraInterior& interior = x_.interiors[cam];
    Rigid3d world_from_cam = RigidFromPose(PoseOf(o));
    if (rig() && o.camera != options_.master) {
      world_from_cam = world_from_cam * RigidFromPose(x_.relative[cam].data());
    }
    const Eigen::Vector3d& x = x_.points.at(o.code);
    Eigen::Matrix<double, 2, 3> jacobian;
    bool held = true;
    VisitLensModel(interior.model, [&]<typename Lens>(LensTag<Lens>) {
      const LensResidual<Lens> residual{o.measured,
                                        PixelsPerMeasuredUnit(interior.model, data_.cameras[cam])};
      for (int k = 0; k < 3 && held; ++k) {
        double plus[2] = {0.0, 0.0}, minus[2] = {0.0, 0.0};
        const Eigen::Vector3d step = kStepMm * Eigen::Vector3d::Unit(k);
        held = residual(interior.data(), world_from_cam, x + step, plus) &&
               residual(interior.data(), world_from_cam, x - step, minus);
        jacobian(0, k) = (plus[0] - minus[0]) / (2.0 * kStepMm);
        jacobian(1, k) = (plus[1] - minus[1]) / (2.0 * kStepMm);
      }
    });
    if (!held) continue;
    const double sigma = sigma_[cam];
    rays[o.code].information += o.robust_weight / (sigma * sigma) * jacobian.transpose() * jacobian;
  }
  double sum_in = 0.0, sum_across = 0.0, r_in = 0.0, r_across = 0.0;
  for (const auto& [code, ray] : rays) {
    const ControlPoint* cp = data_.FindControl(code);
    const auto plane = static_cast<size_t>(cp->on_plane->plane);
    const Rigid3d world_from_plane = RigidFromPose(x_.planes[plane].data());
    const Eigen::Matrix3d& r = world_from_plane.rotation;
    const double s_in = NominalSigmaIn(*cp), s_across = NominalSigmaAcross(*cp);
    const Eigen::Vector3d p_local(1.0 / (s_in * s_in), 1.0 / (s_in * s_in),
                                  1.0 / (s_across * s_across));
    const Eigen::Matrix3d n_local = r.transpose() * ray.information * r;
    Eigen::Matrix3d normal = n_local;
    normal.diagonal() += p_local;
    const Eigen::Matrix3d q = normal.inverse();
    if (!q.allFinite()) continue;
    const Eigen::Vector3d v =
        world_from_plane.Inverse() * x_.points.at(code) - cp->on_plane->nominal_mm;
    // Residuals over the stated σ: the factor is σ̂ / σ_stated.
    sum_in += (v.x() * v.x() + v.y() * v.y()) / std::pow(cp->on_plane->sigma_mm, 2);
    sum_across += v.z() * v.z() / std::pow(cp->on_plane->sigma_n_mm, 2);
    r_in += std::max(0.0, 1.0 - p_local(0) * q(0, 0)) + std::max(0.0, 1.0 - p_local(1) * q(1, 1));
    r_across += std::max(0.0, 1.0 - p_local(2) * q(2, 2));
  }
  nominal_redundancy_in_ = r_in;
  nominal_redundancy_across_ = r_across;
  bool changed = false;
  const auto update = [&](double sum, double redundancy, double* factor) {
    if (redundancy < kMinRedundancy) return;
    const double estimate = std::clamp(std::sqrt(sum / redundancy), 0.05, 20.0);
    if (std::abs(estimate / *factor - 1.0) > 0.01) changed = true;
    *factor = estimate;
  };
  update(sum_in, r_in, &nominal_factor_in_);
  update(sum_across, r_across, &nominal_factor_across_);
  return changed;
}

Expected<AdjustmentResult> Adjuster::Run() {
  if (const Status s = options_.Validate(m_); !s.ok()) return s.failure();
  if (static_cast<int>(start_.interiors.size()) != m_) {
    return MakeError("the starting values do not match the cameras");
  }
  if (const Status s = Setup(); !s.ok()) return s.failure();

  ceres::Solver::Options solver;
  solver.linear_solver_type = ceres::SPARSE_SCHUR;
  solver.num_threads = options_.num_threads;
  solver.max_num_iterations = options_.max_solver_iterations;
  solver.function_tolerance = options_.function_tolerance;
  solver.parameter_tolerance = options_.parameter_tolerance;
  solver.gradient_tolerance = options_.gradient_tolerance;

  AdjustmentResult result;
  // One loss object for every image point of the first solve; it outlives
  // the problems (declared before them).
  const std::unique_ptr<ceres::LossFunction> loss =
      MakeLossFunction(options_.loss, options_.loss_scale);
  std::unique_ptr<ceres::Problem> problem;
  std::string first_not_converged;  // "solve k: TYPE: message"
  // Solves the current `problem`; the outcome of the last solve is the
  // result's.
  const auto solve = [&]() -> Status {
    auto ordering = std::make_shared<ceres::ParameterBlockOrdering>();
    bool weighted_points = false;
    for (const auto& [code, point] : x_.points) {
      if (problem->HasParameterBlock(point.data()) &&
          !problem->IsParameterBlockConstant(point.data())) {
        weighted_points = true;
      }
    }
    if (!weighted_points) {
      // Exterior orientations form an independent set: Schur-eliminate them.
      for (size_t e = 0; e < data_.epochs.size(); ++e) {
        if (rig()) {
          if (problem->HasParameterBlock(x_.master_poses[e].data())) {
            ordering->AddElementToGroup(x_.master_poses[e].data(), 0);
          }
        } else {
          for (int i = 0; i < m_; ++i) {
            double* pose = x_.shot_poses[e][static_cast<size_t>(i)].data();
            if (problem->HasParameterBlock(pose)) ordering->AddElementToGroup(pose, 0);
          }
        }
      }
      for (int i = 0; i < m_; ++i) {
        double* interior = x_.interiors[static_cast<size_t>(i)].data();
        if (problem->HasParameterBlock(interior)) ordering->AddElementToGroup(interior, 1);
        if (rig() && i != options_.master)
          ordering->AddElementToGroup(x_.relative[static_cast<size_t>(i)].data(), 1);
      }
      solver.linear_solver_ordering = ordering;
      // The reduced system of the interior and relative orientations is
      // small and dense (every camera shares every epoch's pose): dense
      // Cholesky beats a sparse one's analysis and factorisation.
      solver.linear_solver_type = ceres::DENSE_SCHUR;
    } else {
      solver.linear_solver_ordering = nullptr;
      solver.linear_solver_type = ceres::SPARSE_SCHUR;
    }
    ceres::Solver::Summary summary;
    ceres::Solve(solver, problem.get(), &summary);
    frames_.UpdateAll();  // the solution, not the last point tried
    result.iterations += static_cast<int>(summary.iterations.size());
    ++result.solves;
    if (!summary.IsSolutionUsable() || summary.termination_type == ceres::FAILURE) {
      return MakeError("the adjustment did not converge: " + summary.message);
    }
    result.termination = ceres::TerminationTypeToString(summary.termination_type);
    result.termination_message =
        summary.termination_type == ceres::CONVERGENCE ? std::string() : summary.message;
    if (summary.termination_type != ceres::CONVERGENCE && result.solves_not_converged++ == 0) {
      first_not_converged = fmt::format("solve {}: {}", result.solves, result.TerminationText());
    }
    return OkStatus();
  };
  // A point that the start's lens does not hold (beyond the fold of a
  // polynomial fitted to the camera's other images, behind a wide lens's
  // domain) would fail the first evaluation of the whole problem; it sits out
  // the first solve and comes back with the reweighting if the solution
  // holds it.
  ComputeResiduals();
  {
    std::vector<int> outside(static_cast<size_t>(m_), 0);
    for (Observation& o : obs_) {
      if (o.projects || o.robust_weight <= 0.0) continue;
      o.robust_weight = 0.0;
      ++outside[static_cast<size_t>(o.camera)];
    }
    for (int i = 0; i < m_; ++i) {
      if (outside[static_cast<size_t>(i)] == 0) continue;
      result.warnings.push_back(fmt::format(
          "camera {}: {} image points outside its lens model's domain at the start; left out of "
          "the first solve",
          i, outside[static_cast<size_t>(i)]));
    }
  }
  const int outer = std::max(options_.max_reweighting, 2);
  for (int it = 0; it < outer; ++it) {
    // The first solve starts from the closed forms and may meet gross
    // errors: a robust loss keeps them from pulling it; later solves are
    // plain least squares with the estimated weights.
    // The first solve starts from the closed forms, every later one from the
    // last solution with weights that moved a little: Gauss-Newton steps from
    // the first iteration on (a wide trust region; a step that fails still
    // narrows it). Ceres's default radius of 1e4 damps the weakly determined
    // directions (distortion against f) so that they converge a digit per
    // iteration: 8 and 5 iterations instead of 5 and 2 on 10 epochs.
    solver.initial_trust_region_radius = it == 0 ? kFirstTrustRegionRadius : kWarmTrustRegionRadius;
    // A step that cannot be evaluated (a point behind a camera) halves the
    // radius, then quarters it, and so on; from a wide radius that takes more
    // steps than Ceres's 5 to reach the default radius's reach (7 from 1e6,
    // 8 from 1e8): a small data set whose first steps overshoot failed.
    solver.max_num_consecutive_invalid_steps = kMaxConsecutiveInvalidSteps;
    // Poses the last rejections (or the data) left too few image points to
    // fix go before the solve (adjustment.h, min_pose_points).
    bool dropped = false;
    if (const Status s = DropUndeterminedPoses(&result.warnings, &dropped); !s.ok())
      return s.failure();
    problem = Build(it == 0 ? loss.get() : nullptr);
    if (redundancy_ <= 0) {
      return MakeError("too few image points: " + std::to_string(equations_) +
                       " observation equations for " + std::to_string(unknowns_) + " unknowns");
    }
    if (const Status s = solve(); !s.ok()) return s.failure();
    result.reweightings = it + 1;
    ComputeResiduals();
    const std::vector<double> before = sigma_;
    const bool settled = Reweight(before);
    if (it > 0 && settled) break;
    if (it + 1 == outer) {
      // The weights moved after the last solve: one more with them.
      if (const Status s = DropUndeterminedPoses(&result.warnings, &dropped); !s.ok())
        return s.failure();
      problem = Build(nullptr);
      if (const Status s = solve(); !s.ok()) return s.failure();
      ComputeResiduals();
    }
  }
  for (int i = 0; i < m_; ++i) {
    const double estimate = sigma_estimate_[static_cast<size_t>(i)];
    if (estimate < options_.min_sigma_px) {
      result.warnings.push_back(
          fmt::format("{}: its image points fit to {:.2g} px (a-posteriori sigma), closer than any "
                      "detector measures (noise-free or repeated identical images?): weighted as "
                      "{:.2g} px (min_sigma_px)",
                      options_.variance_components ? fmt::format("camera {}", i) : "every camera",
                      estimate, options_.min_sigma_px));
      if (!options_.variance_components) break;
    }
  }
  if (!result.converged()) {
    result.warnings.push_back(fmt::format(
        "the adjustment's final solve stopped before convergence ({}): its values may not be "
        "the least-squares solution",
        result.TerminationText()));
  } else if (result.solves_not_converged > 0) {
    result.warnings.push_back(fmt::format(
        "{} of the adjustment's {} solves stopped before convergence (first, {}); the final "
        "solve converged",
        result.solves_not_converged, result.solves, first_not_converged));
  }
  if (const Status s = CheckDetermined(problem.get(), &result.warnings); !s.ok()) {
    return s.failure();
  }
  Collect(problem.get(), &result);
  for (const CameraAdjustment& c : result.cameras) {
    if (c.rms_xy_px > kMaxPlausibleRmsPx) {
      return MakeError(fmt::format(
          "camera {}: its {} image points miss their markers by {:.3g} px (RMS) after the "
          "adjustment: no consistent solution (gross errors in its detections, or the wrong "
          "pixel size?)",
          c.index, c.observations, c.rms_xy_px));
    }
  }
  return result;
}

}  // namespace adjust_internal

using adjust_internal::Adjuster;

std::string_view MethodName(Method method) { return method == Method::kRig ? "rig" : "single"; }

bool AdjustmentOptions::IsFixed(int camera, int param) const {
  if (fixed_for_all[static_cast<size_t>(param)]) return true;
  if (camera >= 0 && static_cast<size_t>(camera) < fixed_per_camera.size()) {
    return fixed_per_camera[static_cast<size_t>(camera)][static_cast<size_t>(param)];
  }
  return false;
}

Status AdjustmentOptions::Validate(int num_cameras) const {
  if (master < 0 || master >= num_cameras) {
    return MakeError("master camera " + std::to_string(master) + " is not one of the " +
                     std::to_string(num_cameras) + " cameras");
  }
  if (static_cast<int>(fixed_per_camera.size()) > num_cameras) {
    return MakeError("interior parameters held fixed for more cameras than there are");
  }
  if (!(downweight_above > 0.0) || !(reject_above > downweight_above)) {
    return MakeError("robust thresholds must satisfy 0 < downweight_above < reject_above");
  }
  if (max_reweighting < 1 || max_solver_iterations < 1 || num_threads < 1) {
    return MakeError("iteration counts and thread count must be positive");
  }
  if (min_pose_points < 3) {
    return MakeError(fmt::format(
        "min_pose_points must be at least 3, the fewest image points that fix a pose ({})",
        min_pose_points));
  }
  if (!(std::isfinite(min_sigma_px) && min_sigma_px > 0.0)) {
    return MakeError(fmt::format("min_sigma_px must be finite and positive ({})", min_sigma_px));
  }
  if (const Status s = ValidateLoss(loss, loss_scale, "adjustment"); !s.ok()) return s;
  return ValidateTolerances(function_tolerance, gradient_tolerance, parameter_tolerance,
                            "adjustment");
}

AdjustmentResult::Correlation AdjustmentResult::LargestInteriorCorrelation() const {
  Correlation best;
  for (const CameraAdjustment& c : cameras) {
    const int n = c.interior.size();
    for (int a = 0; a < n; ++a) {
      for (int b = a + 1; b < n; ++b) {
        const double v = c.interior_correlation(a, b);
        if (std::abs(v) > std::abs(best.value)) best = {c.index, c.interior.model, a, b, v};
      }
    }
  }
  return best;
}

Eigen::Vector3d AdjustmentResult::ControlCorrectionRms() const {
  if (adjusted_control.empty()) return Eigen::Vector3d::Constant(kNaN);
  Eigen::Vector3d sq = Eigen::Vector3d::Zero();
  for (const AdjustedControlPoint& a : adjusted_control)
    sq += (a.adjusted_mm - a.surveyed_mm).cwiseAbs2();
  return (sq / static_cast<double>(adjusted_control.size())).cwiseSqrt();
}

std::string AdjustmentResult::TerminationText() const {
  if (converged() || termination_message.empty()) return termination;
  return termination + ": " + termination_message;
}

std::string AdjustmentResult::Summary() const {
  std::ostringstream s;
  s << "method " << MethodName(method) << ": n=" << observations << " h=" << unknowns
    << " T=" << dof << " sigma0=" << sigma0_px << " px, " << reweightings << " reweightings, "
    << iterations << " iterations, " << rejected.size() << " rejected, solver "
    << TerminationText();
  if (!adjusted_control.empty()) {
    const Eigen::Vector3d rms = ControlCorrectionRms();
    s << ", " << adjusted_control.size() << " weighted control points (RMS correction X " << rms.x()
      << " Y " << rms.y() << " Z " << rms.z() << " mm)";
  }
  return s.str();
}

namespace {

// No sensor has pixels larger than this; a larger "pitch" is a stand-in (1
// when the pitch is unknown: image-plane millimetres are then pixels).
constexpr double kLargestPhysicalPitchMm = 0.05;
// The pitch such a camera is adjusted with: image-plane coordinates of a few
// mm, as for a real webcam, so that f, k1, k2, p1, p2 have columns of like
// size. In pixel units k2 (px^-4) is ~1e-14 beside f ~1e3, the normal
// matrix looks rank deficient to the covariance and every σ is lost.
constexpr double kWorkingPitchMm = 0.005;

// Interior orientation from image-plane units of one pitch to another that
// is `q` times smaller (x_to = q x_from), by each parameter's power of the
// unit (lens_models.h; fraser: x0, y0, f scale with q, k1 with q^-2, k2 with
// q^-4, p1, p2 with q^-1; b1, b2 are ratios; nothing for the pixel models).
// σ alike.
template <typename Values>
void RescaleInterior(double q, LensModelId model, Values* v) {
  VisitLensModel(model, [&]<typename Lens>(LensTag<Lens>) {
    for (int k = 0; k < Lens::kNumParams; ++k)
      (*v)[k] *= std::pow(q, Lens::kPitchPower[static_cast<size_t>(k)]);
  });
}

}  // namespace

Expected<AdjustmentResult> Adjust(const CalibrationData& data, const InitialState& start,
                                  const AdjustmentOptions& options) {
  QuietCeresLogging();
  std::vector<double> q(data.cameras.size(), 1.0);  // x_working = q x_given
  bool rescaled = false;
  for (size_t i = 0; i < data.cameras.size(); ++i) {
    if (data.cameras[i].pixel_size_mm > kLargestPhysicalPitchMm) {
      q[i] = kWorkingPitchMm / data.cameras[i].pixel_size_mm;
      rescaled = true;
    }
  }
  if (!rescaled || start.interiors.size() != data.cameras.size()) {
    return Adjuster(data, start, options).Run();
  }
  // The same adjustment in the working pitch, the interior converted back:
  // the solution and its σ are those of the given units, only computed where
  // the numbers are of like size. Residuals, poses and object space are
  // the same in both.
  CalibrationData working = data;
  InitialState working_start = start;
  for (size_t i = 0; i < data.cameras.size(); ++i) {
    working.cameras[i].pixel_size_mm *= q[i];
    RescaleInterior(q[i], working_start.interiors[i].model, &working_start.interiors[i]);
  }
  auto result = Adjuster(working, working_start, options).Run();
  if (!result.ok()) return result;
  for (CameraAdjustment& c : result->cameras) {
    const double back = 1.0 / q[static_cast<size_t>(c.index)];
    RescaleInterior(back, c.interior.model, &c.interior);
    RescaleInterior(back, c.interior.model, &c.interior_sigma);
  }
  return result;
}

std::optional<std::pair<Rigid3d, RelativeSpread>> MeanRelativeOrientation(
    const std::vector<std::vector<std::optional<Rigid3d>>>& world_from_cam, int cam, int master) {
  std::vector<Rigid3d> rel;
  for (const auto& epoch : world_from_cam) {
    const auto& wc = epoch.at(static_cast<size_t>(cam));
    const auto& wm = epoch.at(static_cast<size_t>(master));
    if (wc && wm) rel.push_back(RelativeOrientation(*wc, *wm));
  }
  if (rel.empty()) return std::nullopt;
  Rigid3d mean;
  std::vector<Eigen::Matrix3d> rotations;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (const Rigid3d& r : rel) {
    rotations.push_back(r.rotation);
    t += r.translation;
  }
  mean.rotation = AverageRotations(rotations);
  mean.translation = t / static_cast<double>(rel.size());
  RelativeSpread spread;
  spread.epochs = static_cast<int>(rel.size());
  if (rel.size() > 1) {
    const Eigen::Vector3d mean_angles = PhiOmegaKappaDegFromRotation(mean.rotation);
    Eigen::Vector3d st = Eigen::Vector3d::Zero(), sa = Eigen::Vector3d::Zero();
    for (const Rigid3d& r : rel) {
      st += (r.translation - mean.translation).cwiseAbs2();
      Eigen::Vector3d d = PhiOmegaKappaDegFromRotation(r.rotation) - mean_angles;
      for (int k = 0; k < 3; ++k) d(k) = std::remainder(d(k), 360.0);
      sa += d.cwiseAbs2();
    }
    const double n1 = static_cast<double>(rel.size() - 1);
    spread.t_mm = (st / n1).cwiseSqrt();
    spread.phi_omega_kappa_deg = (sa / n1).cwiseSqrt();
  }
  return std::make_pair(mean, spread);
}

}  // namespace rigcal

namespace rigcal {

double FieldEstimate::max_sigma_mm() const {
  double worst = std::numeric_limits<double>::quiet_NaN();
  for (const Point& p : points) {
    if (!p.sigma_mm.allFinite()) continue;
    worst = std::isnan(worst) ? p.sigma_mm.maxCoeff() : std::max(worst, p.sigma_mm.maxCoeff());
  }
  return worst;
}

}  // namespace rigcal
