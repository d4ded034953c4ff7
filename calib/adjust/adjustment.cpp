#include "calib/adjust/adjustment.h"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Sparse>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <sstream>

#include "calib/adjust/cost.h"
#include "calib/adjust/quiet_logging.h"
#include "calib/adjust/rotation_average.h"
#include "calib/model/rotation.h"

namespace rigcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The condition number (scaled, orientations eliminated) of a camera's
// interior beyond which it is refused as undetermined, and beyond which it is
// warned about. A well-spread set of images of the field stays in the tens
// to hundreds; one image of one plane reaches 1e8 and more.
constexpr double kSingularCondition = 1e8;
constexpr double kPoorCondition = 1e5;
// A camera whose image points still miss by this much (RMS) after the
// adjustment was not solved, whatever the solver says: a gross error the
// robust weighting could not isolate, or a start in the wrong place.
constexpr double kMaxPlausibleRmsPx = 10.0;
// Initial trust region radii of the first solve and of the later, warm
// started ones (Run).
constexpr double kFirstTrustRegionRadius = 1e6;
constexpr double kWarmTrustRegionRadius = 1e8;

// One image point taking part in the adjustment.
struct Observation {
  int epoch = 0;
  int camera = 0;
  uint16_t code = 0;
  Eigen::Vector2d pixel;
  Eigen::Vector2d mm;
  double robust_weight = 1.0;  // 0 = rejected
  Eigen::Vector2d residual_px = Eigen::Vector2d::Zero();
};

// The unknowns, in the blocks cost.h describes.
struct Unknowns {
  std::vector<CameraInterior> interiors;
  std::vector<std::vector<std::array<double, kPoseSize>>> shot_poses;  // [epoch][camera], method A
  std::vector<std::array<double, kPoseSize>> master_poses;             // [epoch], method B
  std::vector<std::array<double, kPoseSize>> relative;                 // [camera], method B
  std::map<uint16_t, Eigen::Vector3d> points;
};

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

// The covariance of the interior and relative orientations (the "camera"
// blocks) by the Schur complement: the exterior orientations (one pose
// block in every residual) are eliminated from the normal matrix N = JᵀJ,
// S = N_cc - N_cp N_pp⁻¹ N_pc, and S⁻¹ is the camera block of N⁻¹. A small
// dense matrix instead of the sparse QR of the whole Jacobian, many times
// faster; as accurate while S is well conditioned (columns scaled to unit
// diagonal, reciprocal condition above kMinReciprocalCondition). Compute
// declines otherwise, and where other unknowns take part (a residual with
// no pose or two, a block of another size): the caller then falls back to
// Ceres's sparse QR.
class ReducedCovariance {
 public:
  static constexpr double kMinReciprocalCondition = 1e-9;

  bool Compute(ceres::Problem* problem, const std::vector<double*>& poses,
               const std::vector<double*>& cameras, int num_threads);
  // The block of blocks a and b (cameras), tangent space, row-major.
  void Get(const double* a, const double* b, double* out) const;

 private:
  std::map<const double*, std::pair<int, int>> offset_;  // camera block: column, tangent size
  Eigen::MatrixXd q_;
};

