// SPDX-License-Identifier: Apache-2.0
#pragma once
// Synthetic calibration fields: a room of folded walls and part of its floor,
// covered with the markers of docs/markers.md on one grid whose columns run on
// across the wall folds and whose rows run on from a wall onto the floor.
//
// Object frame (mm): Z up, the floor at Z = 0; the reference wall (the one
// the floor lies in front of) is centred on X = 0 at Y = reference_distance_mm
// and faces -Y, so a rig near the origin looks at it along +Y. The other
// walls fold towards the viewer (fold angle 90° = a square room corner).
//
// Every plane has its own grid frame: origin at its top-left corner as seen
// from the front, u right (towards increasing column), v down (towards
// increasing row), n = v × u towards the viewer, matching the printed frame
// of docs/markers.md. A grid position (column c, row r) of a plane lies at
// origin + (c - first_column + 0.5) pitch u + (r - first_row + 0.5) pitch v.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "calib/field/field.h"
#include "util/expected.h"

namespace rigcal {

struct WallSpec {
  int columns = 0;
  // Angle between this wall and the next one, measured inside the room
  // (degrees, in (0, 180]; 180 continues the wall flat). Ignored for the last.
  double fold_deg = 90.0;
};

struct FieldOptions {
  double pitch_mm = 250.0;
  double coded_radius_mm = 50.0;  // R
  double common_side_mm = 80.0;   // S
  // Every marker sits on a white sheet of this side (mm), centred on it.
  double sheet_side_mm = 200.0;

  // Walls left to right as seen from inside the room.
  std::vector<WallSpec> walls = {{12, 90.0}, {16, 90.0}, {12, 90.0}};
  int wall_rows = 9;
  double grid_bottom_mm = 300.0;      // height of the lowest wall row's lower cell edge
  double wall_above_grid_mm = 300.0;  // wall surface above the top row's upper cell edge
  int reference_wall = 1;             // index into `walls`
  double reference_distance_mm = 2600.0;

  // Floor rows in front of the reference wall; their row numbers continue
  // the wall's. The floor grid starts floor_gap_mm in front of the wall.
  int floor_rows = 4;
  int floor_first_column_offset = 2;  // floor columns skipped at each side of the reference wall
  double floor_gap_mm = 100.0;

  int num_coded = 64;  // at most 64: every internal code at most once
  // External codes left empty (doors, gaps).
  std::vector<uint16_t> gaps;

  // Planes (by name: "wall0", ..., "floor") whose markers are not on one
  // regular lattice: each marker moves, with its sheet, off its grid position
  // by up to irregular_offset_mm along u and along v (uniform, from the
  // seed). At most (pitch_mm - sheet_side_mm) / 2, so sheets never overlap.
  std::vector<std::string> irregular_planes;
  double irregular_offset_mm = 0.0;

  // Standard deviation of the survey noise added to every coordinate in the
  // surveyed field (mm). The truth keeps the exact positions.
  double survey_sigma_mm = 0.5;

  Status Validate() const;
};

// How a marker and its white sheet sit off their grid position: moved by
// `offset` (along u, along v, mm), turned by `turn_rad` about the plane's
// normal (from u towards v) and standing `lift_mm` off the plane towards the
// viewer.
struct CellPlacement {
  Eigen::Vector2d offset = Eigen::Vector2d::Zero();
  double turn_rad = 0.0;
  double lift_mm = 0.0;
};

// A finite plane of the field with its grid.
struct FieldPlane {
  std::string name;        // "wall0", ..., "floor"
  Eigen::Vector3d origin;  // top-left corner of the grid area (mm)
  Eigen::Vector3d u, v, n;
  double width_mm = 0.0;   // extent along u
  double height_mm = 0.0;  // extent along v
  // The plane's visible surface (wall or floor, not just the grid) in plane
  // coordinates (along u, along v, mm): what the renderer paints and what
  // hides points behind it.
  Eigen::Vector2d surface_min = Eigen::Vector2d::Zero();
  Eigen::Vector2d surface_max = Eigen::Vector2d::Zero();
  int first_column = 0, num_columns = 0;
  int first_row = 0, num_rows = 0;
  // Marker index (into Field::markers) per grid cell, row-major
  // [row - first_row][column - first_column]; -1 for an empty cell.
  std::vector<int> cell_marker;
  // Per grid cell (same order), how the marker and its sheet sit off the
  // lattice; empty when every marker sits on it.
  std::vector<CellPlacement> cell_placement;

  int MarkerAt(int column, int row) const;
  Eigen::Vector3d GridPoint(int column, int row) const;
  // Where the marker of a cell sits: GridPoint moved by the cell's placement.
  Eigen::Vector3d MarkerPoint(int column, int row) const;
  // The placement of the cell at plane coordinates' cell (ci, ri), none when
  // the plane has none.
  CellPlacement Placement(int ci, int ri) const;
  // The printed frame's +u of the marker of the cell (ci, ri): u turned by
  // the cell's turn towards v.
  Eigen::Vector3d MarkerUAxis(int ci, int ri) const;
  // In-plane coordinates (along u, along v, mm) of an object point.
  Eigen::Vector2d PlaneCoordinates(const Eigen::Vector3d& x) const;
  bool SurfaceContains(const Eigen::Vector2d& ab) const;
};

// How the markers of an unsurveyed room were placed (calib/sim/unsurveyed.h),
// as truth.json states it.
struct MarkerPlacement {
  std::string method;  // "hand" or "sheets"
  double sigma_in_mm = 0.0, sigma_across_mm = 0.0, sigma_turn_deg = 0.0;
  int sheet_columns = 0, sheet_rows = 0;  // "sheets": grid cells per sheet
};

struct SimField {
  FieldOptions options;
  std::vector<FieldPlane> planes;
  Field truth;  // exact positions, normals and u axes
  // What field.csv holds: the truth plus survey noise or, for an unsurveyed
  // room, the nominal field (plane rows).
  Field surveyed;
  std::vector<int> plane_of_marker;          // per marker of truth/surveyed (same order)
  std::optional<MarkerPlacement> placement;  // an unsurveyed room's
};

// Deterministic from `seed`: the coded positions (spread evenly by farthest-
// point sampling), the internal code of each and the survey noise.
Expected<SimField> MakeField(const FieldOptions& options, uint64_t seed);

}  // namespace rigcal
