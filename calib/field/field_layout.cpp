// SPDX-License-Identifier: Apache-2.0
#include "calib/field/field_layout.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "util/escape.h"

namespace rigcal {
namespace {

constexpr int kMaxCodedMarkers = 64;  // internal codes 0-63 (docs/markers.md)
// Fewer points than this cannot give a plane's pose.
constexpr int kMinMarkersPerPlane = 3;

bool InGap(const PlaneGrid& plane, int column, int row) {
  return std::any_of(plane.gaps.begin(), plane.gaps.end(), [&](const GridGap& g) {
    return column >= g.first_column && column <= g.last_column && row >= g.first_row &&
           row <= g.last_row;
  });
}

Status CheckPlane(const PlaneGrid& p) {
  const std::string name = EscapeControlBytes(p.name.substr(0, 40));
  if (p.name.empty()) return MakeError("a plane needs a name");
  if (p.columns < 1 || p.rows < 1) {
    return MakeError(fmt::format("plane '{}': {} x {} grid positions", name, p.columns, p.rows));
  }
  if (!std::isfinite(p.pitch_mm) || p.pitch_mm <= 0.0) {
    return MakeError(fmt::format("plane '{}': pitch {} mm is not positive", name, p.pitch_mm));
  }
  if (p.first_column < 0 || p.first_row < 0 || p.first_column + p.columns > 256 ||
      p.first_row + p.rows > 256) {
    return MakeError(fmt::format(
        "plane '{}': columns {}-{} and rows {}-{} do not fit external codes CCRR (0-255 each)",
        name, p.first_column, p.first_column + p.columns - 1, p.first_row,
        p.first_row + p.rows - 1));
  }
  for (const GridGap& g : p.gaps) {
    if (g.first_column > g.last_column || g.first_row > g.last_row ||
        g.first_column < p.first_column || g.last_column >= p.first_column + p.columns ||
        g.first_row < p.first_row || g.last_row >= p.first_row + p.rows) {
      return MakeError(fmt::format(
          "plane '{}': gap columns {}-{}, rows {}-{} is not inside its columns {}-{}, rows {}-{}",
          name, g.first_column, g.last_column, g.first_row, g.last_row, p.first_column,
          p.first_column + p.columns - 1, p.first_row, p.first_row + p.rows - 1));
    }
  }
  return OkStatus();
}

}  // namespace

Expected<Field> LayOutField(const FieldLayout& layout) {
  if (layout.planes.empty()) return MakeError("a layout needs at least one plane");
  if (!std::isfinite(layout.sigma_mm) || layout.sigma_mm <= 0.0 ||
      !std::isfinite(layout.sigma_n_mm) || layout.sigma_n_mm < 0.0) {
    return MakeError("sigma_mm must be positive and sigma_n_mm positive (or 0: sigma_mm)");
  }
  if (layout.coded_every < 0) return MakeError("coded_every must be 0 (none) or positive");
  double smallest_pitch = INFINITY;
  std::set<std::string> names;
  for (const PlaneGrid& p : layout.planes) {
    if (const Status s = CheckPlane(p); !s.ok()) return s.failure();
    if (!names.insert(p.name).second) {
      return MakeError(fmt::format("plane '{}' is given twice", EscapeControlBytes(p.name)));
    }
    smallest_pitch = std::min(smallest_pitch, p.pitch_mm);
  }

  Field field;
  field.coded_radius_mm =
      layout.coded_radius_mm > 0.0 ? layout.coded_radius_mm : 0.2 * smallest_pitch;
  field.common_side_mm =
      layout.common_side_mm > 0.0 ? layout.common_side_mm : 0.32 * smallest_pitch;
  // A common marker's square is S wide, a coded disk 2R: either as wide as
  // the pitch would touch its neighbours.
  if (2.0 * *field.coded_radius_mm >= smallest_pitch || *field.common_side_mm >= smallest_pitch) {
    return MakeError(fmt::format(
        "markers of R {:g} mm and S {:g} mm do not fit a pitch of {:g} mm (need 2R and S < pitch)",
        *field.coded_radius_mm, *field.common_side_mm, smallest_pitch));
  }
  if (std::all_of(layout.planes.begin(), layout.planes.end(),
                  [&](const PlaneGrid& p) { return p.pitch_mm == smallest_pitch; })) {
    field.pitch_mm = smallest_pitch;  // field-wide only when every plane shares it
  }

  const std::set<uint16_t> coded_listed(layout.coded.begin(), layout.coded.end());
  std::map<uint16_t, std::string> plane_of_code;
  int internal = 0;
  auto next_internal = [&]() -> Expected<int> {
    if (internal >= kMaxCodedMarkers) {
      return MakeError(
          fmt::format("the layout needs more than {} coded markers (internal codes 0-63): "
                      "raise --coded-every, list fewer --coded or --free",
                      kMaxCodedMarkers));
    }
    return internal++;
  };
  for (size_t index = 0; index < layout.planes.size(); ++index) {
    const PlaneGrid& p = layout.planes[index];
    field.planes.push_back(p.name);
    int kept = 0;
    for (int row = p.first_row; row < p.first_row + p.rows; ++row) {
      for (int column = p.first_column; column < p.first_column + p.columns; ++column) {
        if (InGap(p, column, row)) continue;
        FieldMarker m;
        m.code = MakeExternalCode(column, row);
        const auto [other, fresh] = plane_of_code.emplace(m.code, p.name);
        if (!fresh) {
          return MakeError(EscapeControlBytes(
              fmt::format("planes '{}' and '{}' both hold grid position {} (column {}, row {}): "
                          "give them different first columns or rows",
                          other->second, p.name, FormatExternalCode(m.code), column, row)));
        }
        const int dc = column - p.first_column, dr = row - p.first_row;
        const bool by_rule =
            layout.coded_every > 0 && dc % layout.coded_every == 0 && dr % layout.coded_every == 0;
        if (by_rule || coded_listed.count(m.code)) {
          auto code = next_internal();
          if (!code.ok()) return code.failure();
          m.kind = MarkerKind::kCoded;
          m.internal = *code;
        }
        PlanePosition at;
        at.plane = index;
        at.uv_mm = {dc * p.pitch_mm, dr * p.pitch_mm};
        at.sigma_mm = layout.sigma_mm;
        at.sigma_n_mm = layout.sigma_n_mm > 0.0 ? layout.sigma_n_mm : layout.sigma_mm;
        m.on_plane = at;
        field.markers.push_back(m);
        ++kept;
      }
    }
    if (kept < kMinMarkersPerPlane) {
      return MakeError(EscapeControlBytes(
          fmt::format("plane '{}' keeps {} marker(s) after its gaps; a plane needs at least {}",
                      p.name, kept, kMinMarkersPerPlane)));
    }
  }
  for (const uint16_t code : layout.coded) {
    if (!plane_of_code.count(code)) {
      return MakeError(
          fmt::format("coded position {} is on no plane (or in a gap)", FormatExternalCode(code)));
    }
  }
  for (const uint16_t code : layout.free_coded) {
    if (const auto it = plane_of_code.find(code); it != plane_of_code.end()) {
      return MakeError(EscapeControlBytes(
          it->second.empty()
              ? fmt::format("free coded marker {} is given twice", FormatExternalCode(code))
              : fmt::format("free coded marker {} is also a grid position of plane '{}'",
                            FormatExternalCode(code), it->second)));
    }
    plane_of_code.emplace(code, "");
    FieldMarker m;
    m.code = code;
    m.kind = MarkerKind::kCoded;
    auto value = next_internal();
    if (!value.ok()) return value.failure();
    m.internal = *value;
    field.markers.push_back(m);
  }
  for (const FieldDistance& d : layout.distances) {
    for (const uint16_t code : {d.a, d.b}) {
      if (!plane_of_code.count(code)) {
        return MakeError(fmt::format("distance {}-{}: marker {} is not in the layout",
                                     FormatExternalCode(d.a), FormatExternalCode(d.b),
                                     FormatExternalCode(code)));
      }
    }
  }
  field.distances = layout.distances;
  field.Reindex();
  return field;
}

}  // namespace rigcal