bool ReducedCovariance::Compute(ceres::Problem* problem, const std::vector<double*>& poses,
                                const std::vector<double*>& cameras, int num_threads) {
  // Column of the Jacobian -> (pose index, its column) or (-1, camera column).
  std::vector<int> col_pose, col_local;
  for (size_t k = 0; k < poses.size(); ++k) {
    if (problem->ParameterBlockTangentSize(poses[k]) != kPoseSize) return false;
    for (int j = 0; j < kPoseSize; ++j) {
      col_pose.push_back(static_cast<int>(k));
      col_local.push_back(j);
    }
  }
  int nc = 0;
  for (double* c : cameras) {
    const int t = problem->ParameterBlockTangentSize(c);
    offset_[c] = {nc, t};
    for (int j = 0; j < t; ++j) {
      col_pose.push_back(-1);
      col_local.push_back(nc + j);
    }
    nc += t;
  }
  std::vector<double*> blocks = poses;
  blocks.insert(blocks.end(), cameras.begin(), cameras.end());
  ceres::Problem::EvaluateOptions evaluate;
  evaluate.parameter_blocks = blocks;
  evaluate.num_threads = num_threads;
  ceres::CRSMatrix jacobian;
  if (!problem->Evaluate(evaluate, nullptr, nullptr, nullptr, &jacobian)) return false;
  if (jacobian.num_cols != static_cast<int>(col_pose.size())) return false;

  using Matrix6d = Eigen::Matrix<double, kPoseSize, kPoseSize>;
  using Vector6d = Eigen::Matrix<double, kPoseSize, 1>;
  std::vector<Matrix6d> npp(poses.size(), Matrix6d::Zero());
  std::vector<Eigen::Matrix<double, kPoseSize, Eigen::Dynamic>> npc(
      poses.size(), Eigen::Matrix<double, kPoseSize, Eigen::Dynamic>::Zero(kPoseSize, nc));
  Eigen::MatrixXd ncc = Eigen::MatrixXd::Zero(nc, nc);
  std::vector<std::pair<int, double>> row_c;
  for (int r = 0; r < jacobian.num_rows; ++r) {
    Vector6d row_p = Vector6d::Zero();
    int pose = -1;
    row_c.clear();
    for (int k = jacobian.rows[static_cast<size_t>(r)];
         k < jacobian.rows[static_cast<size_t>(r) + 1]; ++k) {
      const auto col = static_cast<size_t>(jacobian.cols[static_cast<size_t>(k)]);
      const double v = jacobian.values[static_cast<size_t>(k)];
      if (col_pose[col] >= 0) {
        if (pose >= 0 && pose != col_pose[col]) return false;
        pose = col_pose[col];
        row_p(col_local[col]) = v;
      } else {
        row_c.emplace_back(col_local[col], v);
      }
    }
    if (pose < 0) return false;
    for (const auto& [a, va] : row_c) {
      for (const auto& [b, vb] : row_c) ncc(a, b) += va * vb;
    }
    npp[static_cast<size_t>(pose)] += row_p * row_p.transpose();
    for (const auto& [a, va] : row_c) npc[static_cast<size_t>(pose)].col(a) += row_p * va;
  }
  for (size_t k = 0; k < poses.size(); ++k) {
    const Eigen::LLT<Matrix6d> llt(npp[k]);
    if (llt.info() != Eigen::Success) return false;
    ncc -= npc[k].transpose() * llt.solve(npc[k]);
  }
  const Eigen::VectorXd diagonal = ncc.diagonal();
  if (!(diagonal.minCoeff() > 0.0)) return false;
  const Eigen::VectorXd scale = diagonal.cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd scaled = scale.asDiagonal() * ncc * scale.asDiagonal();
  const Eigen::LLT<Eigen::MatrixXd> llt(scaled);
  if (llt.info() != Eigen::Success || !(llt.rcond() > kMinReciprocalCondition)) return false;
  q_ = scale.asDiagonal() * llt.solve(Eigen::MatrixXd::Identity(nc, nc)) * scale.asDiagonal();
  return true;
}

void ReducedCovariance::Get(const double* a, const double* b, double* out) const {
  const auto [ra, ta] = offset_.at(a);
  const auto [rb, tb] = offset_.at(b);
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(out, ta, tb) =
      q_.block(ra, rb, ta, tb);
}

class Adjuster {
 public:
  Adjuster(const CalibrationData& data, const InitialState& start, const AdjustmentOptions& options)
      : data_(data), start_(start), options_(options), m_(data.num_cameras()) {}

  Expected<AdjustmentResult> Run();

 private:
  bool rig() const { return options_.method == Method::kRig; }
  Status Setup();
  double* PoseOf(const Observation& o);
  // A problem of the current weights, with `loss` (or none) on every image
  // point; the problem does not own it.
  std::unique_ptr<ceres::Problem> Build(ceres::LossFunction* loss);
  Status CheckDetermined(ceres::Problem* problem, std::vector<std::string>* warnings);
  void ComputeResiduals();
  bool Reweight(const std::vector<double>& sigma_before);
  void Collect(ceres::Problem* problem, AdjustmentResult* result);

