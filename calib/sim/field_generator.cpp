// SPDX-License-Identifier: Apache-2.0
#include "calib/sim/field_generator.h"

#include <fmt/format.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <set>

#include "calib/sim/random.h"
#include "calib/target/marker_geometry.h"

namespace rigcal {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
const Eigen::Vector3d kUp(0.0, 0.0, 1.0);

Eigen::Vector3d RotateAboutUp(const Eigen::Vector3d& a, double angle_rad) {
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  return {c * a.x() - s * a.y(), s * a.x() + c * a.y(), a.z()};
}

FieldPlane MakeWall(const FieldOptions& o, const std::string& name, const Eigen::Vector3d& origin,
                    const Eigen::Vector3d& u, int first_column, int columns) {
  FieldPlane p;
  p.name = name;
  p.origin = origin;
  p.u = u;
  p.v = -kUp;
  p.n = p.v.cross(p.u);
  p.width_mm = columns * o.pitch_mm;
  p.height_mm = o.wall_rows * o.pitch_mm;
  p.first_column = first_column;
  p.num_columns = columns;
  p.first_row = 0;
  p.num_rows = o.wall_rows;
  p.surface_min = {0.0, -o.wall_above_grid_mm};
  p.surface_max = {p.width_mm, p.height_mm + o.grid_bottom_mm};
  return p;
}

}  // namespace

Status FieldOptions::Validate() const {
  auto fail = [](const std::string& what) { return MakeError("field options: " + what); };
  if (!(pitch_mm > 0.0)) return fail("pitch_mm must be > 0");
  if (!(coded_radius_mm > 0.0) || !(common_side_mm > 0.0)) {
    return fail("coded_radius_mm and common_side_mm must be > 0");
  }
  if (!(sheet_side_mm <= pitch_mm)) return fail("sheet_side_mm must not exceed pitch_mm");
  if (2.0 * coded_radius_mm > sheet_side_mm || common_side_mm > sheet_side_mm) {
    return fail("markers must fit on their sheet (2 R and S <= sheet_side_mm)");
  }
  if (walls.empty()) return fail("at least one wall is needed");
  int columns = 0;
  for (size_t i = 0; i < walls.size(); ++i) {
    if (walls[i].columns < 1) return fail(fmt::format("wall {} has no columns", i));
    if (i + 1 < walls.size() && !(walls[i].fold_deg > 0.0 && walls[i].fold_deg <= 180.0)) {
      return fail(fmt::format("wall {}: fold_deg must be in (0, 180]", i));
    }
    columns += walls[i].columns;
  }
  if (columns > 256) return fail("more than 256 columns do not fit the external code");
  if (wall_rows < 1) return fail("wall_rows must be >= 1");
  if (floor_rows < 0 || wall_rows + floor_rows > 256) {
    return fail("floor_rows must be >= 0 and wall_rows + floor_rows <= 256");
  }
  if (reference_wall < 0 || reference_wall >= static_cast<int>(walls.size())) {
    return fail("reference_wall is not a wall index");
  }
  if (floor_rows > 0 && (floor_first_column_offset < 0 ||
                         2 * floor_first_column_offset >= walls[reference_wall].columns)) {
    return fail("floor_first_column_offset leaves no floor columns");
  }
  if (num_coded < 0 || num_coded > 64) return fail("num_coded must be in 0..64");
  if (!(grid_bottom_mm >= 0.0) || !(wall_above_grid_mm >= 0.0) || !(floor_gap_mm >= 0.0)) {
    return fail("grid_bottom_mm, wall_above_grid_mm and floor_gap_mm must be >= 0");
  }
  if (!(survey_sigma_mm >= 0.0)) return fail("survey_sigma_mm must be >= 0");
  if (!(irregular_offset_mm >= 0.0 && irregular_offset_mm <= 0.5 * (pitch_mm - sheet_side_mm))) {
    return fail("irregular_offset_mm must be in [0, (pitch_mm - sheet_side_mm) / 2]");
  }
  return OkStatus();
}

int FieldPlane::MarkerAt(int column, int row) const {
  const int c = column - first_column, r = row - first_row;
  if (c < 0 || c >= num_columns || r < 0 || r >= num_rows) return -1;
  return cell_marker[static_cast<size_t>(r * num_columns + c)];
}

Eigen::Vector3d FieldPlane::GridPoint(int column, int row) const {
  const double pitch = width_mm / num_columns;
  return origin + (column - first_column + 0.5) * pitch * u + (row - first_row + 0.5) * pitch * v;
}

