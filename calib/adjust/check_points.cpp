#include "calib/adjust/check_points.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "calib/adjust/cost.h"

namespace rigcal {

std::string_view CheckPointModeName(CheckPointMode mode) {
  return mode == CheckPointMode::kAllImages ? "all" : "pairs";
}

std::vector<uint16_t> ChooseCheckPoints(const CalibrationData& data, const InitialState& start,
                                        int k, double min_angle_deg) {
  std::map<uint16_t, std::vector<Eigen::Vector3d>> centres;
  for (size_t e = 0; e < data.epochs.size(); ++e) {
    for (const Shot& s : data.epochs[e].shots) {
      const auto& pose = start.world_from_cam.at(e).at(static_cast<size_t>(s.camera));
      if (!pose) continue;
      for (const ImagePoint& p : s.points) {
        if (data.FindControl(p.code)) centres[p.code].push_back(pose->translation);
      }
    }
  }
  const double min_cos = std::cos(min_angle_deg * M_PI / 180.0);
  std::vector<uint16_t> candidates;
  for (const auto& [code, cs] : centres) {
    const Eigen::Vector3d x = data.control.at(code).position;
    bool wide = false;
    for (size_t i = 0; i < cs.size() && !wide; ++i) {
      for (size_t j = i + 1; j < cs.size() && !wide; ++j) {
        wide = (cs[i] - x).normalized().dot((cs[j] - x).normalized()) < min_cos;
      }
    }
    if (wide) candidates.push_back(code);
  }
  std::vector<uint16_t> chosen;
  if (k <= 0 || candidates.empty()) return chosen;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (uint16_t c : candidates) centroid += data.control.at(c).position;
  centroid /= static_cast<double>(candidates.size());
  std::vector<double> dist(candidates.size());
  for (size_t i = 0; i < candidates.size(); ++i) {
    dist[i] = (data.control.at(candidates[i]).position - centroid).norm();
  }
  while (static_cast<int>(chosen.size()) < k && chosen.size() < candidates.size()) {
    const size_t best =
        static_cast<size_t>(std::max_element(dist.begin(), dist.end()) - dist.begin());
    if (dist[best] < 0.0) break;
    chosen.push_back(candidates[best]);
    const Eigen::Vector3d x = data.control.at(candidates[best]).position;
    for (size_t i = 0; i < candidates.size(); ++i) {
      if (dist[i] >= 0.0) {
        const double d = (data.control.at(candidates[i]).position - x).norm();
        dist[i] = chosen.size() == 1 ? d : std::min(dist[i], d);
      }
    }
    dist[best] = -1.0;
  }
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

std::optional<Eigen::Vector3d> ForwardIntersect(const std::vector<Ray>& rays,
                                                double min_angle_deg) {
  if (rays.size() < 2) return std::nullopt;
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> directions;
  for (const Ray& r : rays) {
    double x, y;
    ImagePlaneFromPixel(*r.geometry, r.pixel.x(), r.pixel.y(), &x, &y);
    const Eigen::Vector3d d = r.world_from_cam.rotation * RayFromMeasured(r.interior->data(), x, y);
    const Eigen::Matrix3d p = Eigen::Matrix3d::Identity() - d * d.transpose();
    a += p;
    b += p * r.world_from_cam.translation;
    directions.push_back(d);
  }
  const double min_cos = std::cos(min_angle_deg * M_PI / 180.0);
  bool wide = false;
  for (size_t i = 0; i < directions.size() && !wide; ++i) {
    for (size_t j = i + 1; j < directions.size() && !wide; ++j)
      wide = directions[i].dot(directions[j]) < min_cos;
  }
  if (!wide) return std::nullopt;
  // a is symmetric positive semi-definite; near-parallel rays make it singular.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(a);
  if (!(eig.eigenvalues()(0) > 1e-6 * eig.eigenvalues()(2))) return std::nullopt;
  Eigen::Vector3d point = a.ldlt().solve(b);

  ceres::Problem problem;
  std::vector<CameraInterior> interiors;
  std::vector<std::array<double, kPoseSize>> poses(rays.size());
  interiors.reserve(rays.size());
  for (size_t k = 0; k < rays.size(); ++k) {
    const Ray& r = rays[k];
    interiors.push_back(*r.interior);
    PoseFromRigid(r.world_from_cam, poses[k].data());
    Eigen::Vector2d mm;
    ImagePlaneFromPixel(*r.geometry, r.pixel.x(), r.pixel.y(), &mm.x(), &mm.y());
    problem.AddResidualBlock(ShotCost::Create(mm, 1.0 / r.geometry->pixel_size_mm), nullptr,
                             interiors.back().data(), poses[k].data(), point.data());
    problem.SetParameterBlockConstant(interiors.back().data());
    problem.SetParameterBlockConstant(poses[k].data());
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 20;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!summary.IsSolutionUsable()) return std::nullopt;
  return point;
}

namespace {

struct Accumulator {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  int count = 0;
  void Add(const Eigen::Vector3d& d) {
    sum += d.cwiseAbs2();
    ++count;
  }
  Eigen::Vector3d Rms() const {
    return count ? Eigen::Vector3d((sum / count).cwiseSqrt())
                 : Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  }
};

}  // namespace

CheckPointReport EvaluateCheckPoints(const CalibrationData& data, const AdjustmentResult& result,
                                     const std::vector<uint16_t>& codes, CheckPointMode mode) {
  CheckPointReport report;
  report.mode = mode;
  report.codes = codes;
  const int m = data.num_cameras();
  const std::set<uint16_t> wanted(codes.begin(), codes.end());
  // rays[code][camera] -> (epoch, ray)
  std::map<uint16_t, std::vector<std::vector<std::pair<size_t, Ray>>>> rays;
  for (size_t e = 0; e < data.epochs.size(); ++e) {
    for (const Shot& s : data.epochs[e].shots) {
      const auto& pose = result.world_from_cam.at(e).at(static_cast<size_t>(s.camera));
      if (!pose) continue;
      for (const ImagePoint& p : s.points) {
        if (!wanted.count(p.code)) continue;
        auto& per_cam = rays[p.code];
        per_cam.resize(static_cast<size_t>(m));
        per_cam[static_cast<size_t>(s.camera)].emplace_back(
            e, Ray{&result.cameras[static_cast<size_t>(s.camera)].interior,
                   &data.cameras[static_cast<size_t>(s.camera)], *pose, p.pixel});
      }
    }
  }
  Accumulator all;
  std::vector<Accumulator> per_camera(static_cast<size_t>(m));
  for (const auto& [code, per_cam] : rays) {
    const Eigen::Vector3d surveyed = data.control.at(code).position;
    if (mode == CheckPointMode::kAllImages) {
      std::vector<Ray> every;
      for (int cam = 0; cam < m; ++cam) {
        std::vector<Ray> own;
        for (const auto& [e, ray] : per_cam[static_cast<size_t>(cam)]) {
          own.push_back(ray);
          every.push_back(ray);
        }
        if (const auto x = ForwardIntersect(own))
          per_camera[static_cast<size_t>(cam)].Add(*x - surveyed);
      }
      if (const auto x = ForwardIntersect(every)) all.Add(*x - surveyed);
    } else {
      // Pair every image of a camera with the image of the same camera whose
      // projection centre is farthest away (a different station), each
      // unordered pair once.
      for (int cam = 0; cam < m; ++cam) {
        const auto& own = per_cam[static_cast<size_t>(cam)];
        std::set<std::pair<size_t, size_t>> pairs;
        for (size_t i = 0; i < own.size(); ++i) {
          size_t best = i;
          double best_d = 0.0;
          for (size_t j = 0; j < own.size(); ++j) {
            const double d = (own[i].second.world_from_cam.translation -
                              own[j].second.world_from_cam.translation)
                                 .norm();
            if (d > best_d) {
              best_d = d;
              best = j;
            }
          }
          if (best != i && best_d > 100.0) pairs.insert({std::min(i, best), std::max(i, best)});
        }
        for (const auto& [i, j] : pairs) {
          if (const auto x = ForwardIntersect({own[i].second, own[j].second})) {
            per_camera[static_cast<size_t>(cam)].Add(*x - surveyed);
            all.Add(*x - surveyed);
          }
        }
      }
    }
  }
  report.count = all.count;
  report.rms_mm = all.Rms();
  for (const Accumulator& a : per_camera) {
    report.camera_count.push_back(a.count);
    report.camera_rms_mm.push_back(a.Rms());
  }
  return report;
}

}  // namespace rigcal
