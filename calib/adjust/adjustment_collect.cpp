// SPDX-License-Identifier: Apache-2.0
// The adjustment's result: the adjusted poses, σ0, each camera's interior,
// relative orientation and residual tallies, and the precision of every
// interior and relative parameter and adjusted control point.

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Cholesky>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <utility>
#include <vector>

#include "calib/adjust/adjuster.h"
#include "calib/adjust/cost.h"
#include "calib/adjust/free_network.h"
#include "calib/model/rotation.h"

namespace rigcal::adjust_internal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Eigen::Vector3d PhiOmegaKappaDegFromAngleAxis(const Eigen::Vector3d& aa) {
  return PhiOmegaKappaDegFromRotation(RotationFromAngleAxis(aa.data()));
}

// d(φ, ω, κ in deg)/d(angle-axis), central differences; the angles are a
// report format, the solver's rotation is the angle-axis.
Eigen::Matrix3d AnglesJacobian(const Eigen::Vector3d& aa) {
  Eigen::Matrix3d j;
  const double h = 1e-7;
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d a = aa, b = aa;
    a(k) += h;
    b(k) -= h;
    Eigen::Vector3d d = PhiOmegaKappaDegFromAngleAxis(a) - PhiOmegaKappaDegFromAngleAxis(b);
    for (int c = 0; c < 3; ++c) d(c) = std::remainder(d(c), 360.0);
    j.col(k) = d / (2.0 * h);
  }
  return j;
}

// The covariance of the interior and relative orientations and the adjusted
// control points (the "kept" blocks) by the Schur complement: the exterior
// orientations (at most one pose block in every residual) are eliminated
// from the normal matrix N = JᵀJ, S = N_kk - Σ N_kp N_pp⁻¹ N_pk, and S⁻¹ is
// the kept block of N⁻¹. A small dense matrix (its size set by the cameras
// and the field, not by the epochs) instead of the sparse QR of the whole
// Jacobian, many times faster and smaller: that QR's last front stacks
// every pose's rows against the kept columns, some 4 MB per epoch of 8
// cameras with 217 weighted control points (1.8 GB for 448 epochs). The
// Jacobian is evaluated one pose's residuals at a time (then those without
// a pose, the control points' priors), so that no more than one pose's rows
// are held either. As accurate while S is well conditioned (columns scaled
// to unit diagonal, reciprocal condition above kMinReciprocalCondition).
// Compute declines otherwise (a pose's block or S not positive definite,
// S ill conditioned), and where other unknowns take part (a residual with
// two poses, a block of another size): the caller then falls back to
// Ceres's sparse QR. A pose with fewer equations than its six unknowns
// (an epoch left with one image point after the rejections) makes N
// singular whatever the values; Compute says so without the sparse QR,
// which would reach the same verdict at the same cost in memory.
class ReducedCovariance {
 public:
  static constexpr double kMinReciprocalCondition = 1e-9;

  enum class Outcome { kDone, kSingular, kDeclined };
  // `eliminated`: blocks of which no residual holds two (the poses, or an
  // unsurveyed field's points); `keep_eliminated` keeps what their own
  // covariance needs (GetEliminated, EliminatedTimes).
  Outcome Compute(ceres::Problem* problem, const std::vector<double*>& eliminated,
                  const std::vector<double*>& kept, int num_threads, bool keep_eliminated = false);
  // The block of blocks a and b (kept), tangent space, row-major.
  void Get(const double* a, const double* b, double* out) const;
  // Of eliminated block i (its index in `eliminated`), with
  // Q_ii = N_ii⁻¹ + U_i S⁻¹ U_iᵀ, U_i = N_ii⁻¹ N_ik: S's inverse carried to
  // it; N_ii⁻¹ on its own never holds a correlation with anything else.
  Eigen::MatrixXd GetEliminated(size_t i) const;
  // Q X over the rows of the eliminated blocks `rows_e` (each block's rows
  // of X in turn) and the kept blocks `rows_k`: X's block rows in that
  // order, the result's likewise. Q_ee = D + U S⁻¹ Uᵀ, Q_ek = -U S⁻¹,
  // Q_kk = S⁻¹: O(rows · kept) rather than the (rows)² of the blocks.
  Eigen::MatrixXd Times(const std::vector<size_t>& rows_e, const std::vector<const double*>& rows_k,
                        const Eigen::MatrixXd& x) const;

