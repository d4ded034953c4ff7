// SPDX-License-Identifier: Apache-2.0
// Labelling against an unsurveyed field (docs/unsurveyed-fields.md): the
// field says where each marker was meant to be on its plane, not where the
// planes are. So nothing here relates two planes: each plane is labelled on
// its own by the labeller of label.cpp and label_field.cpp, against a field
// of that plane alone whose markers sit at their nominal (u, v) on the
// plane z = 0. The grids grow on that plane's lattice only, the resection
// of its labels is the plane's homography (refined as a camera, with the
// same worst-first check, group hypotheses and reasons as for a surveyed
// field), the guided matching, the propagation and the check of kinds are
// against that plane's nominal layout. A few mm between nominal and true
// positions are a few tenths of a pixel at the pitches the labeller works
// at; its tolerances are fractions of a pitch.
//
// The coded markers tie the planes together by their codes alone: every
// part holds every coded marker of the field, those of other planes (and
// free ones) without a position, so a plane's grid that reaches a coded
// marker of another plane where it has a marker of its own contradicts that
// marker as it would in a surveyed field. A coded marker that another part
// rejects is rejected, and its own plane is labelled again without it (the
// grid it grew there was as wrong as its code), unless the grid of another
// coded marker of its own plane confirms it there: then the grid that
// rejected it is the wrong one (a misprinted or misread code grows a grid
// of another plane in this plane's image).

#include <algorithm>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "calib/decode/label.h"
#include "calib/decode/label_internal.h"

