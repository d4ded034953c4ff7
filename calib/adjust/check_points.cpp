// SPDX-License-Identifier: Apache-2.0
#include "calib/adjust/check_points.h"

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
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

namespace {

using PointJacobian = Eigen::Matrix<double, 2, 3, Eigen::RowMajor>;  // Ceres' layout

// The collinearity residual of one ray at `x` (px) and its derivative with
// respect to the point.
bool Linearise(const Ray& r, const Eigen::Vector3d& x, Eigen::Vector2d* residual,
               PointJacobian* jacobian) {
  const LensModelId model = r.interior->model;
  const Eigen::Vector2d measured = MeasuredFromPixel(model, *r.geometry, r.pixel);
  std::array<double, kPoseSize> pose;
  PoseFromRigid(r.world_from_cam, pose.data());
  const std::unique_ptr<ceres::CostFunction> cost(
      VisitLensModel(model, [&]<typename Lens>(LensTag<Lens>) {
        return ShotCostT<Lens>::Create(measured, PixelsPerMeasuredUnit(model, *r.geometry));
      }));
  const double* params[] = {r.interior->data(), pose.data(), x.data()};
  double* jacobians[] = {nullptr, nullptr, jacobian->data()};
  return cost->Evaluate(params, residual->data(), jacobians);
}

std::string Printf(const char* format, double a, double b) {
  char buf[160];
  std::snprintf(buf, sizeof buf, format, a, b);
  return buf;
}

// The weighted least-squares point of the rays `use` and, at it, each ray's
// residual and Jacobian. Empty string on success, else why not.
struct Fit {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector2d> residual;  // per used ray, px
  std::vector<PointJacobian> jacobian;
};

std::string FitRays(const std::vector<Ray>& rays, const std::vector<size_t>& use,
                    double min_angle_deg, Fit* fit) {
  if (use.empty()) return "seen in no image with an adjusted orientation";
  if (use.size() < 2) return "seen in one image only";
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> directions;
  for (size_t k : use) {
    const Ray& r = rays[k];
    Eigen::Vector3d ray;
    if (!UnprojectPixel(*r.interior, *r.geometry, r.pixel, &ray))
      return "a ray outside its camera's lens model";
    const Eigen::Vector3d d = r.world_from_cam.rotation * ray;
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
  if (!wide)
    return Printf("no two of its %.0f rays are %.0f deg apart", static_cast<double>(use.size()),
                  min_angle_deg);
  // a is symmetric positive semi-definite; near-parallel rays make it singular.
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(a);
  if (!(eig.eigenvalues()(0) > 1e-6 * eig.eigenvalues()(2))) return "its rays are near parallel";
  fit->point = a.ldlt().solve(b);
  // Gauss-Newton on the image residuals weighted by 1/sigma^2: the linear
  // point minimises distances in space, which weighs far images too much.
  fit->residual.resize(use.size());
  fit->jacobian.resize(use.size());
  for (int iteration = 0; iteration <= 20; ++iteration) {
    Eigen::Matrix3d n = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < use.size(); ++k) {
      if (!Linearise(rays[use[k]], fit->point, &fit->residual[k], &fit->jacobian[k]))
        return "it lies behind a camera that sees it";
      const double w = 1.0 / (rays[use[k]].sigma_px * rays[use[k]].sigma_px);
      n += w * fit->jacobian[k].transpose() * fit->jacobian[k];
      g += w * fit->jacobian[k].transpose() * fit->residual[k];
    }
    if (iteration == 20) break;
    const Eigen::Vector3d step = -n.ldlt().solve(g);
    if (!step.allFinite()) return "its rays are near parallel";
    fit->point += step;
    if (step.norm() < 1e-9 * (1.0 + fit->point.norm())) iteration = 19;  // one last linearisation
  }
  return {};
}

// Baarda's test of every used ray (check_points.h).
std::vector<RayTest> TestRays(const std::vector<Ray>& rays, const std::vector<size_t>& use,
                              const Fit& fit, const IntersectionOptions& options) {
  std::vector<PointJacobian> a(use.size());
  std::vector<Eigen::Vector2d> v(use.size());
  Eigen::Matrix3d n = Eigen::Matrix3d::Zero();
  for (size_t k = 0; k < use.size(); ++k) {
    const double s = rays[use[k]].sigma_px;
    a[k] = fit.jacobian[k] / s;
    v[k] = fit.residual[k] / s;
    n += a[k].transpose() * a[k];
  }
  const Eigen::Matrix3d qxx = n.inverse();
  std::vector<RayTest> tests;
  for (size_t k = 0; k < use.size(); ++k) {
    const Eigen::Matrix2d q = Eigen::Matrix2d::Identity() - a[k] * qxx * a[k].transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(q);
    double t = 0.0;
    int rank = 0;
    for (int c = 0; c < 2; ++c) {
      // Directions the other rays do not control (redundancy ~0) cannot be tested.
      if (!(eig.eigenvalues()(c) > 1e-6)) continue;
      ++rank;
      const double projected = eig.eigenvectors().col(c).dot(v[k]);
      t += projected * projected / eig.eigenvalues()(c);
    }
    RayTest test;
    test.ray = use[k];
    test.residual_px = fit.residual[k];
    test.normalised = std::sqrt(t);
    test.critical = rank == 2   ? options.critical_2d
                    : rank == 1 ? options.critical_1d
                                : std::numeric_limits<double>::infinity();
    tests.push_back(test);
  }
  return tests;
}

}  // namespace

