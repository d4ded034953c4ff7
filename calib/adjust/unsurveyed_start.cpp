// SPDX-License-Identifier: Apache-2.0
#include "calib/adjust/unsurveyed_start.h"

#include <fmt/format.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>

#include "calib/adjust/dlt.h"
#include "calib/adjust/initialise.h"
#include "calib/model/camera_model.h"

namespace rigcal {
namespace {

constexpr double kCollinearBelow = 0.02;
constexpr double kMinIntersectionAngleDeg = 2.0;

// One image's points on one plane.
struct PlaneView {
  size_t epoch = 0;
  int camera = 0;
  int plane = 0;
  ShotCorrespondences points;  // world = the plane's nominal (u, -v, 0)
  std::optional<Rigid3d> plane_from_cam;
};

std::vector<PlaneView> CollectViews(const CalibrationData& data) {
  std::vector<PlaneView> views;
  for (size_t e = 0; e < data.epochs.size(); ++e) {
    for (const Shot& shot : data.epochs[e].shots) {
      const ImageGeometry& g = data.cameras.at(static_cast<size_t>(shot.camera));
      std::map<int, PlaneView> by_plane;
      for (const ImagePoint& p : shot.points) {
        const ControlPoint* cp = data.FindControl(p.code);
        if (!cp || !cp->on_plane) continue;
        PlaneView& v = by_plane[cp->on_plane->plane];
        v.epoch = e;
        v.camera = shot.camera;
        v.plane = cp->on_plane->plane;
        v.points.geometry = g;
        Eigen::Vector2d mm;
        ImagePlaneFromPixel(g, p.pixel.x(), p.pixel.y(), &mm.x(), &mm.y());
        v.points.codes.push_back(p.code);
        v.points.world.push_back(cp->on_plane->nominal_mm);
        v.points.pixel.push_back(p.pixel);
        v.points.image_mm.push_back(mm);
      }
      for (auto& [plane, v] : by_plane) {
        if (v.points.world.size() < static_cast<size_t>(kMinPointsPerShot)) continue;
        if (NonCollinearity(v.points.world) < kCollinearBelow) continue;
        views.push_back(std::move(v));
      }
    }
  }
  return views;
}

// Each camera's pinhole start from the homographies of its plane views.
Expected<std::vector<CameraInterior>> PinholeStarts(const CalibrationData& data,
                                                    const std::vector<PlaneView>& views) {
  std::vector<std::vector<Eigen::Matrix3d>> homographies(data.cameras.size());
  for (const PlaneView& v : views) {
    std::vector<Eigen::Vector2d> plane;
    for (const Eigen::Vector3d& w : v.points.world) plane.push_back(w.head<2>());
    const auto h = SolveHomography(plane, v.points.image_mm);
    if (h.ok()) homographies[static_cast<size_t>(v.camera)].push_back(*h);
  }
  std::vector<CameraInterior> interiors(data.cameras.size());
  std::vector<bool> closed_form(data.cameras.size(), false);
  for (size_t cam = 0; cam < data.cameras.size(); ++cam) {
    if (homographies[cam].empty()) {
      return MakeError(fmt::format(
          "camera {} never sees a plane of the field: no image with at least {} labelled markers "
          "of one plane, not on one line",
          cam, kMinPointsPerShot));
    }
    auto zhang = InteriorFromHomographies(homographies[cam]);
    if (!zhang.ok()) continue;
    const ImageGeometry& g = data.cameras[cam];
    const double half_diag = 0.5 * std::hypot(g.width, g.height) * g.pixel_size_mm;
    if (!((*zhang)[kF] > 0.1 * half_diag && (*zhang)[kF] < 20.0 * half_diag)) continue;
    if (std::abs((*zhang)[kX0]) > 0.5 * half_diag || std::abs((*zhang)[kY0]) > 0.5 * half_diag) {
      (*zhang)[kX0] = (*zhang)[kY0] = 0.0;
    }
    interiors[cam] = *zhang;
    closed_form[cam] = true;
  }
  // A camera whose views are too few or too alike for the closed form (all
  // near fronto-parallel) starts from the median principal distance of the
  // cameras of the same sensor that have one (a rig's cameras are mostly
  // alike), else from a 60° lens; the adjustment takes it from there.
  for (size_t cam = 0; cam < data.cameras.size(); ++cam) {
    if (closed_form[cam]) continue;
    const ImageGeometry& g = data.cameras[cam];
    std::vector<double> alike;
    for (size_t other = 0; other < data.cameras.size(); ++other) {
      const ImageGeometry& o = data.cameras[other];
      if (closed_form[other] && o.width == g.width && o.height == g.height &&
          o.pixel_size_mm == g.pixel_size_mm) {
        alike.push_back(interiors[other][kF]);
      }
    }
    interiors[cam] = CameraInterior{};
    if (!alike.empty()) {
      std::nth_element(alike.begin(), alike.begin() + alike.size() / 2, alike.end());
      interiors[cam][kF] = alike[alike.size() / 2];
    } else {
      interiors[cam][kF] = 0.5 * g.width * g.pixel_size_mm / std::tan(30.0 * M_PI / 180.0);
    }
  }
  return interiors;
}

// The rotation nearest to the mean of `rotations` (chordal L2 mean).
Eigen::Matrix3d MeanRotation(const std::vector<Eigen::Matrix3d>& rotations) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const Eigen::Matrix3d& r : rotations) sum += r;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

// Step 3: the graph of planes and images.
struct Graph {
  std::vector<std::optional<Rigid3d>> world_from_plane;
  std::vector<std::vector<std::optional<Rigid3d>>> world_from_cam;  // [epoch][camera]
};

void GrowGraph(const CalibrationData& data, std::vector<PlaneView>& views, Graph* graph) {
  // The best-seen views first: each pass places what it can from them.
  std::sort(views.begin(), views.end(), [](const PlaneView& a, const PlaneView& b) {
    return a.points.world.size() > b.points.world.size();
  });
  const int m = data.num_cameras();
  for (bool changed = true; changed;) {
    changed = false;
    for (const PlaneView& v : views) {
      if (!v.plane_from_cam) continue;
      auto& plane = graph->world_from_plane[static_cast<size_t>(v.plane)];
      auto& image = graph->world_from_cam[v.epoch][static_cast<size_t>(v.camera)];
      if (plane && !image) {
        image = *plane * *v.plane_from_cam;
        changed = true;
      } else if (image && !plane) {
        plane = *image * v.plane_from_cam->Inverse();
        changed = true;
      }
    }
    if (changed) continue;
    // Through the rig: each pair's relative orientation from the epochs in
    // which both are placed, then the other camera of every such epoch.
    for (int a = 0; a < m; ++a) {
      for (int b = 0; b < m; ++b) {
        if (a == b) continue;
        std::vector<Eigen::Matrix3d> rotations;
        Eigen::Vector3d translation = Eigen::Vector3d::Zero();
        for (size_t e = 0; e < data.epochs.size(); ++e) {
          const auto& wa = graph->world_from_cam[e][static_cast<size_t>(a)];
          const auto& wb = graph->world_from_cam[e][static_cast<size_t>(b)];
          if (!wa || !wb) continue;
          const Rigid3d a_from_b = wa->Inverse() * *wb;
          rotations.push_back(a_from_b.rotation);
          translation += a_from_b.translation;
        }
        if (rotations.empty()) continue;
        const Rigid3d a_from_b{MeanRotation(rotations),
                               translation / static_cast<double>(rotations.size())};
        for (size_t e = 0; e < data.epochs.size(); ++e) {
          const auto& wa = graph->world_from_cam[e][static_cast<size_t>(a)];
          auto& wb = graph->world_from_cam[e][static_cast<size_t>(b)];
          if (!wa || wb || !data.epochs[e].FindShot(b)) continue;
          wb = *wa * a_from_b;
          changed = true;
        }
      }
    }
  }
}

// A free coded marker's position from its rays (pinhole starts) in the
// placed images: the point nearest to all of them.
std::optional<Eigen::Vector3d> IntersectRays(const std::vector<Eigen::Vector3d>& centres,
                                             const std::vector<Eigen::Vector3d>& directions) {
  if (centres.size() < 2) return std::nullopt;
  double widest = 0.0;
  for (size_t i = 0; i < directions.size(); ++i) {
    for (size_t j = i + 1; j < directions.size(); ++j) {
      widest = std::max(widest, std::acos(std::clamp(directions[i].dot(directions[j]), -1.0, 1.0)));
    }
  }
  if (widest < kMinIntersectionAngleDeg * M_PI / 180.0) return std::nullopt;
  Eigen::Matrix3d a = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < centres.size(); ++k) {
    const Eigen::Matrix3d p =
        Eigen::Matrix3d::Identity() - directions[k] * directions[k].transpose();
    a += p;
    b += p * centres[k];
  }
  return a.ldlt().solve(b);
}

}  // namespace

