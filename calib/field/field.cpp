// SPDX-License-Identifier: Apache-2.0
#include "calib/field/field.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <map>
#include <tuple>

#include "util/atomic_file.h"
#include "util/checked_file.h"
#include "util/escape.h"

namespace rigcal {
namespace {

// Tolerances for the geometric rules on normals and u axes: surveyed vectors
// are written with a few decimals, so "unit" and "perpendicular" are checked
// to 1e-3.
constexpr double kUnitTolerance = 1e-3;

// A survey's a-priori standard deviation: from a nanometre to a metre.
constexpr double kMinSigmaMm = 1e-6;
constexpr double kMaxSigmaMm = 1e3;

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

// Splits one CSV record. Fields may be double-quoted ("" inside is a quote).
// Returns false on an unterminated quote.
bool SplitCsv(std::string_view line, std::vector<std::string>* fields) {
  fields->clear();
  std::string current;
  bool quoted = false;
  bool was_quoted = false;
  for (size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          current.push_back('"');
          ++i;
        } else {
          quoted = false;
        }
      } else {
        current.push_back(c);
      }
    } else if (c == '"') {
      quoted = true;
      was_quoted = true;
    } else if (c == ',') {
      fields->push_back(was_quoted ? current : std::string(Trim(current)));
      current.clear();
      was_quoted = false;
    } else {
      current.push_back(c);
    }
  }
  if (quoted) return false;
  fields->push_back(was_quoted ? current : std::string(Trim(current)));
  return true;
}

std::optional<double> ParseDouble(std::string_view text) {
  text = Trim(text);
  if (text.empty()) return std::nullopt;
  if (text.front() == '+') text.remove_prefix(1);
  double value = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || ptr != text.data() + text.size() || !std::isfinite(value)) {
    return std::nullopt;
  }
  return value;
}

std::optional<int> ParseInt(std::string_view text) {
  text = Trim(text);
  int value = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || ptr != text.data() + text.size()) return std::nullopt;
  return value;
}

const std::array<std::string_view, 20> kColumns = {
    "code", "kind", "internal", "x_mm",  "y_mm", "z_mm", "sigma_mm",   "nx",    "ny",    "nz",
    "ux",   "uy",   "uz",       "plane", "u_mm", "v_mm", "sigma_n_mm", "sx_mm", "sy_mm", "sz_mm"};

// A value quoted from the file, cut short so that one absurd field keeps the
// message one readable line.
constexpr size_t kMaxShown = 40;

std::string Shown(std::string_view text) {
  if (text.size() <= kMaxShown) return std::string(text);
  return std::string(text.substr(0, kMaxShown)) + "...";
}

// Every '...' quoted value in a message cut to kMaxShown characters: a value
// of 100,000 characters is not echoed whole (issue 29, 10), whichever check
// quoted it.
std::string ShortenQuoted(const std::string& message) {
  std::string out;
  size_t pos = 0;
  while (pos < message.size()) {
    const size_t open = message.find('\'', pos);
    const size_t close = open == std::string::npos ? open : message.find('\'', open + 1);
    if (close == std::string::npos) break;
    out.append(message, pos, open + 1 - pos);
    out += Shown(std::string_view(message).substr(open + 1, close - open - 1));
    out += '\'';
    pos = close + 1;
  }
  if (pos < message.size()) out.append(message, pos, std::string::npos);
  return out;
}

// A standard deviation (mm): a finite positive number in the plausible
// range. The weight is 1/σ²: a σ of 1e-300 (or a denormal) overflows it to
// infinity, and one of kilometres is no survey. `what` names the marker or
// distance in the message.
Expected<double> CheckedSigma(std::string_view text, std::string_view column,
                              const std::string& what) {
  const auto value = ParseDouble(text);
  if (!value || *value <= 0) {
    return MakeError(
        fmt::format("{}: {} '{}' is not a positive number", what, column, Shown(text)));
  }
  if (*value < kMinSigmaMm || *value > kMaxSigmaMm) {
    return MakeError(fmt::format("{}: {} {} is outside the plausible {:g}-{:g} mm", what, column,
                                 Shown(text), kMinSigmaMm, kMaxSigmaMm));
  }
  return *value;
}