 private:
  std::map<const double*, std::pair<int, int>> offset_;  // kept block: column, tangent size
  Eigen::MatrixXd q_;
  std::vector<Eigen::MatrixXd> n_inverse_;  // N_ii⁻¹ of each eliminated block
  std::vector<Eigen::MatrixXd> u_;          // U_i
};

ReducedCovariance::Outcome ReducedCovariance::Compute(ceres::Problem* problem,
                                                      const std::vector<double*>& eliminated,
                                                      const std::vector<double*>& kept,
                                                      int num_threads, bool keep_eliminated) {
  // Each residual block by the eliminated block it holds (the last list:
  // none).
  std::map<const double*, size_t> eliminated_index;
  std::vector<int> size_of(eliminated.size());
  for (size_t k = 0; k < eliminated.size(); ++k) {
    size_of[k] = problem->ParameterBlockTangentSize(eliminated[k]);
    if (size_of[k] <= 0) return Outcome::kDeclined;
    eliminated_index[eliminated[k]] = k;
  }
  std::vector<std::vector<ceres::ResidualBlockId>> residuals_of(eliminated.size() + 1);
  {
    std::vector<ceres::ResidualBlockId> all;
    problem->GetResidualBlocks(&all);
    std::vector<double*> blocks;
    for (ceres::ResidualBlockId id : all) {
      problem->GetParameterBlocksForResidualBlock(id, &blocks);
      size_t owner = eliminated.size();
      for (double* b : blocks) {
        const auto it = eliminated_index.find(b);
        if (it == eliminated_index.end()) continue;
        if (owner != eliminated.size()) return Outcome::kDeclined;
        owner = it->second;
      }
      residuals_of[owner].push_back(id);
    }
  }
  for (size_t k = 0; k < eliminated.size(); ++k) {
    int equations = 0;
    for (ceres::ResidualBlockId id : residuals_of[k])
      equations += problem->GetCostFunctionForResidualBlock(id)->num_residuals();
    if (equations < size_of[k]) return Outcome::kSingular;
  }
  // Column of the Jacobian -> whether an eliminated block's, and its column
  // in that block or in S.
  std::vector<bool> col_is_eliminated;
  std::vector<int> col_local;
  for (size_t k = 0; k < eliminated.size(); ++k) {
    for (int j = 0; j < size_of[k]; ++j) {
      col_is_eliminated.push_back(true);
      col_local.push_back(j);
    }
  }
  int nc = 0;
  for (double* c : kept) {
    const int t = problem->ParameterBlockTangentSize(c);
    offset_[c] = {nc, t};
    for (int j = 0; j < t; ++j) {
      col_is_eliminated.push_back(false);
      col_local.push_back(nc + j);
    }
    nc += t;
  }
  ceres::Problem::EvaluateOptions evaluate;
  evaluate.parameter_blocks = eliminated;
  evaluate.parameter_blocks.insert(evaluate.parameter_blocks.end(), kept.begin(), kept.end());
  evaluate.num_threads = num_threads;

  Eigen::MatrixXd ncc = Eigen::MatrixXd::Zero(nc, nc);
  Eigen::MatrixXd nee, nec;
  Eigen::VectorXd row_e;
  ceres::CRSMatrix jacobian;
  std::vector<std::pair<int, double>> row_c;
  if (keep_eliminated) {
    n_inverse_.resize(eliminated.size());
    u_.resize(eliminated.size());
  }
  // One eliminated block's residuals at a time (then the rest): no more
  // than their rows of the Jacobian are held.
  for (size_t k = 0; k <= eliminated.size(); ++k) {
    const bool has_block = k < eliminated.size();
    if (residuals_of[k].empty()) {
      if (has_block) return Outcome::kDeclined;  // not in the problem's residuals: N_ee singular
      continue;
    }
    evaluate.residual_blocks = residuals_of[k];
    if (!problem->Evaluate(evaluate, nullptr, nullptr, nullptr, &jacobian))
      return Outcome::kDeclined;
    if (jacobian.num_cols != static_cast<int>(col_local.size())) return Outcome::kDeclined;
    const int t = has_block ? size_of[k] : 0;
    nee.setZero(t, t);
    nec.setZero(t, nc);
    for (int r = 0; r < jacobian.num_rows; ++r) {
      row_e.setZero(t);
      row_c.clear();
      for (int j = jacobian.rows[static_cast<size_t>(r)];
           j < jacobian.rows[static_cast<size_t>(r) + 1]; ++j) {
        const auto col = static_cast<size_t>(jacobian.cols[static_cast<size_t>(j)]);
        const double v = jacobian.values[static_cast<size_t>(j)];
        if (col_is_eliminated[col]) {
          row_e(col_local[col]) = v;
        } else {
          row_c.emplace_back(col_local[col], v);
        }
      }
      for (const auto& [a, va] : row_c) {
        for (const auto& [b, vb] : row_c) ncc(a, b) += va * vb;
      }
      if (!has_block) continue;
      nee += row_e * row_e.transpose();
      for (const auto& [a, va] : row_c) nec.col(a) += row_e * va;
    }
    if (!has_block) continue;
    const Eigen::LLT<Eigen::MatrixXd> llt(nee);
    if (llt.info() != Eigen::Success) return Outcome::kDeclined;
    const Eigen::MatrixXd u = llt.solve(nec);
    ncc -= nec.transpose() * u;
    if (keep_eliminated) {
      n_inverse_[k] = llt.solve(Eigen::MatrixXd::Identity(t, t));
      u_[k] = u;
    }
  }
  const Eigen::VectorXd diagonal = ncc.diagonal();
  if (nc > 0 && !(diagonal.minCoeff() > 0.0)) return Outcome::kDeclined;
  const Eigen::VectorXd scale = diagonal.cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd scaled = scale.asDiagonal() * ncc * scale.asDiagonal();
  const Eigen::LLT<Eigen::MatrixXd> llt(scaled);
  if (llt.info() != Eigen::Success || (nc > 0 && !(llt.rcond() > kMinReciprocalCondition)))
    return Outcome::kDeclined;
  q_ = scale.asDiagonal() * llt.solve(Eigen::MatrixXd::Identity(nc, nc)) * scale.asDiagonal();
  return Outcome::kDone;
}

