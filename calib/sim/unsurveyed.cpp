#include "calib/sim/unsurveyed.h"

#include <cmath>

#include "calib/model/rig.h"
#include "calib/sim/random.h"

namespace rigcal {

Status UnsurveyedOptions::Validate() const {
  if (!(sigma_in_mm >= 0.0) || !(sigma_across_mm >= 0.0))
    return MakeError("the markers' offsets must be 0 or more");
  if (scale_bar && !(bar_sigma_mm > 0.0))
    return MakeError("the scale bar's sigma must be positive");
  return OkStatus();
}

Expected<UnsurveyedRoom> MakeUnsurveyedRoom(SyntheticScene* scene,
                                            const UnsurveyedOptions& options) {
  if (const Status s = options.Validate(); !s.ok()) return s.failure();
  SimField& field = scene->field;
  UnsurveyedRoom room;
  for (const FieldPlane& p : field.planes) {
    Rigid3d world_from_plane;
    world_from_plane.rotation.col(0) = p.u.normalized();
    world_from_plane.rotation.col(2) = p.n.normalized();
    world_from_plane.rotation.col(1) = p.n.normalized().cross(p.u.normalized());
    world_from_plane.translation = p.origin;
    room.world_from_plane.push_back(world_from_plane);
    room.nominal.planes.push_back(p.name);
  }
  room.nominal.pitch_mm = field.truth.pitch_mm;
  room.nominal.coded_radius_mm = field.truth.coded_radius_mm;
  room.nominal.common_side_mm = field.truth.common_side_mm;
  // Sigmas a user would write: what they know of how the markers hang.
  const double sigma_in = std::max(options.sigma_in_mm, 0.01);
  const double sigma_across = std::max(options.sigma_across_mm, 0.01);
  Random random(options.seed * 0x51ed27u + 17);
  std::vector<Eigen::Vector3d> moved(field.truth.markers.size());
  for (size_t i = 0; i < field.truth.markers.size(); ++i) {
    FieldMarker& m = field.truth.markers[i];
    const auto plane = static_cast<size_t>(field.plane_of_marker[i]);
    const Rigid3d& world_from_plane = room.world_from_plane[plane];
    const Eigen::Vector3d local = world_from_plane.Inverse() * *m.position;
    FieldMarker nominal;
    nominal.code = m.code;
    nominal.kind = m.kind;
    nominal.internal = m.internal;
    nominal.on_plane =
        PlanePosition{plane, Eigen::Vector2d(local.x(), -local.y()), sigma_in, sigma_across};
    room.nominal.markers.push_back(nominal);
    const Eigen::Vector3d offset(random.Normal(options.sigma_in_mm),
                                 random.Normal(options.sigma_in_mm),
                                 random.Normal(options.sigma_across_mm));
    moved[i] = world_from_plane * (local + offset);
    m.position = moved[i];
  }
  room.nominal.Reindex();
  if (options.scale_bar) {
    // The two coded markers of the first plane farthest apart among those
    // seen in three images or more.
    std::vector<int> seen(moved.size(), 0);
    for (const auto& batch : scene->observations) {
      for (const EpochPoints& epoch : batch) {
        for (const CameraPoints& camera : epoch) {
          for (const TrueImagePoint& p : camera) ++seen[static_cast<size_t>(p.marker)];
        }
      }
    }
    const auto candidate = [&](size_t i) {
      return field.truth.markers[i].kind == MarkerKind::kCoded && field.plane_of_marker[i] == 0 &&
             seen[i] >= 3;
    };
    size_t best_a = 0, best_b = 0;
    double best = 0.0;
    for (size_t a = 0; a < moved.size(); ++a) {
      if (!candidate(a)) continue;
      for (size_t b = a + 1; b < moved.size(); ++b) {
        if (!candidate(b)) continue;
        const double d = (moved[a] - moved[b]).norm();
        if (d > best) best = d, best_a = a, best_b = b;
      }
    }
    if (best > 0.0) {
      room.nominal.distances.push_back(
          {field.truth.markers[best_a].code, field.truth.markers[best_b].code,
           best + random.Normal(options.bar_sigma_mm), options.bar_sigma_mm});
    }
  }
  // The image points of the markers where they hang.
  for (size_t b = 0; b < scene->observations.size(); ++b) {
    for (size_t e = 0; e < scene->observations[b].size(); ++e) {
      for (size_t c = 0; c < scene->observations[b][e].size(); ++c) {
        const SimCamera& camera = scene->rig.cameras[c];
        const Rigid3d world_from_cam = scene->WorldFromCam(b, e, c);
        CameraPoints& points = scene->observations[b][e][c];
        std::erase_if(points, [&](TrueImagePoint& p) {
          Eigen::Vector2d pixel;
          if (!ProjectToPixel(camera.interior, camera.geometry, world_from_cam,
                              moved[static_cast<size_t>(p.marker)], &pixel))
            return true;
          if (!(pixel.x() >= 0.0 && pixel.y() >= 0.0 && pixel.x() <= camera.geometry.width - 1 &&
                pixel.y() <= camera.geometry.height - 1))
            return true;
          p.pixel = pixel;
          return false;
        });
      }
    }
  }
  return room;
}

}  // namespace rigcal
