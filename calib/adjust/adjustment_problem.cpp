// SPDX-License-Identifier: Apache-2.0
// The adjustment's problem: the observations and unknowns from the start
// (Setup), the Ceres problem of the current weights (Build) and whether each
// camera's unknowns are determined by its images (CheckDetermined).

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Sparse>

#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "calib/adjust/adjuster.h"
#include "calib/adjust/cost.h"

namespace rigcal::adjust_internal {
namespace {

// The condition number (scaled, orientations eliminated) of a camera's
// interior beyond which it is refused as undetermined, and beyond which it is
// warned about. A well-spread set of images of the field stays in the tens
// to hundreds; one image of one plane reaches 1e8 and more.
constexpr double kSingularCondition = 1e8;
constexpr double kPoorCondition = 1e5;

}  // namespace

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
        // An unknown point the initialisation could not start (a free coded
        // marker seen once) sits out, as it said.
        const auto started = start_.point_starts.find(p.code);
        if (cp->unknown() && started == start_.point_starts.end()) continue;
        Observation o;
        o.epoch = static_cast<int>(e);
        o.camera = shot.camera;
        o.code = p.code;
        o.pixel = p.pixel;
        o.measured = MeasuredFromPixel(x_.interiors[cam].model, g, p.pixel);
        obs_.push_back(o);
        x_.points.emplace(p.code, cp->unknown() ? started->second : cp->position);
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
  x_.planes.assign(start_.world_from_plane.size(), {});
  for (size_t p = 0; p < start_.world_from_plane.size(); ++p)
    PoseFromRigid(start_.world_from_plane[p], x_.planes[p].data());
  if (data_.self_calibrating() && x_.planes.size() != data_.planes.size())
    return MakeError("the start has no pose for the field's planes");
  sigma_.assign(static_cast<size_t>(m_), 1.0);
  sigma_estimate_.assign(static_cast<size_t>(m_), 1.0);
  return OkStatus();
}

double* Adjuster::PoseOf(const Observation& o) {
  if (rig()) return x_.master_poses[static_cast<size_t>(o.epoch)].data();
  return x_.shot_poses[static_cast<size_t>(o.epoch)][static_cast<size_t>(o.camera)].data();
}