void ReducedCovariance::Get(const double* a, const double* b, double* out) const {
  const auto [ra, ta] = offset_.at(a);
  const auto [rb, tb] = offset_.at(b);
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(out, ta, tb) =
      q_.block(ra, rb, ta, tb);
}

Eigen::MatrixXd ReducedCovariance::GetEliminated(size_t i) const {
  return n_inverse_[i] + u_[i] * q_ * u_[i].transpose();
}

Eigen::MatrixXd ReducedCovariance::Times(const std::vector<size_t>& rows_e,
                                         const std::vector<const double*>& rows_k,
                                         const Eigen::MatrixXd& x) const {
  // y = Uᵀ X_e - X_k (X_k placed at its blocks' columns of S).
  Eigen::MatrixXd y = Eigen::MatrixXd::Zero(q_.rows(), x.cols());
  Eigen::Index row = 0;
  for (const size_t i : rows_e) {
    const Eigen::Index t = n_inverse_[i].rows();
    y += u_[i].transpose() * x.middleRows(row, t);
    row += t;
  }
  for (const double* k : rows_k) {
    const auto [col, t] = offset_.at(k);
    y.middleRows(col, t) -= x.middleRows(row, t);
    row += t;
  }
  const Eigen::MatrixXd qy = q_ * y;
  Eigen::MatrixXd out(x.rows(), x.cols());
  row = 0;
  for (const size_t i : rows_e) {
    const Eigen::Index t = n_inverse_[i].rows();
    out.middleRows(row, t) = n_inverse_[i] * x.middleRows(row, t) + u_[i] * qy;
    row += t;
  }
  for (const double* k : rows_k) {
    const auto [col, t] = offset_.at(k);
    out.middleRows(row, t) = -qy.middleRows(col, t);
    row += t;
  }
  return out;
}

}  // namespace

void Adjuster::Collect(ceres::Problem* problem, AdjustmentResult* result) {
  result->method = options_.method;
  result->master = options_.master;
  result->observations = equations_;
  result->unknowns = unknowns_;
  result->dof = redundancy_;
  CollectPoses(result);
  CollectSigma0(problem, result);
  CollectCameras(result);
  CollectResiduals(result);
  CollectField(problem, result);
  if (!options_.compute_covariance || redundancy_ <= 0) return;
  CollectCovariance(problem, result);
}