class FieldParser {
 public:
  explicit FieldParser(const std::string& source) : source_(source) {}

  Expected<Field> Parse(std::string_view text) {
    if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // UTF-8 BOM
    int line_number = 0;
    bool have_header = false;
    size_t start = 0;
    while (start <= text.size()) {
      size_t end = text.find('\n', start);
      if (end == std::string_view::npos) end = text.size();
      const std::string_view line = Trim(text.substr(start, end - start));
      ++line_number;
      start = end + 1;
      if (line.empty()) {
        if (end == text.size()) break;
        continue;
      }
      if (line.front() == '#') {
        if (auto st = ParseComment(line, line_number); !st.ok()) return st.failure();
      } else if (!have_header) {
        if (auto st = ParseHeader(line, line_number); !st.ok()) return st.failure();
        have_header = true;
      } else {
        if (auto st = ParseRecord(line, line_number); !st.ok()) return st.failure();
      }
      if (end == text.size()) break;
    }
    if (!have_header)
      return MakeError(source_ + ": no header line (expected columns code,kind,...)");
    if (field_.markers.empty()) return MakeError(source_ + ": no markers after the header");
    field_.Reindex();
    if (auto st = CheckDistances(); !st.ok()) return st.failure();
    if (auto st = CheckNothingFarAway(); !st.ok()) return st.failure();
    if (auto st = CheckSomethingToCalibrateAgainst(); !st.ok()) return st.failure();
    return std::move(field_);
  }

 private:
  Error Fail(int line, const std::string& what) const {
    return MakeError(
        EscapeControlBytes(fmt::format("{}:{}: {}", source_, line, ShortenQuoted(what))));
  }

  // Distances may name markers of rows below them, so their codes are
  // checked once every row is read.
  Status CheckDistances() const {
    for (size_t k = 0; k < field_.distances.size(); ++k) {
      const FieldDistance& d = field_.distances[k];
      for (const uint16_t code : {d.a, d.b}) {
        if (field_.FindByCode(code) == nullptr) {
          return Fail(distance_lines_[k], fmt::format("distance: marker {} is not in the field",
                                                      FormatExternalCode(code)));
        }
      }
    }
    return OkStatus();
  }

  // A surveyed point a thousand times farther from the others' centre than
  // they lie from it is a typo (a digit too many, metres for millimetres):
  // kept, it would stretch every resection that holds it. A field of 10 m
  // may have a point 10 km off its centre before this speaks.
  Status CheckNothingFarAway() const {
    std::vector<const FieldMarker*> surveyed;
    for (const FieldMarker& m : field_.markers) {
      if (m.position) surveyed.push_back(&m);
    }
    if (surveyed.size() < 4) return OkStatus();
    std::vector<Eigen::Vector3d> points;
    for (const FieldMarker* m : surveyed) points.push_back(*m->position);
    const PointSpread spread = SpreadAroundMedian(points);
    const std::vector<double>& values = spread.distance;
    const double typical = spread.typical;
    if (!(typical > 0.0)) return OkStatus();
    constexpr double kFar = 1000.0;
    for (size_t k = 0; k < surveyed.size(); ++k) {
      if (!(values[k] > kFar * typical)) continue;
      const FieldMarker& m = *surveyed[k];
      const auto line = line_of_code_.find(m.code);
      return Fail(line == line_of_code_.end() ? 0 : line->second,
                  fmt::format("marker {} at ({:g}, {:g}, {:g}) mm lies {:.3g} m from the centre of "
                              "the surveyed markers, more than {:g} times their median distance "
                              "from it ({:.3g} m): a typo in its coordinates?",
                              FormatExternalCode(m.code), m.position->x(), m.position->y(),
                              m.position->z(), values[k] / 1000.0, kFar, typical / 1000.0));
    }
    return OkStatus();
  }

  // Free coded markers alone fix neither a frame nor a shape: the field needs
  // surveyed coordinates or nominal plane positions somewhere.
  Status CheckSomethingToCalibrateAgainst() const {
    for (const FieldMarker& m : field_.markers) {
      if (m.position || m.on_plane) return OkStatus();
    }
    return MakeError(source_ +
                     ": no surveyed row (x_mm, y_mm, z_mm) and no plane row (plane, u_mm, v_mm): "
                     "nothing to calibrate against");
  }

