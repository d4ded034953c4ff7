// SPDX-License-Identifier: Apache-2.0
#include "calib/sim/unsurveyed.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <tuple>

#include "calib/model/rig.h"
#include "calib/sim/random.h"

namespace rigcal {

Status UnsurveyedOptions::Validate() const {
  if (!(sigma_in_mm >= 0.0) || !(sigma_across_mm >= 0.0) || !(sigma_turn_deg >= 0.0))
    return MakeError("the markers' offsets and turns must be 0 or more");
  if (!(sigma_in_mm <= 20.0) || !(sigma_across_mm <= 20.0) || !(sigma_turn_deg <= 10.0))
    return MakeError(
        "the markers' offsets must be at most 20 mm and their turns at most 10 deg: sheets "
        "would overlap");
  if (placement == Placement::kPrintedSheets &&
      (sheet_columns < 1 || sheet_rows < 1 || sheet_columns > 20 || sheet_rows > 20))
    return MakeError("a sheet holds 1 to 20 columns and rows of markers");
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
  // Where each marker's cell is.
  struct Cell {
    int plane = -1, ci = 0, ri = 0;
  };
  std::vector<Cell> cell_of(field.truth.markers.size());
  for (size_t p = 0; p < field.planes.size(); ++p) {
    FieldPlane& plane = field.planes[p];
    plane.cell_placement.resize(plane.cell_marker.size());
    for (int ri = 0; ri < plane.num_rows; ++ri) {
      for (int ci = 0; ci < plane.num_columns; ++ci) {
        const int m = plane.cell_marker[static_cast<size_t>(ri * plane.num_columns + ci)];
        if (m >= 0) cell_of[static_cast<size_t>(m)] = {static_cast<int>(p), ci, ri};
      }
    }
  }
  const double pitch = field.options.pitch_mm;
  const bool sheets = options.placement == Placement::kPrintedSheets;
  const double turn_sigma = options.sigma_turn_deg * std::numbers::pi / 180.0;
  // Sigmas a user would write: what they know of how the markers hang; a
  // sheet's turn moves its corner markers too.
  double sigma_in = options.sigma_in_mm;
  if (sheets) {
    sigma_in =
        std::hypot(sigma_in, turn_sigma * 0.5 * pitch *
                                 std::hypot(options.sheet_columns - 1.0, options.sheet_rows - 1.0));
  }
  sigma_in = std::max(sigma_in, 0.01);
  const double sigma_across = std::max(options.sigma_across_mm, 0.01);
  Random random(options.seed * 0x51ed27u + 17);
  Random turns(options.seed * 0x2545f491u + 5);
  // One draw per sheet (by plane and sheet index) or per marker.
  struct Move {
    Eigen::Vector3d offset;  // along x, y, z of the plane frame
    double turn = 0.0;
  };
  std::map<std::tuple<int, int, int>, Move> sheet_moves;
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
    const Cell& cell = cell_of[i];
    FieldPlane& fp = field.planes[static_cast<size_t>(cell.plane)];
    CellPlacement& placement =
        fp.cell_placement[static_cast<size_t>(cell.ri * fp.num_columns + cell.ci)];
    // Frame of the turn: the marker itself, or its sheet's centre.
    Eigen::Vector2d from_centre = Eigen::Vector2d::Zero();  // along u, v
    Move move;
    if (sheets) {
      const int si = cell.ci / options.sheet_columns, sj = cell.ri / options.sheet_rows;
      auto [it, added] = sheet_moves.try_emplace({cell.plane, si, sj});
      if (added) {
        it->second.offset = {random.Normal(options.sigma_in_mm), random.Normal(options.sigma_in_mm),
                             random.Normal(options.sigma_across_mm)};
        it->second.turn = turns.Normal(turn_sigma);
      }
      move = it->second;
      from_centre = Eigen::Vector2d(
          (cell.ci + 0.5 - (si + 0.5) * options.sheet_columns) * pitch + placement.offset.x(),
          (cell.ri + 0.5 - (sj + 0.5) * options.sheet_rows) * pitch + placement.offset.y());
    } else {
      move.offset = {random.Normal(options.sigma_in_mm), random.Normal(options.sigma_in_mm),
                     random.Normal(options.sigma_across_mm)};
      move.turn = turns.Normal(turn_sigma);
    }
    // In the plane's (u, v): the frame's y is -v.
    const Eigen::Rotation2Dd turn(move.turn);
    const Eigen::Vector2d shift =
        Eigen::Vector2d(move.offset.x(), -move.offset.y()) + turn * from_centre - from_centre;
    placement.offset += shift;
    placement.turn_rad += move.turn;
    placement.lift_mm += move.offset.z();
    moved[i] = world_from_plane * (local + Eigen::Vector3d(shift.x(), -shift.y(), move.offset.z()));
    m.position = moved[i];
    m.u_axis = fp.MarkerUAxis(cell.ci, cell.ri);
  }
  field.placement = MarkerPlacement{sheets ? "sheets" : "hand",
                                    options.sigma_in_mm,
                                    options.sigma_across_mm,
                                    options.sigma_turn_deg,
                                    sheets ? options.sheet_columns : 0,
                                    sheets ? options.sheet_rows : 0};
  room.nominal.Reindex();
  field.truth.Reindex();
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
  field.surveyed = room.nominal;
  return room;
}

void TurnWallFolds(FieldOptions* field, double sigma_deg, uint64_t seed) {
  Random random(seed * 0x9e3779b9u + 23);
  for (size_t i = 0; i + 1 < field->walls.size(); ++i) {
    field->walls[i].fold_deg =
        std::clamp(field->walls[i].fold_deg + random.Normal(sigma_deg), 30.0, 180.0);
  }
}

}  // namespace rigcal