// An unsurveyed field as found: its points, planes (pose, flatness) and
// distances.
void Adjuster::CollectField(ceres::Problem* problem, AdjustmentResult* result) const {
  if (!data_.self_calibrating()) return;
  FieldEstimate field;
  field.nominal_sigma_factor_in = nominal_factor_in_;
  field.nominal_sigma_factor_across = nominal_factor_across_;
  field.nominal_redundancy_in = nominal_redundancy_in_;
  field.nominal_redundancy_across = nominal_redundancy_across_;
  std::map<uint16_t, int> rays;
  for (const Observation& o : obs_) rays[o.code] += o.robust_weight > 0.0;
  std::vector<double> flatness_sum(data_.planes.size(), 0.0);
  std::vector<int> on_plane(data_.planes.size(), 0);
  for (const auto& [code, point] : x_.points) {
    const ControlPoint* cp = data_.FindControl(code);
    if (!cp || !cp->unknown() || !problem->HasParameterBlock(point.data())) continue;
    FieldEstimate::Point p;
    p.code = code;
    p.xyz_mm = point;
    p.rays = rays[code];
    if (cp->on_plane) {
      const auto plane = static_cast<size_t>(cp->on_plane->plane);
      const Rigid3d world_from_plane = RigidFromPose(x_.planes[plane].data());
      p.off_nominal_mm = world_from_plane * cp->on_plane->nominal_mm - point;
      const double across = (world_from_plane.Inverse() * point).z();
      flatness_sum[plane] += across * across;
      ++on_plane[plane];
    }
    field.points.push_back(p);
  }
  for (size_t p = 0; p < data_.planes.size(); ++p) {
    FieldEstimate::Plane plane;
    plane.name = data_.planes[p];
    plane.world_from_plane = RigidFromPose(x_.planes[p].data());
    plane.points = on_plane[p];
    plane.flatness_rms_mm = on_plane[p] > 0 ? std::sqrt(flatness_sum[p] / on_plane[p]) : 0.0;
    field.planes.push_back(plane);
  }
  for (const FieldDistance& d : data_.distances) {
    const auto a = x_.points.find(d.a), b = x_.points.find(d.b);
    if (a == x_.points.end() || b == x_.points.end()) {
      result->warnings.push_back(
          fmt::format("distance {}-{}: {} is in no image used; the distance is not used",
                      FormatExternalCode(d.a), FormatExternalCode(d.b),
                      FormatExternalCode(a == x_.points.end() ? d.a : d.b)));
      continue;
    }
    field.distances.push_back({d.a, d.b, d.length_mm, d.sigma_mm, (a->second - b->second).norm()});
  }
  result->field = std::move(field);
}

void Adjuster::CollectPoses(AdjustmentResult* result) const {
  const size_t ne = data_.epochs.size();
  result->world_from_cam.assign(ne, std::vector<std::optional<Rigid3d>>(static_cast<size_t>(m_)));
  result->world_from_master.assign(ne, std::nullopt);
  for (size_t e = 0; e < ne; ++e) {
    if (rig() && epoch_used_[e])
      result->world_from_master[e] = RigidFromPose(x_.master_poses[e].data());
    for (int i = 0; i < m_; ++i) {
      const auto cam = static_cast<size_t>(i);
      if (!shot_used_[e][cam]) continue;
      if (rig()) {
        result->world_from_cam[e][cam] =
            *result->world_from_master[e] * RigidFromPose(x_.relative[cam].data());
      } else {
        result->world_from_cam[e][cam] = RigidFromPose(x_.shot_poses[e][cam].data());
      }
    }
  }
}