  Status ParseDistance(std::string_view value, int line_number) {
    auto distance = ParseFieldDistance(value);
    if (!distance.ok()) return Fail(line_number, distance.error());
    field_.distances.push_back(*distance);
    distance_lines_.push_back(line_number);
    return OkStatus();
  }

  Expected<double> ParseSigma(std::string_view text, std::string_view column,
                              const std::string& what, int line_number) const {
    auto sigma = CheckedSigma(text, column, what);
    if (!sigma.ok()) return Fail(line_number, sigma.error());
    return sigma;
  }

  Status ParseComment(std::string_view line, int line_number) {
    std::string_view body = Trim(line.substr(1));
    const size_t eq = body.find('=');
    if (eq == std::string_view::npos) return OkStatus();  // a plain comment
    const std::string_view key = Trim(body.substr(0, eq));
    const std::string_view value = Trim(body.substr(eq + 1));
    if (key == "distance") return ParseDistance(value, line_number);
    std::optional<double>* target = nullptr;
    if (key == "pitch_mm") target = &field_.pitch_mm;
    if (key == "coded_radius_mm") target = &field_.coded_radius_mm;
    if (key == "common_side_mm") target = &field_.common_side_mm;
    if (target == nullptr) return OkStatus();  // other keys are free to add
    const auto parsed = ParseDouble(value);
    if (!parsed || *parsed <= 0) {
      return Fail(line_number, fmt::format("{} '{}' is not a positive number", key, value));
    }
    *target = *parsed;
    return OkStatus();
  }

  Status ParseHeader(std::string_view line, int line_number) {
    std::vector<std::string> names;
    if (!SplitCsv(line, &names)) return Fail(line_number, "header has an unterminated quote");
    column_count_ = names.size();
    for (size_t i = 0; i < names.size(); ++i) {
      for (const std::string_view known : kColumns) {
        if (names[i] != known) continue;
        if (index_.count(names[i])) {
          return Fail(line_number, fmt::format("header names column '{}' twice", names[i]));
        }
        index_[names[i]] = i;
      }
    }
    for (const char* required : {"code", "kind"}) {
      if (!index_.count(required)) {
        return Fail(line_number, fmt::format("header lacks required column '{}'", required));
      }
    }
    return OkStatus();
  }

  // The trimmed value of a column, empty when the column is absent.
  std::string_view Value(const std::vector<std::string>& fields, std::string_view column) const {
    const auto it = index_.find(std::string(column));
    return it == index_.end() ? std::string_view() : std::string_view(fields[it->second]);
  }

  // A triple of optional numeric columns: all three empty -> nullopt, all
  // three numbers -> the vector, anything else is an error.
  Status ParseTriple(const std::vector<std::string>& fields, int line_number,
                     const std::array<std::string_view, 3>& columns, const std::string& code,
                     std::optional<Eigen::Vector3d>* out) {
    int given = 0;
    Eigen::Vector3d v;
    for (int k = 0; k < 3; ++k) {
      const std::string_view text = Value(fields, columns[static_cast<size_t>(k)]);
      if (text.empty()) continue;
      const auto parsed = ParseDouble(text);
      if (!parsed) {
        return Fail(line_number, fmt::format("marker {}: {} '{}' is not a number", code,
                                             columns[static_cast<size_t>(k)], text));
      }
      v[k] = *parsed;
      ++given;
    }
    if (given == 0) return OkStatus();
    if (given != 3) {
      return Fail(line_number, fmt::format("marker {}: {}, {}, {} must be given together", code,
                                           columns[0], columns[1], columns[2]));
    }
    *out = v;
    return OkStatus();
  }