Status Adjuster::DropUndeterminedPoses(std::vector<std::string>* warnings, bool* dropped) {
  *dropped = false;
  const size_t ne = data_.epochs.size();
  const size_t per_epoch = rig() ? 1 : static_cast<size_t>(m_);
  const auto pose_of = [&](const Observation& o) {
    return rig() ? size_t{0} : static_cast<size_t>(o.camera);
  };
  // Image points per pose: all, and in use (not rejected).
  std::vector<std::vector<int>> all(ne, std::vector<int>(per_epoch, 0));
  std::vector<std::vector<int>> used = all;
  for (const Observation& o : obs_) {
    const auto e = static_cast<size_t>(o.epoch);
    ++all[e][pose_of(o)];
    if (o.robust_weight > 0.0) ++used[e][pose_of(o)];
  }
  std::vector<std::vector<bool>> drop(ne, std::vector<bool>(per_epoch, false));
  for (size_t e = 0; e < ne; ++e) {
    for (size_t k = 0; k < per_epoch; ++k) {
      if (all[e][k] == 0 || used[e][k] >= options_.min_pose_points) continue;
      drop[e][k] = true;
      *dropped = true;
      std::string cameras;
      for (int i = 0; i < m_; ++i) {
        if (shot_used_[e][static_cast<size_t>(i)] && (rig() || static_cast<size_t>(i) == k))
          cameras += (cameras.empty() ? "" : ", ") + std::to_string(i);
      }
      const int u = used[e][k];
      warnings->push_back(fmt::format(
          "epoch {}{}: pose taken out of the adjustment with its {} image points: {} left{} "
          "({} equations for its {} unknowns, {}; min_pose_points {})",
          data_.epochs[e].id, rig() ? "" : fmt::format(", camera {}", k), all[e][k], u,
          u < all[e][k] ? " after the rejections" : "", 2 * u, kPoseSize,
          2 * u < kPoseSize ? "undetermined" : "no redundancy", options_.min_pose_points));
      if (rig()) warnings->back() += " (cameras " + cameras + ")";
    }
  }
  if (!*dropped) return OkStatus();
  std::erase_if(
      obs_, [&](const Observation& o) { return drop[static_cast<size_t>(o.epoch)][pose_of(o)]; });
  for (size_t e = 0; e < ne; ++e) {
    bool any = false;
    for (int i = 0; i < m_; ++i) {
      const auto cam = static_cast<size_t>(i);
      if (shot_used_[e][cam] && drop[e][rig() ? 0 : cam]) {
        shot_used_[e][cam] = false;
        --images_[cam];
      }
      any = any || shot_used_[e][cam];
    }
    epoch_used_[e] = any;
  }
  for (int i = 0; i < m_; ++i) {
    if (images_[static_cast<size_t>(i)] == 0) {
      return MakeError(fmt::format(
          "camera {}: no image left in the adjustment (every pose it was seen in kept fewer "
          "than {} image points)",
          i, options_.min_pose_points));
    }
  }
  return OkStatus();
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
    const CameraInterior& camera_interior = x_.interiors[cam];
    const double scale =
        std::sqrt(p) * PixelsPerMeasuredUnit(camera_interior.model, data_.cameras[cam]);
    const ControlPoint* cp = data_.FindControl(o.code);
    const bool weighted = (cp->sigma_mm && *cp->sigma_mm > 0.0) || cp->unknown();
    const bool slave = rig() && o.camera != options_.master;
    double* interior = x_.interiors[cam].data();
    ceres::ResidualBlockId id = nullptr;
    if (weighted) {
      double* point = x_.points.at(o.code).data();
      id = VisitLensModel(camera_interior.model, [&]<typename Lens>(LensTag<Lens>) {
        if (slave) {
          return problem->AddResidualBlock(SlaveCostT<Lens>::Create(o.measured, scale), loss,
                                           interior, PoseOf(o), x_.relative[cam].data(), point);
        }
        return problem->AddResidualBlock(ShotCostT<Lens>::Create(o.measured, scale), loss, interior,
                                         PoseOf(o), point);
      });
      if (!point_added[o.code]) {
        point_added[o.code] = true;
        ++weighted_points;
        if (cp->on_plane) {
          // The first plane's pose is the object frame (docs/formats.md): held.
          double* plane = x_.planes.at(static_cast<size_t>(cp->on_plane->plane)).data();
          problem->AddResidualBlock(
              PlanePointPrior::Create(cp->on_plane->nominal_mm, sigma_ref_ / NominalSigmaIn(*cp),
                                      sigma_ref_ / NominalSigmaAcross(*cp)),
              nullptr, plane, point);
          if (cp->on_plane->plane == 0) problem->SetParameterBlockConstant(plane);
          equations_ += 3;
        } else if (!cp->free) {
          problem->AddResidualBlock(
              ControlPointPrior::Create(cp->position, *cp->sigma_mm / sigma_ref_), nullptr, point);
          equations_ += 3;
        }
      }
    } else {
      id = VisitLensModel(camera_interior.model, [&]<typename Lens>(LensTag<Lens>) {
        if (slave) {
          return problem->AddResidualBlock(
              new FixedPointSlaveFrameCostT<Lens>(o.measured, scale, cp->position,
                                                  frames_.Of(PoseOf(o)),
                                                  frames_.Of(x_.relative[cam].data())),
              loss, interior, PoseOf(o), x_.relative[cam].data());
        }
        return problem->AddResidualBlock(
            new FixedPointShotFrameCostT<Lens>(o.measured, scale, cp->position,
                                               frames_.Of(PoseOf(o))),
            loss, interior, PoseOf(o));
      });
    }
    equations_ += 2;
    camera_blocks_[cam].push_back(id);
    camera_equations_[cam] += 2;
  }
  for (const FieldDistance& d : data_.distances) {
    if (!point_added[d.a] || !point_added[d.b]) continue;
    problem->AddResidualBlock(DistanceCost::Create(d.length_mm, sigma_ref_ / d.sigma_mm), nullptr,
                              x_.points.at(d.a).data(), x_.points.at(d.b).data());
    ++equations_;
  }
  int free_planes = 0;
  for (size_t p = 1; p < x_.planes.size(); ++p)
    free_planes += problem->HasParameterBlock(x_.planes[p].data());
  for (int i = 0; i < m_; ++i) {
    const auto cam = static_cast<size_t>(i);
    if (camera_blocks_[cam].empty()) continue;
    VisitLensModel(x_.interiors[cam].model, [&]<typename Lens>(LensTag<Lens>) {
      constexpr int priors = InteriorPriorT<Lens>::NumPriors();
      if constexpr (priors > 0) {
        camera_blocks_[cam].push_back(problem->AddResidualBlock(
            InteriorPriorT<Lens>::Create(sigma_ref_), nullptr, x_.interiors[cam].data()));
        equations_ += priors;  // not the camera's: its counts are of image points
      }
    });
  }
  int free_interior = 0;
  for (int i = 0; i < m_; ++i) {
    const CameraInterior& camera_interior = x_.interiors[static_cast<size_t>(i)];
    double* block = x_.interiors[static_cast<size_t>(i)].data();
    if (!problem->HasParameterBlock(block)) continue;
    const int n = camera_interior.size();
    std::vector<int> fixed;
    for (int k = 0; k < n; ++k) {
      if (options_.IsFixed(i, k)) fixed.push_back(k);
    }
    free_interior += n - static_cast<int>(fixed.size());
    if (static_cast<int>(fixed.size()) == n) {
      problem->SetParameterBlockConstant(block);
    } else if (!fixed.empty()) {
      problem->SetManifold(block, new ceres::SubsetManifold(n, fixed));
    }
    // The model's bounds (the double sphere's xi and alpha), on the free ones.
    VisitLensModel(camera_interior.model, [&]<typename Lens>(LensTag<Lens>) {
      for (int k = 0; k < n; ++k) {
        if (options_.IsFixed(i, k)) continue;
        if (std::isfinite(Lens::kLower[static_cast<size_t>(k)]))
          problem->SetParameterLowerBound(block, k, Lens::kLower[static_cast<size_t>(k)]);
        if (std::isfinite(Lens::kUpper[static_cast<size_t>(k)]))
          problem->SetParameterUpperBound(block, k, Lens::kUpper[static_cast<size_t>(k)]);
      }
    });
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
  unknowns_ = free_interior + kPoseSize * poses + 3 * weighted_points + kPoseSize * free_planes;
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
    for (int k = 0; k < x_.interiors[cam].size(); ++k) free += !options_.IsFixed(i, k);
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

}  // namespace rigcal::adjust_internal