  const CalibrationData& data_;
  const InitialState& start_;
  const AdjustmentOptions& options_;
  const int m_;
  std::vector<Observation> obs_;
  Unknowns x_;
  std::vector<double> sigma_;  // per camera, px
  double sigma_ref_ = 1.0;
  int redundancy_ = 0;  // T
  int equations_ = 0;   // n
  int unknowns_ = 0;    // h
  std::vector<bool> epoch_used_;
  std::vector<std::vector<bool>> shot_used_;
  // Per camera, from the last Build: its image residual blocks and equations.
  std::vector<std::vector<ceres::ResidualBlockId>> camera_blocks_;
  std::vector<int> camera_equations_;
  std::vector<int> images_;
  // The rotations of the pose blocks at the point being evaluated, shared
  // by the image points' costs (cost.h); it outlives the problems.
  PoseFrames frames_;
};

Status Adjuster::Setup() {
  const size_t ne = data_.epochs.size();
  x_.interiors = start_.interiors;
  x_.shot_poses.assign(ne, std::vector<std::array<double, kPoseSize>>(static_cast<size_t>(m_)));
  x_.master_poses.assign(ne, {});
  x_.relative.assign(static_cast<size_t>(m_), {});
  epoch_used_.assign(ne, false);
  shot_used_.assign(ne, std::vector<bool>(static_cast<size_t>(m_), false));
  images_.assign(static_cast<size_t>(m_), 0);

  for (size_t e = 0; e < ne; ++e) {
    const ObservedEpoch& epoch = data_.epochs[e];
    for (const Shot& shot : epoch.shots) {
      const auto cam = static_cast<size_t>(shot.camera);
      const auto& pose = start_.world_from_cam.at(e).at(cam);
      if (!pose) continue;  // left out by the initialisation (warned there)
      if (rig() && !start_.world_from_master[e]) continue;
      shot_used_[e][cam] = true;
      epoch_used_[e] = true;
      ++images_[cam];
      PoseFromRigid(*pose, x_.shot_poses[e][cam].data());
      const ImageGeometry& g = data_.cameras[cam];
      for (const ImagePoint& p : shot.points) {
        const ControlPoint* cp = data_.FindControl(p.code);
        if (!cp) continue;
        Observation o;
        o.epoch = static_cast<int>(e);
        o.camera = shot.camera;
        o.code = p.code;
        o.pixel = p.pixel;
        ImagePlaneFromPixel(g, p.pixel.x(), p.pixel.y(), &o.mm.x(), &o.mm.y());
        obs_.push_back(o);
        x_.points.emplace(p.code, cp->position);
      }
    }
    if (rig() && epoch_used_[e])
      PoseFromRigid(*start_.world_from_master[e], x_.master_poses[e].data());
  }
  for (int i = 0; i < m_; ++i) {
    if (images_[static_cast<size_t>(i)] == 0) {
      return MakeError("camera " + std::to_string(i) + " has no usable image in the adjustment");
    }
    if (rig()) {
      const auto& rel = start_.master_from_cam[static_cast<size_t>(i)];
      if (!rel) {
        return MakeError("camera " + std::to_string(i) +
                         " never sees the field in an epoch together with the rest of the rig; "
                         "method B cannot relate it to the master");
      }
      PoseFromRigid(*rel, x_.relative[static_cast<size_t>(i)].data());
    }
  }
  sigma_.assign(static_cast<size_t>(m_), 1.0);
  return OkStatus();
}

double* Adjuster::PoseOf(const Observation& o) {
  if (rig()) return x_.master_poses[static_cast<size_t>(o.epoch)].data();
  return x_.shot_poses[static_cast<size_t>(o.epoch)][static_cast<size_t>(o.camera)].data();
}

