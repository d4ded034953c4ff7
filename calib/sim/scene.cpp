// SPDX-License-Identifier: Apache-2.0
#include "calib/sim/scene.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "calib/model/rig.h"

namespace rigcal {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// Points on the marker's outline in its printed frame (mm), and which of
// them measure its imaged size (the inscribed ones).
struct Outline {
  std::vector<Eigen::Vector2d> points;
  std::vector<bool> inscribed;
};

Outline MarkerOutline(const FieldMarker& marker, const FieldOptions& options) {
  Outline o;
  if (marker.kind == MarkerKind::kCoded) {
    constexpr int kSteps = 16;
    for (int i = 0; i < kSteps; ++i) {
      const double a = 2.0 * std::numbers::pi * i / kSteps;
      o.points.emplace_back(options.coded_radius_mm * std::cos(a),
                            options.coded_radius_mm * std::sin(a));
      o.inscribed.push_back(true);
    }
  } else {
    const double h = 0.5 * options.common_side_mm;
    for (int du = -1; du <= 1; ++du) {
      for (int dv = -1; dv <= 1; ++dv) {
        if (du == 0 && dv == 0) continue;
        o.points.emplace_back(du * h, dv * h);
        o.inscribed.push_back(du == 0 || dv == 0);
      }
    }
  }
  return o;
}

// True when the segment from `from` to `to` crosses the surface of a plane
// other than `own_plane` strictly between its ends.
bool Hidden(const SimField& field, int own_plane, const Eigen::Vector3d& from,
            const Eigen::Vector3d& to) {
  const Eigen::Vector3d d = to - from;
  for (size_t p = 0; p < field.planes.size(); ++p) {
    if (static_cast<int>(p) == own_plane) continue;
    const FieldPlane& plane = field.planes[p];
    const double denom = plane.n.dot(d);
    if (std::abs(denom) < 1e-12) continue;
    const double t = plane.n.dot(plane.origin - from) / denom;
    if (t <= 1e-6 || t >= 1.0 - 1e-6) continue;
    if (plane.SurfaceContains(plane.PlaneCoordinates(from + t * d))) return true;
  }
  return false;
}

}  // namespace

Status VisibilityOptions::Validate() const {
  if (!(margin_px >= 0.0) || !(min_radius_px >= 0.0) ||
      !(max_incidence_deg > 0.0 && max_incidence_deg <= 90.0)) {
    return MakeError(
        "visibility options: margin_px, min_radius_px must be >= 0 and max_incidence_deg in "
        "(0, 90]");
  }
  return OkStatus();
}

Status SceneOptions::Validate() const {
  for (const Status& s :
       {field.Validate(), rig.Validate(), network.Validate(), visibility.Validate()}) {
    if (!s.ok()) return s;
  }
  return OkStatus();
}

Rigid3d SyntheticScene::WorldFromCam(size_t batch, size_t epoch, size_t camera) const {
  return batches[batch].epochs[epoch].world_from_master * rig.cameras[camera].master_from_cam;
}

size_t SyntheticScene::NumImagePoints() const {
  size_t n = 0;
  for (const auto& batch : observations) {
    for (const EpochPoints& epoch : batch) {
      for (const CameraPoints& cam : epoch) n += cam.size();
    }
  }
  return n;
}

CameraPoints VisibleImagePoints(const SimField& field, const SimCamera& camera,
                                const Rigid3d& world_from_cam, const VisibilityOptions& options) {
  CameraPoints points;
  const Eigen::Vector3d centre = world_from_cam.translation;
  const double cos_max = std::cos(options.max_incidence_deg * kDegToRad);
  const ImageGeometry& g = camera.geometry;
  auto inside = [&](const Eigen::Vector2d& px) {
    return px.x() >= options.margin_px && px.x() <= g.width - 1 - options.margin_px &&
           px.y() >= options.margin_px && px.y() <= g.height - 1 - options.margin_px;
  };
  for (size_t i = 0; i < field.truth.markers.size(); ++i) {
    const FieldMarker& m = field.truth.markers[i];
    const Eigen::Vector3d& x = *m.position;
    const Eigen::Vector3d to_camera = centre - x;
    const double distance = to_camera.norm();
    if (!(m.normal->dot(to_camera) > cos_max * distance)) continue;
    Eigen::Vector2d pixel;
    if (!ProjectToPixel(camera.interior, g, world_from_cam, x, &pixel) || !inside(pixel)) continue;
    const Outline outline = MarkerOutline(m, field.options);
    const Eigen::Vector3d v_axis = m.u_axis->cross(*m.normal);
    bool ok = true;
    double size = INFINITY;
    for (size_t k = 0; k < outline.points.size() && ok; ++k) {
      const Eigen::Vector3d xo =
          x + outline.points[k].x() * *m.u_axis + outline.points[k].y() * v_axis;
      Eigen::Vector2d po;
      ok = ProjectToPixel(camera.interior, g, world_from_cam, xo, &po) && inside(po);
      if (ok && outline.inscribed[k]) size = std::min(size, (po - pixel).norm());
    }
    if (!ok || size < options.min_radius_px) continue;
    if (Hidden(field, field.plane_of_marker[i], centre, x)) continue;
    points.push_back({m.code, m.kind, m.internal, static_cast<int>(i), pixel});
  }
  std::sort(points.begin(), points.end(),
            [](const TrueImagePoint& a, const TrueImagePoint& b) { return a.code < b.code; });
  return points;
}

Expected<SyntheticScene> MakeSyntheticScene(const SceneOptions& options) {
  if (const Status s = options.Validate(); !s.ok()) return s.failure();
  SyntheticScene scene;
  scene.options = options;
  auto field = MakeField(options.field, options.seed);
  if (!field.ok()) return field.failure();
  scene.field = std::move(field).value();
  auto rig = MakeRig(options.rig, options.seed);
  if (!rig.ok()) return rig.failure();
  scene.rig = std::move(rig).value();
  auto batches = MakeNetwork(options.network, scene.rig, options.seed);
  if (!batches.ok()) return batches.failure();
  scene.batches = std::move(batches).value();

  scene.observations.resize(scene.batches.size());
  for (size_t b = 0; b < scene.batches.size(); ++b) {
    for (size_t e = 0; e < scene.batches[b].epochs.size(); ++e) {
      EpochPoints epoch;
      for (size_t c = 0; c < scene.rig.cameras.size(); ++c) {
        epoch.push_back(VisibleImagePoints(scene.field, scene.rig.cameras[c],
                                           scene.WorldFromCam(b, e, c), options.visibility));
      }
      scene.observations[b].push_back(std::move(epoch));
    }
  }
  return scene;
}

Observations NoisyObservations(const SyntheticScene& scene, double sigma_px, uint64_t seed) {
  Random random(MixSeed(seed, 4));
  Observations noisy = scene.observations;
  for (auto& batch : noisy) {
    for (EpochPoints& epoch : batch) {
      for (CameraPoints& cam : epoch) {
        for (TrueImagePoint& p : cam) {
          p.pixel += Eigen::Vector2d(random.Normal(sigma_px), random.Normal(sigma_px));
        }
      }
    }
  }
  return noisy;
}

}  // namespace rigcal