namespace rigcal::decode::label_internal {
namespace {

// One part of an unsurveyed field: a plane, or the field's surveyed markers
// when it mixes them in.
struct FieldPart {
  std::string name;
  Field field;
};

FieldMarker WithoutPosition(FieldMarker m) {
  m.position.reset();
  m.sigma_mm.reset();
  m.normal.reset();
  m.u_axis.reset();
  m.on_plane.reset();
  return m;
}

// The parts: per plane, its markers at (u, -v, 0) in the plane's own frame
// (that of docs/unsurveyed-fields.md's object frame: X along +u, Y along
// -v, Z = X x Y towards the viewer, so the printed frame's +u is +X and its
// normal +Z); then, when the field has surveyed markers, those as surveyed.
// Each part holds every other coded marker without a position.
std::vector<FieldPart> SplitField(const Field& field) {
  std::vector<FieldPart> parts;
  auto add_part = [&](const std::string& name, auto&& own_of) {
    FieldPart part;
    part.name = name;
    part.field.pitch_mm = field.pitch_mm;
    part.field.coded_radius_mm = field.coded_radius_mm;
    part.field.common_side_mm = field.common_side_mm;
    for (const FieldMarker& m : field.markers) {
      if (std::optional<FieldMarker> own = own_of(m)) {
        part.field.markers.push_back(std::move(*own));
      } else if (m.kind == MarkerKind::kCoded) {
        part.field.markers.push_back(WithoutPosition(m));
      }
    }
    part.field.Reindex();
    parts.push_back(std::move(part));
  };
  for (size_t p = 0; p < field.planes.size(); ++p) {
    add_part("plane '" + field.planes[p] + "'",
             [p](const FieldMarker& m) -> std::optional<FieldMarker> {
               if (!m.on_plane || m.on_plane->plane != p) return std::nullopt;
               FieldMarker own = WithoutPosition(m);
               own.position = Eigen::Vector3d(m.on_plane->uv_mm.x(), -m.on_plane->uv_mm.y(), 0.0);
               own.normal = Eigen::Vector3d::UnitZ();
               own.u_axis = Eigen::Vector3d::UnitX();
               return own;
             });
  }
  if (std::any_of(field.markers.begin(), field.markers.end(),
                  [](const FieldMarker& m) { return m.position.has_value(); })) {
    add_part("the surveyed markers", [](const FieldMarker& m) -> std::optional<FieldMarker> {
      if (!m.position) return std::nullopt;
      return m;
    });
  }
  return parts;
}

// The part holding field marker `m` at a position; nullopt for a free one.
std::optional<size_t> PartOf(const Field& field, const FieldMarker& m) {
  if (m.on_plane) return m.on_plane->plane;
  if (m.position) return field.planes.size();  // the surveyed markers' part comes last
  return std::nullopt;
}

}  // namespace

ImageDetections LabelUnsurveyed(const std::vector<MeasuredMarker>& found, const Field& field,
                                const DecodeOptions& options, cv::Size image_size) {
  const std::vector<FieldPart> parts = SplitField(field);
  const size_t n = found.size();
  std::vector<std::vector<std::string>> prerejected(parts.size(), std::vector<std::string>(n));
  std::vector<PerDetection> runs(parts.size());
  std::vector<bool> stale(parts.size(), true);
  auto own_part = [&](size_t i) -> std::optional<size_t> {
    if (found[i].kind != MarkerKind::kCoded) return std::nullopt;
    const FieldMarker* own = field.FindByInternal(found[i].internal);
    return own != nullptr ? PartOf(field, *own) : std::nullopt;
  };
  std::map<int, int> readings;  // per internal code, the coded detections reading it
  for (const MeasuredMarker& m : found) {
    if (m.kind == MarkerKind::kCoded) ++readings[m.internal];
  }
  // Each pass adds at least one rejection to some part, at most one per
  // coded detection and part, so the passes end.
  for (size_t pass = 0; pass <= n * parts.size() + 1; ++pass) {
    for (size_t p = 0; p < parts.size(); ++p) {
      if (!stale[p]) continue;
      runs[p] = Labeller(found, parts[p].field, options, image_size, prerejected[p]).Label();
      stale[p] = false;
    }
    bool again = false;
    for (size_t i = 0; i < n; ++i) {
      const auto q = own_part(i);
      if (!q || !runs[*q].why[i].empty() || runs[*q].confirmed[i]) continue;
      for (size_t p = 0; p < parts.size(); ++p) {
        if (runs[p].why[i].empty()) continue;
        prerejected[*q][i] = runs[p].why[i] + " (on " + parts[p].name + ")";
        stale[*q] = again = true;
        break;
      }
    }
    // One internal code read twice in the image: a misprint or a misread.
    // Only a reading that the grid of another coded marker of its own plane
    // confirms can stand, and only when it is the one: an unconfirmed one
    // may be the misprint, its plane's position unknown, and when several
    // are confirmed nothing decides between them.
    // A free coded marker is on no plane that could confirm it.
    auto confirmed_reading = [&](size_t i) {
      const auto q = own_part(i);
      return q && runs[*q].confirmed[i];
    };
    std::map<int, std::vector<size_t>> standing;
    for (size_t i = 0; i < n; ++i) {
      if (found[i].kind != MarkerKind::kCoded || readings[found[i].internal] < 2) continue;
      const auto q = own_part(i);
      const bool rejected = q ? !runs[*q].why[i].empty()
                              : std::any_of(runs.begin(), runs.end(), [i](const PerDetection& run) {
                                  return !run.why[i].empty();
                                });
      if (!rejected) standing[found[i].internal].push_back(i);
    }
    for (const auto& [internal, dets] : standing) {
      const auto confirmed = std::count_if(dets.begin(), dets.end(), confirmed_reading);
      for (const size_t i : dets) {
        if (confirmed == 1 && confirmed_reading(i)) continue;
        for (size_t p = 0; p < parts.size(); ++p) {
          prerejected[p][i] = std::to_string(readings[internal]) +
                              " markers in the image read internal code " +
                              std::to_string(internal) +
                              (confirmed == 1 ? ": a misprint or a misread, and the grid of "
                                                "another reading's plane confirms that one"
                                              : ": a misprint or a misread, which no plane of "
                                                "an unsurveyed field decides");
          stale[p] = true;
        }
        again = true;
      }
    }
    if (!again) break;
  }

  PerDetection merged{std::vector<std::optional<uint16_t>>(n), std::vector<std::string>(n)};
  for (size_t i = 0; i < n; ++i) {
    std::string& why = merged.why[i];
    if (found[i].kind == MarkerKind::kCoded) {
      if (const auto q = own_part(i)) {
        // Its own plane decides; another part's rejection is already there.
        why = runs[*q].why[i];
        merged.labels[i] = runs[*q].labels[i];
        continue;
      }
      // Free, or not in the field: every part knows it by its code alone,
      // and any may reject it.
      const FieldMarker* own = field.FindByInternal(found[i].internal);
      for (const PerDetection& run : runs) {
        if (why.empty()) why = run.why[i];
      }
      if (why.empty() && own != nullptr) merged.labels[i] = own->code;
      continue;
    }
    // A common marker: only the part of its plane can label it; two parts
    // that both do leave nothing decided.
    std::optional<size_t> by;
    for (size_t p = 0; p < runs.size(); ++p) {
      if (!runs[p].labels[i]) continue;
      if (!by) {
        by = p;
        merged.labels[i] = runs[p].labels[i];
      } else if (*runs[p].labels[i] != *merged.labels[i]) {
        why = parts[*by].name + " labels it " + FormatExternalCode(*merged.labels[i]) + ", " +
              parts[p].name + " " + FormatExternalCode(*runs[p].labels[i]);
        merged.labels[i].reset();
        break;
      }
    }
  }
  return AssembleDetections(found, field, merged, image_size);
}

}  // namespace rigcal::decode::label_internal