Expected<ProvisionalField> StartUnsurveyedField(const CalibrationData& data) {
  const size_t num_planes = data.planes.size();
  if (num_planes == 0) return MakeError("the field has no plane");
  for (const FieldDistance& d : data.distances) {
    for (const uint16_t code : {d.a, d.b}) {
      const ControlPoint* cp = data.FindControl(code);
      if (!cp || !cp->unknown()) {
        return MakeError(fmt::format(
            "distance {}-{}: {} is not a plane or free marker of the field",
            FormatExternalCode(d.a), FormatExternalCode(d.b), FormatExternalCode(code)));
      }
    }
  }
  std::vector<PlaneView> views = CollectViews(data);
  std::vector<int> views_of_plane(num_planes, 0);
  for (const PlaneView& v : views) ++views_of_plane[static_cast<size_t>(v.plane)];
  for (size_t p = 0; p < num_planes; ++p) {
    if (views_of_plane[p] == 0) {
      return MakeError(fmt::format(
          "plane '{}' is never seen: no image shows at least {} of its labelled markers, not on "
          "one line",
          data.planes[p], kMinPointsPerShot));
    }
  }
  auto interiors = PinholeStarts(data, views);
  if (!interiors.ok()) return interiors.failure();
  ProvisionalField out;
  int resected = 0;
  for (PlaneView& v : views) {
    const CameraInterior& interior = (*interiors)[static_cast<size_t>(v.camera)];
    auto start = PoseFromCorrespondences(interior, v.points);
    if (!start.ok()) continue;
    auto pose = ResectShot(interior, data.cameras[static_cast<size_t>(v.camera)], v.points, *start,
                           nullptr);
    if (!pose.ok()) continue;
    v.plane_from_cam = *pose;
    ++resected;
  }
  if (resected == 0) return MakeError("no view of a plane could be resected");

  Graph graph;
  graph.world_from_plane.resize(num_planes);
  graph.world_from_plane[0] = Rigid3d();
  graph.world_from_cam.assign(data.epochs.size(),
                              std::vector<std::optional<Rigid3d>>(data.cameras.size()));
  GrowGraph(data, views, &graph);
  for (size_t p = 0; p < num_planes; ++p) {
    if (!graph.world_from_plane[p]) {
      return MakeError(fmt::format(
          "plane '{}' is not connected to plane '{}': no image sees both, and no camera that "
          "sees it shares an epoch with a camera placed on the others",
          data.planes[p], data.planes[0]));
    }
    out.world_from_plane.push_back(*graph.world_from_plane[p]);
  }

  out.data = data;
  std::map<uint16_t, std::pair<std::vector<Eigen::Vector3d>, std::vector<Eigen::Vector3d>>> rays;
  for (size_t e = 0; e < data.epochs.size(); ++e) {
    for (const Shot& shot : data.epochs[e].shots) {
      const auto& pose = graph.world_from_cam[e][static_cast<size_t>(shot.camera)];
      if (!pose) continue;
      const CameraInterior& interior = (*interiors)[static_cast<size_t>(shot.camera)];
      const ImageGeometry& g = data.cameras[static_cast<size_t>(shot.camera)];
      for (const ImagePoint& p : shot.points) {
        const ControlPoint* cp = data.FindControl(p.code);
        if (!cp || !cp->free) continue;
        double x, y;
        ImagePlaneFromPixel(g, p.pixel.x(), p.pixel.y(), &x, &y);
        const Eigen::Vector3d ray(x - interior[kX0], y - interior[kY0], -interior[kF]);
        rays[p.code].first.push_back(pose->translation);
        rays[p.code].second.push_back((pose->rotation * ray).normalized());
      }
    }
  }
  std::vector<uint16_t> left_out;
  for (auto& [code, cp] : out.data.control) {
    if (cp.on_plane) {
      cp.position =
          out.world_from_plane[static_cast<size_t>(cp.on_plane->plane)] * cp.on_plane->nominal_mm;
    } else if (cp.free) {
      const auto it = rays.find(code);
      const auto at =
          it == rays.end() ? std::nullopt : IntersectRays(it->second.first, it->second.second);
      if (at) {
        cp.position = *at;
      } else {
        left_out.push_back(code);
      }
    }
  }
  std::sort(left_out.begin(), left_out.end());
  for (const uint16_t code : left_out) {
    out.data.control.erase(code);
    out.warnings.push_back(fmt::format(
        "free coded marker {}: seen in fewer than two placed images {}° apart; left out",
        FormatExternalCode(code), kMinIntersectionAngleDeg));
  }
  return out;
}

}  // namespace rigcal