  // The plane columns of a row: all of plane, u_mm, v_mm or none. On a plane
  // row sigma_mm is the nominal position's σ within the plane and required
  // (a weight nobody chose would be a guess); sigma_n_mm defaults to it.
  Status ParsePlanePosition(const std::vector<std::string>& fields, int line_number,
                            const std::string& code_name, std::optional<double> sigma,
                            FieldMarker* marker) {
    const std::string_view plane = Value(fields, "plane");
    const std::string_view u = Value(fields, "u_mm"), v = Value(fields, "v_mm");
    const std::string_view sigma_n = Value(fields, "sigma_n_mm");
    if (plane.empty() && u.empty() && v.empty()) {
      if (!sigma_n.empty()) {
        return Fail(line_number,
                    fmt::format("marker {}: sigma_n_mm is only for plane rows (plane, u_mm, v_mm)",
                                code_name));
      }
      return OkStatus();
    }
    if (plane.empty() || u.empty() || v.empty()) {
      return Fail(line_number,
                  fmt::format("marker {}: plane, u_mm, v_mm must be given together", code_name));
    }
    if (marker->position) {
      return Fail(line_number, fmt::format("marker {}: both surveyed (x_mm, y_mm, z_mm) and on "
                                           "plane '{}' (u_mm, v_mm): give one",
                                           code_name, Shown(plane)));
    }
    PlanePosition at;
    for (const auto& [text, column, out] :
         {std::tuple{u, "u_mm", &at.uv_mm.x()}, std::tuple{v, "v_mm", &at.uv_mm.y()}}) {
      const auto value = ParseDouble(text);
      if (!value) {
        return Fail(line_number, fmt::format("marker {}: {} '{}' is not a number", code_name,
                                             column, Shown(text)));
      }
      *out = *value;
    }
    if (!sigma) {
      return Fail(line_number,
                  fmt::format("marker {}: plane row without sigma_mm (the nominal position's "
                              "standard deviation within the plane)",
                              code_name));
    }
    at.sigma_mm = *sigma;
    at.sigma_n_mm = *sigma;
    if (!sigma_n.empty()) {
      auto value = ParseSigma(sigma_n, "sigma_n_mm", "marker " + code_name, line_number);
      if (!value.ok()) return value.failure();
      at.sigma_n_mm = *value;
    }
    const auto known = std::find(field_.planes.begin(), field_.planes.end(), plane);
    at.plane = static_cast<size_t>(known - field_.planes.begin());
    if (known == field_.planes.end()) field_.planes.emplace_back(plane);
    marker->on_plane = at;
    return OkStatus();
  }