Intersection Intersect(const std::vector<Ray>& rays, const IntersectionOptions& options) {
  Intersection out;
  std::vector<size_t> use(rays.size());
  for (size_t k = 0; k < rays.size(); ++k) use[k] = k;
  for (;;) {
    Fit fit;
    out.why = FitRays(rays, use, options.min_angle_deg, &fit);
    if (!out.why.empty()) {
      if (!out.rejected.empty()) out.why += " after the gross-error test";
      return out;
    }
    std::vector<RayTest> tests = TestRays(rays, use, fit, options);
    if (options.snoop) {
      // The worst ray relative to its own critical value.
      std::sort(tests.begin(), tests.end(), [](const RayTest& x, const RayTest& y) {
        return x.normalised / x.critical > y.normalised / y.critical;
      });
      const RayTest& worst = tests.front();
      if (worst.normalised > worst.critical) {
        if (use.size() < 3) {
          out.why = Printf(
              "its 2 rays disagree (normalised residual %.1f > %.2f): which is wrong "
              "cannot be told",
              worst.normalised, worst.critical);
          return out;
        }
        const double ratio = worst.normalised / worst.critical;
        if (tests[1].normalised / tests[1].critical > ratio * (1.0 - 1e-6)) {
          out.why = Printf(
              "two rays fail the gross-error test equally (normalised residual %.1f > "
              "%.2f): which is wrong cannot be told",
              worst.normalised, worst.critical);
          return out;
        }
        out.rejected.push_back(worst);
        use.erase(std::find(use.begin(), use.end(), worst.ray));
        continue;
      }
      std::sort(tests.begin(), tests.end(),
                [](const RayTest& x, const RayTest& y) { return x.ray < y.ray; });
    }
    out.point = fit.point;
    out.used = std::move(tests);
    return out;
  }
}