// σ0 from VᵀPV over the final weights, priors included.
void Adjuster::CollectSigma0(ceres::Problem* problem, AdjustmentResult* result) const {
  double vtpv = 0.0;
  for (const Observation& o : obs_) {
    if (o.robust_weight <= 0.0) continue;
    const double s = sigma_ref_ / sigma_[static_cast<size_t>(o.camera)];
    vtpv += s * s * o.robust_weight * o.residual_px.squaredNorm();
  }
  for (const CameraInterior& interior : x_.interiors) {
    VisitLensModel(interior.model, [&]<typename Lens>(LensTag<Lens>) {
      for (int k = 0; k < Lens::kNumParams; ++k) {
        if (Lens::PriorSigma(k) > 0.0)
          vtpv += std::pow(interior[k] * sigma_ref_ / Lens::PriorSigma(k), 2);
      }
    });
  }
  // An unsurveyed field's nominal positions and distances, in the weights
  // of their costs (cost.h).
  for (const auto& [code, point] : x_.points) {
    const ControlPoint* cp = data_.FindControl(code);
    if (!cp || !cp->on_plane || !problem->HasParameterBlock(point.data())) continue;
    const Rigid3d world_from_plane =
        RigidFromPose(x_.planes[static_cast<size_t>(cp->on_plane->plane)].data());
    const Eigen::Vector3d v = world_from_plane.Inverse() * point - cp->on_plane->nominal_mm;
    vtpv += std::pow(v.x() * sigma_ref_ / NominalSigmaIn(*cp), 2) +
            std::pow(v.y() * sigma_ref_ / NominalSigmaIn(*cp), 2) +
            std::pow(v.z() * sigma_ref_ / NominalSigmaAcross(*cp), 2);
  }
  for (const FieldDistance& d : data_.distances) {
    const auto a = x_.points.find(d.a), b = x_.points.find(d.b);
    if (a == x_.points.end() || b == x_.points.end()) continue;
    if (!problem->HasParameterBlock(a->second.data()) ||
        !problem->HasParameterBlock(b->second.data()))
      continue;
    vtpv += std::pow(((a->second - b->second).norm() - d.length_mm) * sigma_ref_ / d.sigma_mm, 2);
  }
  for (const auto& [code, point] : x_.points) {
    const ControlPoint* cp = data_.FindControl(code);
    // A point whose every image point was rejected is not in the problem.
    if (!cp->unknown() && cp->sigma_mm && *cp->sigma_mm > 0.0 &&
        problem->HasParameterBlock(point.data())) {
      vtpv += ((point - cp->position) * sigma_ref_ / *cp->sigma_mm).squaredNorm();
      AdjustedControlPoint a;
      a.code = code;
      a.surveyed_mm = cp->position;
      a.adjusted_mm = point;
      a.sigma_apriori_mm = *cp->sigma_mm;
      result->adjusted_control.push_back(a);
    }
  }
  result->sigma0_px = redundancy_ > 0 ? std::sqrt(vtpv / redundancy_) : kNaN;
}

void Adjuster::CollectCameras(AdjustmentResult* result) const {
  result->cameras.resize(static_cast<size_t>(m_));
  for (int i = 0; i < m_; ++i) {
    CameraAdjustment& c = result->cameras[static_cast<size_t>(i)];
    c.index = i;
    c.interior = x_.interiors[static_cast<size_t>(i)];
    c.sigma_px = sigma_[static_cast<size_t>(i)];
    c.images = images_[static_cast<size_t>(i)];
    c.interior_sigma.fill(kNaN);
    c.relative_sigma.fill(kNaN);
    if (rig()) {
      c.master_from_cam = RigidFromPose(x_.relative[static_cast<size_t>(i)].data());
      if (i == options_.master) {
        c.master_from_cam = Rigid3d();
        c.relative_sigma.setZero();
      }
    } else if (i == options_.master) {
      c.master_from_cam = Rigid3d();
    } else if (auto mean = MeanRelativeOrientation(result->world_from_cam, i, options_.master)) {
      c.master_from_cam = mean->first;
      c.spread = mean->second;
    }
  }
}

// Back-projection RMS in measured pixel coordinates, and the tallies.
void Adjuster::CollectResiduals(AdjustmentResult* result) const {
  std::vector<Eigen::Vector2d> sum(static_cast<size_t>(m_), Eigen::Vector2d::Zero());
  result->residuals.reserve(obs_.size());
  for (const Observation& o : obs_) {
    CameraAdjustment& c = result->cameras[static_cast<size_t>(o.camera)];
    Eigen::Vector2d pixel;
    const auto& wfc =
        result->world_from_cam[static_cast<size_t>(o.epoch)][static_cast<size_t>(o.camera)];
    const bool projects = ProjectToPixel(c.interior, data_.cameras[static_cast<size_t>(o.camera)],
                                         *wfc, x_.points.at(o.code), &pixel);
    result->residuals.push_back(
        {o.epoch, o.camera, o.code, o.pixel,
         projects ? Eigen::Vector2d(pixel - o.pixel) : Eigen::Vector2d::Constant(kNaN),
         o.robust_weight});
    if (o.robust_weight <= 0.0) {
      ++c.rejected;
      result->rejected.push_back({o.epoch, o.camera, o.code, o.residual_px});
      continue;
    }
    if (o.robust_weight < 1.0) ++c.downweighted;
    ++c.observations;
    const Eigen::Vector2d v = projects ? Eigen::Vector2d(pixel - o.pixel) : o.residual_px;
    sum[static_cast<size_t>(o.camera)] += v.cwiseAbs2();
  }
  for (CameraAdjustment& c : result->cameras) {
    if (c.observations == 0) continue;
    const Eigen::Vector2d ms = sum[static_cast<size_t>(c.index)] / c.observations;
    c.rms_x_px = std::sqrt(ms.x());
    c.rms_y_px = std::sqrt(ms.y());
    c.rms_xy_px = std::sqrt(ms.x() + ms.y());
  }
}