CellPlacement FieldPlane::Placement(int ci, int ri) const {
  if (cell_placement.empty()) return {};
  return cell_placement[static_cast<size_t>(ri * num_columns + ci)];
}

Eigen::Vector3d FieldPlane::MarkerPoint(int column, int row) const {
  const CellPlacement p = Placement(column - first_column, row - first_row);
  return GridPoint(column, row) + p.offset.x() * u + p.offset.y() * v + p.lift_mm * n;
}

Eigen::Vector3d FieldPlane::MarkerUAxis(int ci, int ri) const {
  const double turn = Placement(ci, ri).turn_rad;
  return std::cos(turn) * u + std::sin(turn) * v;
}

Eigen::Vector2d FieldPlane::PlaneCoordinates(const Eigen::Vector3d& x) const {
  const Eigen::Vector3d d = x - origin;
  return {d.dot(u), d.dot(v)};
}

bool FieldPlane::SurfaceContains(const Eigen::Vector2d& ab) const {
  return ab.x() >= surface_min.x() && ab.x() <= surface_max.x() && ab.y() >= surface_min.y() &&
         ab.y() <= surface_max.y();
}

Expected<SimField> MakeField(const FieldOptions& options, uint64_t seed) {
  if (const Status s = options.Validate(); !s.ok()) return s.failure();
  const FieldOptions& o = options;
  SimField sim;
  sim.options = o;

  // Walls: place the reference wall, then walk along the fold chain both ways.
  const int nw = static_cast<int>(o.walls.size());
  std::vector<Eigen::Vector3d> origins(static_cast<size_t>(nw)), us(static_cast<size_t>(nw));
  std::vector<int> first_columns(static_cast<size_t>(nw));
  const double top = o.grid_bottom_mm + o.wall_rows * o.pitch_mm;
  const auto ref = static_cast<size_t>(o.reference_wall);
  us[ref] = Eigen::Vector3d::UnitX();
  origins[ref] = {-0.5 * o.walls[ref].columns * o.pitch_mm, o.reference_distance_mm, top};
  for (size_t i = ref + 1; i < o.walls.size(); ++i) {
    const double turn = (180.0 - o.walls[i - 1].fold_deg) * kDegToRad;
    us[i] = RotateAboutUp(us[i - 1], -turn);
    origins[i] = origins[i - 1] + o.walls[i - 1].columns * o.pitch_mm * us[i - 1];
  }
  for (size_t i = ref; i-- > 0;) {
    const double turn = (180.0 - o.walls[i].fold_deg) * kDegToRad;
    us[i] = RotateAboutUp(us[i + 1], turn);
    origins[i] = origins[i + 1] - o.walls[i].columns * o.pitch_mm * us[i];
  }
  int column = 0;
  for (size_t i = 0; i < o.walls.size(); ++i) {
    first_columns[i] = column;
    sim.planes.push_back(
        MakeWall(o, fmt::format("wall{}", i), origins[i], us[i], column, o.walls[i].columns));
    column += o.walls[i].columns;
  }
  if (o.floor_rows > 0) {
    FieldPlane f;
    f.name = "floor";
    f.u = us[ref];
    f.n = kUp;
    f.v = f.u.cross(f.n);  // away from the reference wall, towards the viewer
    f.first_column = first_columns[ref] + o.floor_first_column_offset;
    f.num_columns = o.walls[ref].columns - 2 * o.floor_first_column_offset;
    f.first_row = o.wall_rows;
    f.num_rows = o.floor_rows;
    f.width_mm = f.num_columns * o.pitch_mm;
    f.height_mm = f.num_rows * o.pitch_mm;
    Eigen::Vector3d wall_base = origins[ref] + o.floor_first_column_offset * o.pitch_mm * us[ref];
    wall_base.z() = 0.0;
    f.origin = wall_base + o.floor_gap_mm * f.v;
    // The floor reaches under every wall; beyond the walls it is hidden.
    f.surface_min = f.surface_max = Eigen::Vector2d::Zero();
    for (const FieldPlane& wall : sim.planes) {
      for (const double along : {0.0, wall.width_mm}) {
        Eigen::Vector3d base = wall.origin + along * wall.u;
        base.z() = 0.0;
        const Eigen::Vector2d ab = f.PlaneCoordinates(base);
        f.surface_min = f.surface_min.cwiseMin(ab);
        f.surface_max = f.surface_max.cwiseMax(ab);
      }
    }
    f.surface_min -= Eigen::Vector2d::Constant(2000.0);
    f.surface_max += Eigen::Vector2d::Constant(2000.0);
    sim.planes.push_back(f);
  }

  // Off-lattice planes: their own random stream, so that a field without
  // them is the same as before they existed.
  Random offsets(MixSeed(seed, 9));
  for (FieldPlane& plane : sim.planes) {
    if (std::find(o.irregular_planes.begin(), o.irregular_planes.end(), plane.name) ==
        o.irregular_planes.end()) {
      continue;
    }
    plane.cell_placement.resize(static_cast<size_t>(plane.num_rows * plane.num_columns));
    for (CellPlacement& p : plane.cell_placement) {
      p.offset.x() = offsets.Uniform(-o.irregular_offset_mm, o.irregular_offset_mm);
      p.offset.y() = offsets.Uniform(-o.irregular_offset_mm, o.irregular_offset_mm);
    }
  }

  // Grid positions, plane by plane, row by row.
  const std::set<uint16_t> gaps(o.gaps.begin(), o.gaps.end());
  struct Position {
    int plane, column, row;
    Eigen::Vector3d x;
  };
  std::vector<Position> positions;
  for (size_t p = 0; p < sim.planes.size(); ++p) {
    FieldPlane& plane = sim.planes[p];
    plane.cell_marker.assign(static_cast<size_t>(plane.num_rows * plane.num_columns), -1);
    for (int r = plane.first_row; r < plane.first_row + plane.num_rows; ++r) {
      for (int c = plane.first_column; c < plane.first_column + plane.num_columns; ++c) {
        if (gaps.count(MakeExternalCode(c, r))) continue;
        positions.push_back({static_cast<int>(p), c, r, plane.MarkerPoint(c, r)});
      }
    }
  }
  if (static_cast<int>(positions.size()) < o.num_coded) {
    return MakeError(fmt::format("field options: {} grid positions cannot hold {} coded markers",
                                 positions.size(), o.num_coded));
  }

  Random random(MixSeed(seed, 1));
  // Farthest-point sampling spreads the coded markers evenly over the
  // planes in 3D, whatever their shapes.
  std::vector<bool> coded(positions.size(), false);
  std::vector<double> nearest(positions.size(), std::numeric_limits<double>::infinity());
  size_t next = positions.empty() ? 0 : random.Below(positions.size());
  for (int k = 0; k < o.num_coded; ++k) {
    coded[next] = true;
    size_t best = 0;
    double best_distance = -1.0;
    for (size_t i = 0; i < positions.size(); ++i) {
      nearest[i] = std::min(nearest[i], (positions[i].x - positions[next].x).squaredNorm());
      if (!coded[i] && nearest[i] > best_distance) {
        best_distance = nearest[i];
        best = i;
      }
    }
    next = best;
  }
  std::vector<int> codes(kNumInternalCodes);
  std::iota(codes.begin(), codes.end(), 0);
  for (size_t i = codes.size(); i > 1; --i) std::swap(codes[i - 1], codes[random.Below(i)]);

  size_t next_code = 0;
  for (size_t i = 0; i < positions.size(); ++i) {
    const Position& pos = positions[i];
    FieldPlane& plane = sim.planes[static_cast<size_t>(pos.plane)];
    FieldMarker m;
    m.code = MakeExternalCode(pos.column, pos.row);
    m.kind = coded[i] ? MarkerKind::kCoded : MarkerKind::kCommon;
    m.internal = coded[i] ? codes[next_code++] : -1;
    m.position = pos.x;
    m.normal = plane.n;
    m.u_axis = plane.u;
    plane.cell_marker[static_cast<size_t>((pos.row - plane.first_row) * plane.num_columns +
                                          pos.column - plane.first_column)] =
        static_cast<int>(sim.truth.markers.size());
    sim.truth.markers.push_back(m);
    sim.plane_of_marker.push_back(pos.plane);
  }
  sim.truth.pitch_mm = o.pitch_mm;
  sim.truth.coded_radius_mm = o.coded_radius_mm;
  sim.truth.common_side_mm = o.common_side_mm;
  sim.truth.Reindex();

  sim.surveyed = sim.truth;
  for (FieldMarker& m : sim.surveyed.markers) {
    *m.position +=
        Eigen::Vector3d(random.Normal(o.survey_sigma_mm), random.Normal(o.survey_sigma_mm),
                        random.Normal(o.survey_sigma_mm));
    if (o.survey_sigma_mm > 0.0) m.sigma_mm = o.survey_sigma_mm;
  }
  sim.surveyed.Reindex();
  return sim;
}

}  // namespace rigcal