  Status ParseRecord(std::string_view line, int line_number) {
    std::vector<std::string> fields;
    if (!SplitCsv(line, &fields)) return Fail(line_number, "unterminated quote");
    if (fields.size() != column_count_) {
      return Fail(line_number,
                  fmt::format("{} fields, but the header has {}", fields.size(), column_count_));
    }
    FieldMarker marker;
    const std::string_view code_text = Value(fields, "code");
    const auto code = ParseExternalCode(code_text);
    if (!code) {
      return Fail(line_number,
                  fmt::format("code '{}' is not four hex digits CCRR (column, row)", code_text));
    }
    marker.code = *code;
    const std::string code_name = FormatExternalCode(*code);

    const std::string_view kind = Value(fields, "kind");
    if (kind == "common") {
      marker.kind = MarkerKind::kCommon;
    } else if (kind == "coded") {
      marker.kind = MarkerKind::kCoded;
    } else {
      return Fail(line_number, fmt::format("marker {}: kind '{}' is neither 'common' nor 'coded'",
                                           code_name, kind));
    }

    if (marker.kind == MarkerKind::kCoded) {
      const std::string_view internal = Value(fields, "internal");
      if (internal.empty()) {
        return Fail(line_number, fmt::format("coded marker {} has no internal code", code_name));
      }
      const auto value = ParseInt(internal);
      if (!value || *value < 0 || *value > 63) {
        return Fail(line_number, fmt::format("coded marker {}: internal code '{}' is not an "
                                             "integer in 0-63",
                                             code_name, internal));
      }
      marker.internal = *value;
    }

    if (auto st =
            ParseTriple(fields, line_number, {"x_mm", "y_mm", "z_mm"}, code_name, &marker.position);
        !st.ok()) {
      return st;
    }
    std::optional<double> sigma;
    if (const std::string_view text = Value(fields, "sigma_mm"); !text.empty()) {
      auto value = ParseSigma(text, "sigma_mm", "marker " + code_name, line_number);
      if (!value.ok()) return value.failure();
      sigma = *value;
    }
    if (auto st = ParsePlanePosition(fields, line_number, code_name, sigma, &marker); !st.ok()) {
      return st;
    }
    if (marker.kind == MarkerKind::kCommon && !marker.position && !marker.on_plane) {
      return Fail(line_number, fmt::format("common marker {} has no x_mm, y_mm, z_mm and no plane, "
                                           "u_mm, v_mm",
                                           code_name));
    }
    if (!marker.on_plane) marker.sigma_mm = sigma;

    if (auto st = ParseTriple(fields, line_number, {"sx_mm", "sy_mm", "sz_mm"}, code_name,
                              &marker.sigma_xyz_mm);
        !st.ok()) {
      return st;
    }
    if (marker.sigma_xyz_mm && !marker.position) {
      return Fail(line_number,
                  fmt::format("marker {}: sx_mm, sy_mm, sz_mm need x_mm, y_mm, z_mm", code_name));
    }
    if (auto st = ParseTriple(fields, line_number, {"nx", "ny", "nz"}, code_name, &marker.normal);
        !st.ok()) {
      return st;
    }
    if (auto st = ParseTriple(fields, line_number, {"ux", "uy", "uz"}, code_name, &marker.u_axis);
        !st.ok()) {
      return st;
    }
    for (const auto& [vec, name] : {std::pair{&marker.normal, "normal (nx, ny, nz)"},
                                    std::pair{&marker.u_axis, "u axis (ux, uy, uz)"}}) {
      if (*vec && std::abs((*vec)->norm() - 1.0) > kUnitTolerance) {
        return Fail(line_number, fmt::format("marker {}: {} has length {:.6g}, not 1", code_name,
                                             name, (*vec)->norm()));
      }
    }
    if (marker.normal && marker.u_axis &&
        std::abs(marker.normal->dot(*marker.u_axis)) > kUnitTolerance) {
      return Fail(line_number,
                  fmt::format("marker {}: u axis is not perpendicular to the normal", code_name));
    }

    if (const auto it = line_of_code_.find(marker.code); it != line_of_code_.end()) {
      return Fail(line_number,
                  fmt::format("code {} repeats the marker of line {}", code_name, it->second));
    }
    if (marker.internal >= 0) {
      if (const auto it = line_of_internal_.find(marker.internal); it != line_of_internal_.end()) {
        return Fail(line_number, fmt::format("internal code {} repeats the coded marker of line {}",
                                             marker.internal, it->second));
      }
      line_of_internal_[marker.internal] = line_number;
    }
    line_of_code_[marker.code] = line_number;
    field_.markers.push_back(std::move(marker));
    return OkStatus();
  }

  std::string source_;
  Field field_;
  size_t column_count_ = 0;
  std::map<std::string, size_t> index_;
  std::map<uint16_t, int> line_of_code_;
  std::map<int, int> line_of_internal_;
  std::vector<int> distance_lines_;  // the line of each of field_.distances
};

// A CSV field as written: quoted when it holds a separator, a quote or
// surrounding blanks that an unquoted field would lose.
std::string CsvField(const std::string& text) {
  const bool plain =
      text.find_first_of(",\"") == std::string::npos && Trim(text).size() == text.size();
  if (plain) return text;
  std::string out = "\"";
  for (const char c : text) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + '"';
}

}  // namespace

Expected<FieldDistance> ParseFieldDistance(std::string_view text) {
  std::vector<std::string> parts;
  if (!SplitCsv(text, &parts) || parts.size() != 4) {
    return MakeError(
        fmt::format("distance '{}' is not CODE_A,CODE_B,LENGTH_MM,SIGMA_MM", Shown(text)));
  }
  FieldDistance d;
  const auto a = ParseExternalCode(parts[0]), b = ParseExternalCode(parts[1]);
  for (const auto& [code, part] : {std::pair{a, parts[0]}, std::pair{b, parts[1]}}) {
    if (!code) {
      return MakeError(fmt::format("distance: code '{}' is not four hex digits CCRR", Shown(part)));
    }
  }
  d.a = *a;
  d.b = *b;
  const std::string name =
      fmt::format("distance {}-{}", FormatExternalCode(d.a), FormatExternalCode(d.b));
  if (d.a == d.b) {
    return MakeError(fmt::format("distance: names marker {} twice (from a marker to itself)",
                                 FormatExternalCode(d.a)));
  }
  const auto length = ParseDouble(parts[2]);
  if (!length || *length <= 0) {
    return MakeError(
        fmt::format("{}: length '{}' is not a positive number", name, Shown(parts[2])));
  }
  d.length_mm = *length;
  auto sigma = CheckedSigma(parts[3], "sigma", name);
  if (!sigma.ok()) return sigma.failure();
  d.sigma_mm = *sigma;
  return d;
}