std::unique_ptr<ceres::Problem> Adjuster::Build(ceres::LossFunction* loss) {
  ceres::Problem::Options problem_options;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.evaluation_callback = &frames_;
  auto problem = std::make_unique<ceres::Problem>(problem_options);
  std::map<uint16_t, bool> point_added;
  int weighted_points = 0;
  equations_ = 0;
  camera_blocks_.assign(static_cast<size_t>(m_), {});
  camera_equations_.assign(static_cast<size_t>(m_), 0);
  for (const Observation& o : obs_) {
    if (o.robust_weight <= 0.0) continue;
    const auto cam = static_cast<size_t>(o.camera);
    const double p = (sigma_ref_ / sigma_[cam]) * (sigma_ref_ / sigma_[cam]) * o.robust_weight;
    const double scale = std::sqrt(p) / data_.cameras[cam].pixel_size_mm;
    const ControlPoint* cp = data_.FindControl(o.code);
    const bool weighted = cp->sigma_mm && *cp->sigma_mm > 0.0;
    const bool slave = rig() && o.camera != options_.master;
    double* interior = x_.interiors[cam].data();
    ceres::ResidualBlockId id = nullptr;
    if (weighted) {
      double* point = x_.points.at(o.code).data();
      if (slave) {
        id = problem->AddResidualBlock(SlaveCost::Create(o.mm, scale), loss, interior, PoseOf(o),
                                       x_.relative[cam].data(), point);
      } else {
        id = problem->AddResidualBlock(ShotCost::Create(o.mm, scale), loss, interior, PoseOf(o),
                                       point);
      }
      if (!point_added[o.code]) {
        point_added[o.code] = true;
        problem->AddResidualBlock(
            ControlPointPrior::Create(cp->position, *cp->sigma_mm / sigma_ref_), nullptr, point);
        equations_ += 3;
        ++weighted_points;
      }
    } else if (slave) {
      id = problem->AddResidualBlock(
          new FixedPointSlaveFrameCost(o.mm, scale, cp->position, frames_.Of(PoseOf(o)),
                                       frames_.Of(x_.relative[cam].data())),
          loss, interior, PoseOf(o), x_.relative[cam].data());
    } else {
      id = problem->AddResidualBlock(
          new FixedPointShotFrameCost(o.mm, scale, cp->position, frames_.Of(PoseOf(o))), loss,
          interior, PoseOf(o));
    }
    equations_ += 2;
    camera_blocks_[cam].push_back(id);
    camera_equations_[cam] += 2;
  }
  int free_interior = 0;
  for (int i = 0; i < m_; ++i) {
    double* block = x_.interiors[static_cast<size_t>(i)].data();
    if (!problem->HasParameterBlock(block)) continue;
    std::vector<int> fixed;
    for (int k = 0; k < kNumInteriorParams; ++k) {
      if (options_.IsFixed(i, k)) fixed.push_back(k);
    }
    free_interior += kNumInteriorParams - static_cast<int>(fixed.size());
    if (static_cast<int>(fixed.size()) == kNumInteriorParams) {
      problem->SetParameterBlockConstant(block);
    } else if (!fixed.empty()) {
      problem->SetManifold(block, new ceres::SubsetManifold(kNumInteriorParams, fixed));
    }
  }
  int poses = 0;
  for (size_t e = 0; e < data_.epochs.size(); ++e) {
    if (rig()) {
      poses += problem->HasParameterBlock(x_.master_poses[e].data());
    } else {
      for (int i = 0; i < m_; ++i) {
        poses += problem->HasParameterBlock(x_.shot_poses[e][static_cast<size_t>(i)].data());
      }
    }
  }
  unknowns_ = free_interior + kPoseSize * poses + 3 * weighted_points;
  if (rig()) unknowns_ += kPoseSize * (m_ - 1);
  redundancy_ = equations_ - unknowns_;
  return problem;
}

