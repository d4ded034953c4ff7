#pragma once
// The surveyed calibration field: field.csv of docs/formats.md.
//
// External codes are 16-bit: high byte the grid column, low byte the row,
// written as four upper-case hex digits CCRR. Coordinates are in mm in the
// field's right-handed object frame.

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

struct FieldMarker {
  uint16_t code = 0;
  MarkerKind kind = MarkerKind::kCommon;
  int internal = -1;                        // 0-63 for coded markers, -1 otherwise
  std::optional<Eigen::Vector3d> position;  // mm; required for common markers
  std::optional<double> sigma_mm;           // a-priori standard deviation of the survey
  std::optional<Eigen::Vector3d> normal;    // unit, towards the viewer
  std::optional<Eigen::Vector3d> u_axis;    // unit, the printed frame's +u
};

struct Field {
  std::vector<FieldMarker> markers;
  std::optional<double> pitch_mm;         // grid pitch
  std::optional<double> coded_radius_mm;  // R
  std::optional<double> common_side_mm;   // S

  // Index into `markers`, or nullptr.
  const FieldMarker* FindByCode(uint16_t code) const;
  const FieldMarker* FindByInternal(int internal) const;

  // Rebuilds the lookup tables; call after changing `markers`.
  void Reindex();

 private:
  std::unordered_map<uint16_t, size_t> by_code_;
  std::unordered_map<int, size_t> by_internal_;
};

// Parses field.csv text. `source` names the file in error messages, which
// read "<source>:<line>: <what is wrong>".
Expected<Field> ParseField(std::string_view text, const std::string& source);
Expected<Field> ReadFieldFile(const std::filesystem::path& path);

// Field -> field.csv text with every column, numbers written to round-trip.
std::string FormatField(const Field& field);
// Written atomically: an existing file is replaced whole or not at all.
Status WriteFieldFile(const std::filesystem::path& path, const Field& field);

}  // namespace rigcal
