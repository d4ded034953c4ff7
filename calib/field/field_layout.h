// SPDX-License-Identifier: Apache-2.0
#pragma once
// An unsurveyed field designed rather than measured: planes of grid
// positions, each holding a common or a coded marker at its nominal (u, v),
// written as plane rows of field.csv (docs/unsurveyed-fields.md).
//
// Grid position (column, row) of a plane has the external code CCRR of that
// column and row (docs/markers.md) and the nominal position
//   u_mm = (column - first_column) * pitch_mm,  v_mm = (row - first_row) * pitch_mm,
// so each plane's (u, v) origin is its first grid position, u along the
// columns, v along the rows. The first plane is the object frame.

#include <cstdint>
#include <string>
#include <vector>

#include "calib/field/field.h"
#include "util/expected.h"

namespace rigcal {

// A rectangle of grid positions left empty (a door, a window), columns and
// rows inclusive, in the plane's column and row numbers.
struct GridGap {
  int first_column = 0, last_column = 0;
  int first_row = 0, last_row = 0;
};

struct PlaneGrid {
  std::string name;
  int columns = 0, rows = 0;  // grid positions along u and along v
  double pitch_mm = 0.0;
  int first_column = 0, first_row = 0;  // column and row of the (u, v) = (0, 0) position
  std::vector<GridGap> gaps;
};

struct FieldLayout {
  std::vector<PlaneGrid> planes;
  // A grid position whose column and row offsets from the plane's first
  // position are both multiples of coded_every holds a coded marker; 0: none
  // by this rule.
  int coded_every = 4;
  std::vector<uint16_t> coded;       // further grid positions that hold coded markers
  std::vector<uint16_t> free_coded;  // coded markers on no plane (a scale bar), by code
  double sigma_mm = 0.0;             // nominal position's σ within the plane
  double sigma_n_mm = 0.0;           // across the plane; 0: sigma_mm
  double coded_radius_mm = 0.0;      // R; 0: 0.2 × the smallest pitch
  double common_side_mm = 0.0;       // S; 0: 0.32 × the smallest pitch
  std::vector<FieldDistance> distances;
};

// The field of `layout`: markers plane by plane, row by row, then the free
// coded markers; internal codes 0, 1, ... in that order. Refused in one
// line: a bad plane, a code used twice (planes overlapping in CCRR), more
// than 64 coded markers, a coded position or distance naming no marker,
// markers larger than the pitch.
Expected<Field> LayOutField(const FieldLayout& layout);

}  // namespace rigcal