// Q's blocks (tangent space, row-major): by the Schur complement that
// eliminates the poses, else (where it declines) by Ceres's sparse QR of the
// Jacobian.
void Adjuster::CollectCovariance(ceres::Problem* problem, AdjustmentResult* result) {
  CovarianceBlock block;
  ReducedCovariance reduced;
  std::vector<double*> poses, kept;
  CovarianceUnknowns(problem, &poses, &kept);
  for (const AdjustedControlPoint& a : result->adjusted_control)
    kept.push_back(x_.points.at(a.code).data());
  // An unsurveyed field's points are eliminated instead of the poses, which
  // join the kept blocks: S is then the size of the poses and cameras
  // (some 400 for 40 epochs of 8 cameras) rather than of the points (2,700
  // for 900 markers), whose inverse took seconds and hundreds of MB. A
  // distance holds two points: its second one stays with the kept.
  std::vector<double*> eliminated = poses;
  // Each field point's place: index into `eliminated`, or -1 (kept).
  std::vector<long> field_row;
  if (result->field) {
    eliminated.clear();
    kept.insert(kept.begin(), poses.begin(), poses.end());
    std::set<uint16_t> held_back;
    for (const FieldDistance& d : data_.distances) held_back.insert(d.b);
    for (const FieldEstimate::Point& p : result->field->points) {
      double* point = x_.points.at(p.code).data();
      if (held_back.count(p.code)) {
        field_row.push_back(-1);
        kept.push_back(point);
      } else {
        field_row.push_back(static_cast<long>(eliminated.size()));
        eliminated.push_back(point);
      }
    }
    for (size_t p = 1; p < x_.planes.size(); ++p) {
      double* plane = x_.planes[p].data();
      if (problem->HasParameterBlock(plane) && !problem->IsParameterBlockConstant(plane))
        kept.push_back(plane);
    }
  }
  ceres::Covariance::Options cov_options;
  cov_options.num_threads = options_.num_threads;
  cov_options.algorithm_type = ceres::SPARSE_QR;
  ceres::Covariance covariance(cov_options);
  const ReducedCovariance::Outcome outcome =
      reduced.Compute(problem, eliminated, kept, options_.num_threads, result->field.has_value());
  if (outcome == ReducedCovariance::Outcome::kDone) {
    block = [&](const double* a, const double* b, double* out) { reduced.Get(a, b, out); };
  } else {
    if (outcome == ReducedCovariance::Outcome::kSingular ||
        !ComputeSparseCovariance(problem, *result, &covariance)) {
      result->warnings.push_back(
          "the normal matrix is rank deficient (degenerate geometry): no standard deviations");
      return;
    }
    block = [&](const double* a, const double* b, double* out) {
      covariance.GetCovarianceBlockInTangentSpace(a, b, out);
    };
  }
  result->covariance_ok = true;
  const double s0sq = result->sigma0_px * result->sigma0_px;
  for (int i = 0; i < m_; ++i) {
    CameraAdjustment& c = result->cameras[static_cast<size_t>(i)];
    c.covariance.setZero();
    std::vector<int> free;
    InteriorCovariance(problem, i, block, s0sq, &c, &free);
    if (rig() && i != options_.master) RelativeCovariance(i, block, s0sq, free, &c);
  }
  for (AdjustedControlPoint& a : result->adjusted_control) {
    const double* point = x_.points.at(a.code).data();
    Eigen::Matrix<double, 3, 3, Eigen::RowMajor> q;
    block(point, point, q.data());
    for (int k = 0; k < 3; ++k) a.sigma_mm(k) = std::sqrt(std::max(q(k, k), 0.0) * s0sq);
  }
  if (result->field && outcome == ReducedCovariance::Outcome::kDone) {
    // In the object frame the points' covariance carries the frame's own
    // uncertainty; the σ stated are those of the field's shape
    // (free_network.h), and the scale's apart.
    FieldEstimate& field = *result->field;
    std::vector<Eigen::Vector3d> xyz;
    std::vector<size_t> rows_e;
    std::vector<const double*> rows_k;
    for (size_t i = 0; i < field.points.size(); ++i) {
      xyz.push_back(field.points[i].xyz_mm);
      if (field_row[i] >= 0)
        rows_e.push_back(static_cast<size_t>(field_row[i]));
      else
        rows_k.push_back(x_.points.at(field.points[i].code).data());
    }
    // Rows in the field's order <-> eliminated rows first, then the kept.
    std::vector<Eigen::Index> order;
    for (size_t i = 0; i < field.points.size(); ++i)
      if (field_row[i] >= 0) order.push_back(static_cast<Eigen::Index>(i));
    for (size_t i = 0; i < field.points.size(); ++i)
      if (field_row[i] < 0) order.push_back(static_cast<Eigen::Index>(i));
    PointCovariance q;
    q.block = [&](size_t i) -> Eigen::Matrix3d {
      if (field_row[i] >= 0) return reduced.GetEliminated(static_cast<size_t>(field_row[i])) * s0sq;
      Eigen::Matrix<double, 3, 3, Eigen::RowMajor> b;
      const double* point = x_.points.at(field.points[i].code).data();
      block(point, point, b.data());
      return b * s0sq;
    };
    q.times = [&](const Eigen::MatrixXd& x) -> Eigen::MatrixXd {
      Eigen::MatrixXd permuted(x.rows(), x.cols());
      for (size_t r = 0; r < order.size(); ++r)
        permuted.middleRows<3>(3 * static_cast<Eigen::Index>(r)) = x.middleRows<3>(3 * order[r]);
      const Eigen::MatrixXd y = reduced.Times(rows_e, rows_k, permuted);
      Eigen::MatrixXd out(x.rows(), x.cols());
      for (size_t r = 0; r < order.size(); ++r)
        out.middleRows<3>(3 * order[r]) = y.middleRows<3>(3 * static_cast<Eigen::Index>(r)) * s0sq;
      return out;
    };
    const FreeNetworkCovariance free = FreeNetworkPointCovariance(xyz, q);
    for (size_t i = 0; i < field.points.size(); ++i) {
      for (int k = 0; k < 3; ++k)
        field.points[i].sigma_mm(k) = std::sqrt(std::max(free.points[i](k, k), 0.0));
    }
    field.scale_sigma_ppm = 1e6 * std::sqrt(std::max(free.datum(6, 6), 0.0));
  }
}

