// SPDX-License-Identifier: Apache-2.0
#pragma once
// The calibration field: field.csv of docs/formats.md (docs/unsurveyed-fields.md
// for the plane rows and distances).
//
// External codes are 16-bit: high byte the grid column, low byte the row,
// written as four upper-case hex digits CCRR. Coordinates are in mm in the
// field's right-handed object frame.
//
// A marker is one of:
//  - surveyed: `position` (x_mm, y_mm, z_mm) in the object frame;
//  - on a plane (unsurveyed): `on_plane`, its nominal (u, v) on a named
//    plane whose pose in space is unknown;
//  - free (coded markers only): neither, known by its internal code alone.
// A common marker is always surveyed or on a plane. The object frame of an
// unsurveyed field is that of its first plane (Field::planes[0]): X along
// +u, Y along -v, Z = X x Y towards the viewer, origin at (u, v) = (0, 0).

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "util/expected.h"

namespace rigcal {

enum class MarkerKind { kCommon, kCoded };

std::string_view MarkerKindName(MarkerKind kind);

inline uint16_t MakeExternalCode(int column, int row) {
  return static_cast<uint16_t>(((column & 0xff) << 8) | (row & 0xff));
}
inline int ExternalCodeColumn(uint16_t code) { return code >> 8; }
inline int ExternalCodeRow(uint16_t code) { return code & 0xff; }

// "0A03" for column 10, row 3.
std::string FormatExternalCode(uint16_t code);
// Four hex digits (either case); nullopt otherwise.
std::optional<uint16_t> ParseExternalCode(std::string_view text);
// "0A03,0B03": comma-separated external codes; the error quotes the first
// that is not four hex digits.
Expected<std::vector<uint16_t>> ParseExternalCodeList(std::string_view text);

// How the labeller's reason (detections' "why") starts for a coded marker
// seen where the resection of the other labelled markers does not put its
// field point: a field row or a place on the wall that is wrong, rather
// than a code misread.
inline constexpr std::string_view kOffItsFieldPoint = "disagrees with the resection on ";

// Where a set of points lies and how far it spreads, robust to a few far
// off: `centre` is the per-axis median point, `distance[k]` point k's
// distance from it (mm, as the points), `typical` the median of those.
struct PointSpread {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  std::vector<double> distance;
  double typical = 0.0;
};
// Of `points` (or of the ones `use` indexes, in that order), at least one.
PointSpread SpreadAroundMedian(const std::vector<Eigen::Vector3d>& points,
                               const std::vector<size_t>* use = nullptr);

// Where a marker was meant to be on its plane: the `plane`, `u_mm`, `v_mm`,
// `sigma_mm`, `sigma_n_mm` columns of a plane row.
struct PlanePosition {
  size_t plane = 0;                                 // index into Field::planes
  Eigen::Vector2d uv_mm = Eigen::Vector2d::Zero();  // u along the columns, v along the rows
  double sigma_mm = 0.0;    // a-priori standard deviation of (u, v) within the plane
  double sigma_n_mm = 0.0;  // the same across the plane (unflatness)
};

struct FieldMarker {
  uint16_t code = 0;
  MarkerKind kind = MarkerKind::kCommon;
  int internal = -1;                        // 0-63 for coded markers, -1 otherwise
  std::optional<Eigen::Vector3d> position;  // mm, surveyed; never together with on_plane
  std::optional<double> sigma_mm;           // a-priori standard deviation of the survey
  // Per axis (sx_mm, sy_mm, sz_mm), as a self-calibration wrote them; read
  // and written back, not used.
  std::optional<Eigen::Vector3d> sigma_xyz_mm;
  std::optional<Eigen::Vector3d> normal;  // unit, towards the viewer
  std::optional<Eigen::Vector3d> u_axis;  // unit, the printed frame's +u
  std::optional<PlanePosition> on_plane;  // nominal position of an unsurveyed marker

  // A coded marker with neither a survey nor a plane position.
  bool free() const { return !position && !on_plane; }
};

// A `# distance=CODE_A,CODE_B,LENGTH_MM,SIGMA_MM` line: a measured distance
// between two markers' centres (a scale bar, a tape).
struct FieldDistance {
  uint16_t a = 0, b = 0;  // external codes, different, both in the field
  double length_mm = 0.0;
  double sigma_mm = 0.0;
};

struct Field {
  std::vector<FieldMarker> markers;
  std::optional<double> pitch_mm;         // grid pitch
  std::optional<double> coded_radius_mm;  // R
  std::optional<double> common_side_mm;   // S
  // Plane names in the order of their first row; planes[0] defines the
  // object frame of an unsurveyed field.
  std::vector<std::string> planes;
  std::vector<FieldDistance> distances;

  // True when every common marker has surveyed coordinates and no marker is
  // on a plane: everything that needs object coordinates works as it always
  // did. A field with plane rows needs the self-calibration.
  bool surveyed() const;

  // Index into `markers`, or nullptr.
  const FieldMarker* FindByCode(uint16_t code) const;
  const FieldMarker* FindByInternal(int internal) const;

  // Rebuilds the lookup tables; call after changing `markers`.
  void Reindex();

 private:
  std::unordered_map<uint16_t, size_t> by_code_;
  std::unordered_map<int, size_t> by_internal_;
};

// The value of a `# distance=` line, "CODE_A,CODE_B,LENGTH_MM,SIGMA_MM"; the
// error says what is wrong (the caller says where). The codes are not
// looked up.
Expected<FieldDistance> ParseFieldDistance(std::string_view text);

// OK for a surveyed field; for an unsurveyed one the refusal of a command that
// needs object coordinates, one line: "<source>: unsurveyed field (N plane
// rows on P planes): <what>".
Status RequireSurveyed(const Field& field, const std::string& source, std::string_view what);

// Parses field.csv text. `source` names the file in error messages, which
// read "<source>:<line>: <what is wrong>".
Expected<Field> ParseField(std::string_view text, const std::string& source);
Expected<Field> ReadFieldFile(const std::filesystem::path& path);

// Field -> field.csv text with every column, numbers written to round-trip;
// the plane columns (plane, u_mm, v_mm, sigma_n_mm) and distance lines only
// when the field has them, so a surveyed field is written as it always was.
std::string FormatField(const Field& field);
// The first line of every field file rigcal writes.
inline constexpr std::string_view kFieldFileMark = "# rigcal field file";

// Whether a field file may be written at `path`: nothing there, an empty
// file, or a field file (ReadFieldFile reads it); not a survey's notes, a
// result or a folder. The error names the path and what is there.
Status CheckFieldFileOut(const std::filesystem::path& path);

enum class FieldFileReplace { kFieldFilesOnly, kAnyFile };

// Written atomically: an existing file is replaced whole or not at all, and
// by default only a field file (CheckFieldFileOut); kAnyFile for a user's
// --force.
Status WriteFieldFile(const std::filesystem::path& path, const Field& field,
                      FieldFileReplace replace = FieldFileReplace::kFieldFilesOnly);

// A generated field (the virtual rig's) at `path`: written when nothing is
// there, kept when the same field is, refused when another one is.
Status WriteFieldFileOnce(const std::filesystem::path& path, const Field& field);

}  // namespace rigcal