std::string_view MarkerKindName(MarkerKind kind) {
  return kind == MarkerKind::kCoded ? "coded" : "common";
}

PointSpread SpreadAroundMedian(const std::vector<Eigen::Vector3d>& points,
                               const std::vector<size_t>* use) {
  const size_t n = use ? use->size() : points.size();
  auto point = [&](size_t k) -> const Eigen::Vector3d& { return points[use ? (*use)[k] : k]; };
  auto median = [](std::vector<double> values) {
    const auto middle = values.begin() + static_cast<long>(values.size() / 2);
    std::nth_element(values.begin(), middle, values.end());
    return *middle;
  };
  PointSpread spread;
  if (n == 0) return spread;
  std::vector<double> values(n);
  for (int a = 0; a < 3; ++a) {
    for (size_t k = 0; k < n; ++k) values[k] = point(k)(a);
    spread.centre(a) = median(values);
  }
  spread.distance.resize(n);
  for (size_t k = 0; k < n; ++k) spread.distance[k] = (point(k) - spread.centre).norm();
  spread.typical = median(spread.distance);
  return spread;
}

std::string FormatExternalCode(uint16_t code) { return fmt::format("{:04X}", code); }

std::optional<uint16_t> ParseExternalCode(std::string_view text) {
  if (text.size() != 4) return std::nullopt;
  unsigned value = 0;
  for (const char c : text) {
    unsigned digit;
    if (c >= '0' && c <= '9') {
      digit = static_cast<unsigned>(c - '0');
    } else if (c >= 'A' && c <= 'F') {
      digit = static_cast<unsigned>(c - 'A' + 10);
    } else if (c >= 'a' && c <= 'f') {
      digit = static_cast<unsigned>(c - 'a' + 10);
    } else {
      return std::nullopt;
    }
    value = value * 16 + digit;
  }
  return static_cast<uint16_t>(value);
}

Expected<std::vector<uint16_t>> ParseExternalCodeList(std::string_view text) {
  std::vector<uint16_t> codes;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = std::min(text.find(',', start), text.size());
    const std::string_view one = text.substr(start, comma - start);
    const auto code = ParseExternalCode(one);
    if (!code) {
      return MakeError(
          EscapeControlBytes(fmt::format("'{}' is not four hex digits CCRR", Shown(one))));
    }
    codes.push_back(*code);
    start = comma + 1;
  }
  return codes;
}

const FieldMarker* Field::FindByCode(uint16_t code) const {
  const auto it = by_code_.find(code);
  return it == by_code_.end() ? nullptr : &markers[it->second];
}

const FieldMarker* Field::FindByInternal(int internal) const {
  const auto it = by_internal_.find(internal);
  return it == by_internal_.end() ? nullptr : &markers[it->second];
}

void Field::Reindex() {
  by_code_.clear();
  by_internal_.clear();
  for (size_t i = 0; i < markers.size(); ++i) {
    by_code_[markers[i].code] = i;
    if (markers[i].kind == MarkerKind::kCoded) by_internal_[markers[i].internal] = i;
  }
}

bool Field::surveyed() const {
  return std::all_of(markers.begin(), markers.end(), [](const FieldMarker& m) {
    return !m.on_plane && (m.kind == MarkerKind::kCoded || m.position);
  });
}

Status RequireSurveyed(const Field& field, const std::string& source, std::string_view what) {
  if (field.surveyed()) return OkStatus();
  const size_t on_planes = static_cast<size_t>(std::count_if(
      field.markers.begin(), field.markers.end(), [](const FieldMarker& m) { return m.on_plane; }));
  return MakeError(EscapeControlBytes(
      fmt::format("{}: unsurveyed field ({} plane rows on {} {}): {}", source, on_planes,
                  field.planes.size(), field.planes.size() == 1 ? "plane" : "planes", what)));
}