// The exterior orientations in the problem, and the camera blocks (free
// interiors, relative orientations) whose covariance is wanted.
void Adjuster::CovarianceUnknowns(ceres::Problem* problem, std::vector<double*>* poses,
                                  std::vector<double*>* cameras) {
  for (size_t e = 0; e < data_.epochs.size(); ++e) {
    if (rig()) {
      if (problem->HasParameterBlock(x_.master_poses[e].data()))
        poses->push_back(x_.master_poses[e].data());
    } else {
      for (int i = 0; i < m_; ++i) {
        double* pose = x_.shot_poses[e][static_cast<size_t>(i)].data();
        if (problem->HasParameterBlock(pose)) poses->push_back(pose);
      }
    }
  }
  for (int i = 0; i < m_; ++i) {
    double* interior = x_.interiors[static_cast<size_t>(i)].data();
    if (!problem->IsParameterBlockConstant(interior)) cameras->push_back(interior);
    if (rig() && i != options_.master)
      cameras->push_back(x_.relative[static_cast<size_t>(i)].data());
  }
}

// Ceres's sparse QR of the blocks the result reports; false when the normal
// matrix is rank deficient.
bool Adjuster::ComputeSparseCovariance(ceres::Problem* problem, const AdjustmentResult& result,
                                       ceres::Covariance* covariance) {
  std::vector<std::pair<const double*, const double*>> blocks;
  for (int i = 0; i < m_; ++i) {
    const double* interior = x_.interiors[static_cast<size_t>(i)].data();
    const bool free_interior = !problem->IsParameterBlockConstant(interior);
    if (free_interior) blocks.emplace_back(interior, interior);
    if (rig() && i != options_.master) {
      const double* rel = x_.relative[static_cast<size_t>(i)].data();
      blocks.emplace_back(rel, rel);
      if (free_interior) blocks.emplace_back(interior, rel);
    }
  }
  for (const AdjustedControlPoint& a : result.adjusted_control) {
    const double* point = x_.points.at(a.code).data();
    blocks.emplace_back(point, point);
  }
  return covariance->Compute(blocks, problem);
}