std::optional<Eigen::Vector3d> ForwardIntersect(const std::vector<Ray>& rays,
                                                double min_angle_deg) {
  IntersectionOptions options;
  options.min_angle_deg = min_angle_deg;
  options.snoop = false;
  return Intersect(rays, options).point;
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

// One observation of a check point with where it came from.
struct Sighting {
  size_t epoch = 0;
  int camera = 0;
  std::string image;
  Ray ray;
};

// Pair every image of a camera with the image of the same camera whose
// projection centre is farthest away (a different station), each unordered
// pair once.
std::set<std::pair<size_t, size_t>> StereoPairs(const std::vector<Ray>& own) {
  std::set<std::pair<size_t, size_t>> pairs;
  for (size_t i = 0; i < own.size(); ++i) {
    size_t best = i;
    double best_d = 0.0;
    for (size_t j = 0; j < own.size(); ++j) {
      const double d =
          (own[i].world_from_cam.translation - own[j].world_from_cam.translation).norm();
      if (d > best_d) {
        best_d = d;
        best = j;
      }
    }
    if (best != i && best_d > 100.0) pairs.insert({std::min(i, best), std::max(i, best)});
  }
  return pairs;
}

}  // namespace

int CheckPointReport::NumRejected() const {
  int n = 0;
  for (const CheckPointResult& p : points) n += static_cast<int>(p.rejected.size());
  return n;
}

CheckPointReport EvaluateCheckPoints(const CalibrationData& data, const AdjustmentResult& result,
                                     const std::vector<uint16_t>& codes, CheckPointMode mode,
                                     const IntersectionOptions& intersection) {
  CheckPointReport report;
  report.mode = mode;
  report.intersection = intersection;
  report.codes = codes;
  const int m = data.num_cameras();
  const std::set<uint16_t> wanted(codes.begin(), codes.end());
  std::map<uint16_t, std::vector<Sighting>> sightings;
  for (size_t e = 0; e < data.epochs.size(); ++e) {
    for (const Shot& s : data.epochs[e].shots) {
      const auto cam = static_cast<size_t>(s.camera);
      const auto& pose = result.world_from_cam.at(e).at(cam);
      if (!pose) continue;
      for (const ImagePoint& p : s.points) {
        if (!wanted.count(p.code)) continue;
        Ray ray{&result.cameras[cam].interior, &data.cameras[cam], *pose, p.pixel,
                std::max(result.cameras[cam].sigma_px, kMinCheckSigmaPx)};
        sightings[p.code].push_back({e, s.camera, ShotName(data, data.epochs[e], s), ray});
      }
    }
  }
  Accumulator all;
  std::vector<Accumulator> per_camera(static_cast<size_t>(m));
  for (uint16_t code : codes) {
    CheckPointResult point;
    point.code = code;
    point.surveyed_mm = data.control.at(code).position;
    const std::vector<Sighting>& seen = sightings[code];
    std::vector<Ray> rays;
    for (const Sighting& s : seen) rays.push_back(s.ray);
    const Intersection x = Intersect(rays, intersection);
    point.intersected_mm = x.point;
    point.why = x.why;
    point.rays = static_cast<int>(x.used.size());
    std::vector<bool> kept(seen.size(), true);
    for (const RayTest& t : x.rejected) {
      kept[t.ray] = false;
      const Sighting& s = seen[t.ray];
      point.rejected.push_back(
          {s.epoch, s.camera, s.image, t.residual_px, t.normalised, t.critical});
    }
    // A point whose rays disagree beyond telling which is wrong is in no figure.
    if (x.point && mode == CheckPointMode::kAllImages) all.Add(*x.point - point.surveyed_mm);
    for (int cam = 0; cam < m && x.point; ++cam) {
      std::vector<Ray> own;
      for (size_t k = 0; k < seen.size(); ++k) {
        if (kept[k] && seen[k].camera == cam) own.push_back(seen[k].ray);
      }
      if (mode == CheckPointMode::kAllImages) {
        if (const auto p = ForwardIntersect(own))
          per_camera[static_cast<size_t>(cam)].Add(*p - point.surveyed_mm);
        continue;
      }
      for (const auto& [i, j] : StereoPairs(own)) {
        if (const auto p = ForwardIntersect({own[i], own[j]})) {
          per_camera[static_cast<size_t>(cam)].Add(*p - point.surveyed_mm);
          all.Add(*p - point.surveyed_mm);
        }
      }
    }
    report.points.push_back(std::move(point));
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