// Whether each camera's own unknowns are determined by its own images: the
// observation equations against its interior (and its exterior orientations
// in method A, its relative orientation in method B; the rig's epoch poses
// are shared and held), and the condition of its interior once those
// orientations are eliminated (the Schur complement of the normal matrix,
// columns scaled to unit diagonal). One image of a handful of points fits
// "perfectly" with a meaningless focal length; this says so, naming the
// camera, instead of reporting success.
Status Adjuster::CheckDetermined(ceres::Problem* problem, std::vector<std::string>* warnings) {
  for (int i = 0; i < m_; ++i) {
    const auto cam = static_cast<size_t>(i);
    double* interior = x_.interiors[cam].data();
    if (!problem->HasParameterBlock(interior) || problem->IsParameterBlockConstant(interior))
      continue;
    int free = 0;
    for (int k = 0; k < kNumInteriorParams; ++k) free += !options_.IsFixed(i, k);
    std::vector<double*> blocks = {interior};
    if (rig()) {
      if (i != options_.master) blocks.push_back(x_.relative[cam].data());
    } else {
      for (size_t e = 0; e < data_.epochs.size(); ++e) {
        double* pose = x_.shot_poses[e][cam].data();
        if (shot_used_[e][cam] && problem->HasParameterBlock(pose)) blocks.push_back(pose);
      }
    }
    const int own = free + kPoseSize * static_cast<int>(blocks.size() - 1);
    const int equations = camera_equations_[cam];
    const std::string counts = fmt::format(
        "{} observation equations ({} image points in {} images) for {} unknowns of its own ({} "
        "interior{})",
        equations, equations / 2, images_[cam], own, free,
        rig() ? (i != options_.master ? ", 6 relative" : "")
              : fmt::format(", {} exterior", own - free));
    if (equations - own < free) {
      return MakeError(fmt::format(
          "camera {}: its interior is not determined by its images ({}: at least {} more "
          "needed); give it more images or markers, or hold parameters fixed (--fix)",
          i, counts, free - (equations - own)));
    }
    ceres::Problem::EvaluateOptions evaluate;
    evaluate.parameter_blocks = blocks;
    evaluate.residual_blocks = camera_blocks_[cam];
    evaluate.apply_loss_function = false;
    evaluate.num_threads = options_.num_threads;
    ceres::CRSMatrix crs;
    if (!problem->Evaluate(evaluate, nullptr, nullptr, nullptr, &crs)) continue;
    std::vector<Eigen::Triplet<double>> triplets;
    for (int r = 0; r < crs.num_rows; ++r) {
      for (int k = crs.rows[static_cast<size_t>(r)]; k < crs.rows[static_cast<size_t>(r) + 1];
           ++k) {
        triplets.emplace_back(r, crs.cols[static_cast<size_t>(k)],
                              crs.values[static_cast<size_t>(k)]);
      }
    }
    Eigen::SparseMatrix<double> j(crs.num_rows, crs.num_cols);
    j.setFromTriplets(triplets.begin(), triplets.end());
    const Eigen::MatrixXd n = Eigen::MatrixXd(j.transpose() * j);
    // The interior's columns come first, in the tangent space (free ones).
    const Eigen::MatrixXd nii = n.topLeftCorner(free, free);
    Eigen::MatrixXd reduced = nii;
    if (n.cols() > free) {
      const Eigen::MatrixXd nip = n.topRightCorner(free, n.cols() - free);
      const Eigen::MatrixXd npp = n.bottomRightCorner(n.cols() - free, n.cols() - free);
      reduced = nii - nip * npp.ldlt().solve(nip.transpose());
    }
    const Eigen::VectorXd d = reduced.diagonal().cwiseMax(0.0).cwiseSqrt();
    double condition = std::numeric_limits<double>::infinity();
    if (d.minCoeff() > 0.0) {
      const Eigen::VectorXd inv = d.cwiseInverse();
      const Eigen::MatrixXd scaled = inv.asDiagonal() * reduced * inv.asDiagonal();
      const Eigen::VectorXd lambda =
          Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(scaled).eigenvalues();
      if (lambda(0) > 0.0) condition = std::sqrt(lambda(lambda.size() - 1) / lambda(0));
    }
    if (!(condition < kSingularCondition)) {
      return MakeError(fmt::format(
          "camera {}: its interior is not determined by its images (condition number {:.1e} of "
          "its {} free interior parameters; {}); give it more images from other directions, or "
          "hold parameters fixed (--fix)",
          i, condition, free, counts));
    }
    if (condition > kPoorCondition) {
      warnings->push_back(fmt::format(
          "camera {}: interior poorly determined (condition number {:.1e} of its {} free interior "
          "parameters; {}): its values and sigmas are unreliable; give it more images from other "
          "directions, or hold parameters fixed (--fix)",
          i, condition, free, counts));
    }
  }
  return OkStatus();
}