void Adjuster::InteriorCovariance(ceres::Problem* problem, int i, const CovarianceBlock& block,
                                  double s0sq, CameraAdjustment* c, std::vector<int>* free) {
  const double* interior = x_.interiors[static_cast<size_t>(i)].data();
  if (problem->IsParameterBlockConstant(interior)) {
    c->interior_sigma.fill(0.0);
    return;
  }
  // With parameters held fixed, the tangent space is the free ones; the
  // covariance is read there and scattered into the model's n x n (zeros
  // for fixed). (Reading it in ambient space would multiply by the
  // manifold's Jacobian inside Ceres.)
  const int n = x_.interiors[static_cast<size_t>(i)].size();
  for (int k = 0; k < n; ++k) {
    if (!options_.IsFixed(i, k)) free->push_back(k);
  }
  const auto nf = static_cast<Eigen::Index>(free->size());
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> qt(nf, nf);
  block(interior, interior, qt.data());
  InteriorMatrix q = InteriorMatrix::Zero();
  for (Eigen::Index a = 0; a < nf; ++a) {
    for (Eigen::Index b = 0; b < nf; ++b)
      q((*free)[static_cast<size_t>(a)], (*free)[static_cast<size_t>(b)]) = qt(a, b);
  }
  for (int k = 0; k < n; ++k) {
    c->interior_sigma[static_cast<size_t>(k)] = std::sqrt(std::max(q(k, k), 0.0) * s0sq);
  }
  c->covariance.topLeftCorner<kMaxInteriorParams, kMaxInteriorParams>() = q * s0sq;
  for (int a = 0; a < n; ++a) {
    for (int b = 0; b < n; ++b) {
      const double d = std::sqrt(q(a, a) * q(b, b));
      c->interior_correlation(a, b) = a == b ? 1.0 : (d > 0.0 ? q(a, b) / d : 0.0);
    }
  }
}

void Adjuster::RelativeCovariance(int i, const CovarianceBlock& block, double s0sq,
                                  const std::vector<int>& free, CameraAdjustment* c) {
  const double* interior = x_.interiors[static_cast<size_t>(i)].data();
  const double* rel = x_.relative[static_cast<size_t>(i)].data();
  Eigen::Matrix<double, 6, 6, Eigen::RowMajor> q;
  block(rel, rel, q.data());
  c->covariance.bottomRightCorner<6, 6>() = q * s0sq;
  if (!free.empty()) {
    const auto nf = static_cast<Eigen::Index>(free.size());
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> cross(nf, 6);
    block(interior, rel, cross.data());
    for (Eigen::Index a = 0; a < nf; ++a) {
      for (int b = 0; b < 6; ++b) {
        const double v = cross(a, b) * s0sq;
        c->covariance(free[static_cast<size_t>(a)], kMaxInteriorParams + b) = v;
        c->covariance(kMaxInteriorParams + b, free[static_cast<size_t>(a)]) = v;
      }
    }
  }
  const Eigen::Matrix3d j = AnglesJacobian(Eigen::Vector3d(rel[0], rel[1], rel[2]));
  const Eigen::Matrix3d angles = j * q.topLeftCorner<3, 3>() * j.transpose();
  for (int k = 0; k < 3; ++k) {
    c->relative_sigma(k) = std::sqrt(std::max(q(3 + k, 3 + k), 0.0) * s0sq);
    c->relative_sigma(3 + k) = std::sqrt(std::max(angles(k, k), 0.0) * s0sq);
  }
}

}  // namespace rigcal::adjust_internal