Expected<Field> ParseField(std::string_view text, const std::string& source) {
  return FieldParser(source).Parse(text);
}

Expected<Field> ReadFieldFile(const std::filesystem::path& path) {
  auto text = ReadFile(path);
  if (!text.ok()) return text.failure();
  return ParseField(*text, path.string());
}

std::string FormatField(const Field& field) {
  std::string out = std::string(kFieldFileMark) + " (rigcal.field/1)\n";
  if (field.pitch_mm) out += fmt::format("# pitch_mm={}\n", *field.pitch_mm);
  if (field.coded_radius_mm) out += fmt::format("# coded_radius_mm={}\n", *field.coded_radius_mm);
  if (field.common_side_mm) out += fmt::format("# common_side_mm={}\n", *field.common_side_mm);
  for (const FieldDistance& d : field.distances) {
    out += fmt::format("# distance={},{},{},{}\n", FormatExternalCode(d.a), FormatExternalCode(d.b),
                       d.length_mm, d.sigma_mm);
  }
  // The plane columns only when some row needs them: a surveyed field's file
  // stays what it always was.
  const bool plane_columns = std::any_of(field.markers.begin(), field.markers.end(),
                                         [](const FieldMarker& m) { return m.on_plane; });
  // The per-axis σ of a field the self-calibration found, only when given.
  const bool axis_sigmas = std::any_of(field.markers.begin(), field.markers.end(),
                                       [](const FieldMarker& m) { return m.sigma_xyz_mm; });
  out += "code,kind,internal,x_mm,y_mm,z_mm,sigma_mm,nx,ny,nz,ux,uy,uz";
  out += plane_columns ? ",plane,u_mm,v_mm,sigma_n_mm" : "";
  out += axis_sigmas ? ",sx_mm,sy_mm,sz_mm\n" : "\n";
  auto triple = [](const std::optional<Eigen::Vector3d>& v) {
    return v ? fmt::format("{},{},{}", v->x(), v->y(), v->z()) : std::string(",,");
  };
  for (const FieldMarker& m : field.markers) {
    const std::optional<double> sigma = m.on_plane ? m.on_plane->sigma_mm : m.sigma_mm;
    out += fmt::format("{},{},{},{},{},{},{}", FormatExternalCode(m.code), MarkerKindName(m.kind),
                       m.kind == MarkerKind::kCoded ? std::to_string(m.internal) : std::string(),
                       triple(m.position), sigma ? fmt::format("{}", *sigma) : "", triple(m.normal),
                       triple(m.u_axis));
    if (plane_columns && m.on_plane) {
      const PlanePosition& p = *m.on_plane;
      out += fmt::format(",{},{},{},{}", CsvField(field.planes.at(p.plane)), p.uv_mm.x(),
                         p.uv_mm.y(), p.sigma_n_mm);
    } else if (plane_columns) {
      out += ",,,,";
    }
    if (axis_sigmas) out += "," + triple(m.sigma_xyz_mm);
    out += '\n';
  }
  return out;
}

Status CheckFieldFileOut(const std::filesystem::path& path) {
  if (const Status s = CheckReplaceable(path); !s.ok()) return s;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec) || std::filesystem::file_size(path, ec) == 0)
    return OkStatus();
  if (ReadFieldFile(path).ok()) return OkStatus();
  return MakeError(path.string() + ": exists and is not a field file; nothing is written over it",
                   EEXIST);
}

Status WriteFieldFile(const std::filesystem::path& path, const Field& field,
                      FieldFileReplace replace) {
  if (replace == FieldFileReplace::kFieldFilesOnly) {
    if (const Status s = CheckFieldFileOut(path); !s.ok()) return s;
  }
  return WriteFileAtomically(path, FormatField(field));
}

Status WriteFieldFileOnce(const std::filesystem::path& path, const Field& field) {
  const std::string text = FormatField(field);
  std::error_code ec;
  if (std::filesystem::exists(path, ec)) {
    const auto existing = ReadFile(path);
    if (existing.ok() && *existing == text) return OkStatus();
    return MakeError(path.string() +
                         ": exists and holds another field; the virtual rig's field is not "
                         "written over it (remove it, or give another path)",
                     EEXIST);
  }
  return WriteFileAtomically(path, text);
}

}  // namespace rigcal