void Adjuster::ComputeResiduals() {
  for (Observation& o : obs_) {
    const auto cam = static_cast<size_t>(o.camera);
    const CollinearityResidual res{o.mm, 1.0 / data_.cameras[cam].pixel_size_mm};
    Rigid3d world_from_cam = RigidFromPose(PoseOf(o));
    if (rig() && o.camera != options_.master) {
      world_from_cam = world_from_cam * RigidFromPose(x_.relative[cam].data());
    }
    double r[2];
    if (res(x_.interiors[cam].data(), world_from_cam, x_.points.at(o.code), r)) {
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
  for (int i = 0; i < m_; ++i) {
    const auto cam = static_cast<size_t>(i);
    const double s = count[cam] > 0 ? std::sqrt(sum[cam] / (count[cam] * share)) : pooled;
    sigma_[cam] = std::max(options_.variance_components ? s : pooled, 1e-6);
  }
  sigma_ref_ = std::max(pooled, 1e-6);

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
  return !changed;
}

void Adjuster::Collect(ceres::Problem* problem, AdjustmentResult* result) {
  result->method = options_.method;
  result->master = options_.master;
  result->observations = equations_;
  result->unknowns = unknowns_;
  result->dof = redundancy_;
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

  // σ0 from VᵀPV over the final weights, priors included.
  double vtpv = 0.0;
  for (const Observation& o : obs_) {
    if (o.robust_weight <= 0.0) continue;
    const double s = sigma_ref_ / sigma_[static_cast<size_t>(o.camera)];
    vtpv += s * s * o.robust_weight * o.residual_px.squaredNorm();
  }
  for (const auto& [code, point] : x_.points) {
    const ControlPoint* cp = data_.FindControl(code);
    // A point whose every image point was rejected is not in the problem.
    if (cp->sigma_mm && *cp->sigma_mm > 0.0 && problem->HasParameterBlock(point.data())) {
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

  // Back-projection RMS in measured pixel coordinates, and the tallies.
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

  if (!options_.compute_covariance || redundancy_ <= 0) return;
  // Q's blocks (tangent space, row-major): by the Schur complement where
  // the poses are the only other unknowns, else (or where it declines) by
  // Ceres's sparse QR of the Jacobian.
  std::function<void(const double*, const double*, double*)> block;
  ReducedCovariance reduced;
  std::vector<double*> poses, cameras;
  for (size_t e = 0; e < data_.epochs.size(); ++e) {
    if (rig()) {
      if (problem->HasParameterBlock(x_.master_poses[e].data()))
        poses.push_back(x_.master_poses[e].data());
    } else {
      for (int i = 0; i < m_; ++i) {
        double* pose = x_.shot_poses[e][static_cast<size_t>(i)].data();
        if (problem->HasParameterBlock(pose)) poses.push_back(pose);
      }
    }
  }
  for (int i = 0; i < m_; ++i) {
    double* interior = x_.interiors[static_cast<size_t>(i)].data();
    if (!problem->IsParameterBlockConstant(interior)) cameras.push_back(interior);
    if (rig() && i != options_.master)
      cameras.push_back(x_.relative[static_cast<size_t>(i)].data());
  }
  ceres::Covariance::Options cov_options;
  cov_options.num_threads = options_.num_threads;
  cov_options.algorithm_type = ceres::SPARSE_QR;
  ceres::Covariance covariance(cov_options);
  if (result->adjusted_control.empty() &&
      reduced.Compute(problem, poses, cameras, options_.num_threads)) {
    block = [&](const double* a, const double* b, double* out) { reduced.Get(a, b, out); };
  } else {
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
    for (const AdjustedControlPoint& a : result->adjusted_control) {
      const double* point = x_.points.at(a.code).data();
      blocks.emplace_back(point, point);
    }
    if (!covariance.Compute(blocks, problem)) {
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
    const double* interior = x_.interiors[static_cast<size_t>(i)].data();
    c.covariance.setZero();
    std::vector<int> free;
    if (problem->IsParameterBlockConstant(interior)) {
      c.interior_sigma.fill(0.0);
    } else {
      // With parameters held fixed, the tangent space is the free ones; the
      // covariance is read there and scattered into 9x9 (zeros for fixed).
      // (Reading it in ambient space would multiply by the manifold's
      // Jacobian inside Ceres.)
      for (int k = 0; k < kNumInteriorParams; ++k) {
        if (!options_.IsFixed(i, k)) free.push_back(k);
      }
      const auto nf = static_cast<Eigen::Index>(free.size());
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> qt(nf, nf);
      block(interior, interior, qt.data());
      Eigen::Matrix<double, 9, 9, Eigen::RowMajor> q =
          Eigen::Matrix<double, 9, 9, Eigen::RowMajor>::Zero();
      for (Eigen::Index a = 0; a < nf; ++a) {
        for (Eigen::Index b = 0; b < nf; ++b)
          q(free[static_cast<size_t>(a)], free[static_cast<size_t>(b)]) = qt(a, b);
      }
      for (int k = 0; k < kNumInteriorParams; ++k) {
        c.interior_sigma[static_cast<size_t>(k)] = std::sqrt(std::max(q(k, k), 0.0) * s0sq);
      }
      c.covariance.topLeftCorner<9, 9>() = q * s0sq;
      for (int a = 0; a < 9; ++a) {
        for (int b = 0; b < 9; ++b) {
          const double d = std::sqrt(q(a, a) * q(b, b));
          c.interior_correlation(a, b) = a == b ? 1.0 : (d > 0.0 ? q(a, b) / d : 0.0);
        }
      }
    }
    if (rig() && i != options_.master) {
      const double* rel = x_.relative[static_cast<size_t>(i)].data();
      Eigen::Matrix<double, 6, 6, Eigen::RowMajor> q;
      block(rel, rel, q.data());
      c.covariance.bottomRightCorner<6, 6>() = q * s0sq;
      if (!free.empty()) {
        const auto nf = static_cast<Eigen::Index>(free.size());
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> cross(nf, 6);
        block(interior, rel, cross.data());
        for (Eigen::Index a = 0; a < nf; ++a) {
          for (int b = 0; b < 6; ++b) {
            const double v = cross(a, b) * s0sq;
            c.covariance(free[static_cast<size_t>(a)], 9 + b) = v;
            c.covariance(9 + b, free[static_cast<size_t>(a)]) = v;
          }
        }
      }
      const Eigen::Matrix3d j = AnglesJacobian(Eigen::Vector3d(rel[0], rel[1], rel[2]));
      const Eigen::Matrix3d angles = j * q.topLeftCorner<3, 3>() * j.transpose();
      for (int k = 0; k < 3; ++k) {
        c.relative_sigma(k) = std::sqrt(std::max(q(3 + k, 3 + k), 0.0) * s0sq);
        c.relative_sigma(3 + k) = std::sqrt(std::max(angles(k, k), 0.0) * s0sq);
      }
    }
  }
  for (AdjustedControlPoint& a : result->adjusted_control) {
    const double* point = x_.points.at(a.code).data();
    Eigen::Matrix<double, 3, 3, Eigen::RowMajor> q;
    block(point, point, q.data());
    for (int k = 0; k < 3; ++k) a.sigma_mm(k) = std::sqrt(std::max(q(k, k), 0.0) * s0sq);
  }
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
      problem = Build(nullptr);
      if (const Status s = solve(); !s.ok()) return s.failure();
      ComputeResiduals();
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

}  // namespace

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
  if (const Status s = ValidateLoss(loss, loss_scale, "adjustment"); !s.ok()) return s;
  return ValidateTolerances(function_tolerance, gradient_tolerance, parameter_tolerance,
                            "adjustment");
}

AdjustmentResult::Correlation AdjustmentResult::LargestInteriorCorrelation() const {
  Correlation best;
  for (const CameraAdjustment& c : cameras) {
    for (int a = 0; a < 9; ++a) {
      for (int b = a + 1; b < 9; ++b) {
        const double v = c.interior_correlation(a, b);
        if (std::abs(v) > std::abs(best.value)) best = {c.index, a, b, v};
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
// is `q` times smaller (x_to = q x_from): x0, y0, f scale with q, k1 with
// q^-2, k2 with q^-4, p1, p2 with q^-1; b1, b2 are ratios. σ alike.
template <typename Values>
void RescaleInterior(double q, Values* v) {
  static constexpr std::array<double, kNumInteriorParams> kPower = {1, 1, 1, -2, -4, -1, -1, 0, 0};
  for (int k = 0; k < kNumInteriorParams; ++k)
    (*v)[k] *= std::pow(q, kPower[static_cast<size_t>(k)]);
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
    RescaleInterior(q[i], &working_start.interiors[i]);
  }
  auto result = Adjuster(working, working_start, options).Run();
  if (!result.ok()) return result;
  for (CameraAdjustment& c : result->cameras) {
    const double back = 1.0 / q[static_cast<size_t>(c.index)];
    RescaleInterior(back, &c.interior);
    RescaleInterior(back, &c.interior_sigma);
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
