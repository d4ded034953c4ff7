// SPDX-License-Identifier: Apache-2.0
// rigcal field layout: an unsurveyed field.csv from a description of its
// planes (calib/field/field_layout.h), for printing with rigcal target plane.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <filesystem>
#include <ostream>
#include <regex>

#include "calib/field/field.h"
#include "calib/field/field_layout.h"
#include "tools/rigcal/command.h"
#include "util/escape.h"

namespace rigcal::cli {
namespace {

namespace fs = std::filesystem;

// "NAME:COLSxROWS:PITCH_MM[:FIRST_COL,FIRST_ROW]".
Expected<PlaneGrid> ParsePlaneSpec(const std::string& text) {
  static const std::regex spec(
      R"(^([^:]+):(\d{1,3})x(\d{1,3}):([0-9]*\.?[0-9]+)(?::(\d{1,3}),(\d{1,3}))?$)");
  std::smatch m;
  if (!std::regex_match(text, m, spec)) {
    return MakeError(EscapeControlBytes(
        fmt::format("--plane '{}' is not NAME:COLSxROWS:PITCH_MM[:FIRST_COL,FIRST_ROW] (e.g. "
                    "north:12x8:200:0,0)",
                    text.substr(0, 60))));
  }
  PlaneGrid p;
  p.name = m[1].str();
  p.columns = std::stoi(m[2].str());
  p.rows = std::stoi(m[3].str());
  p.pitch_mm = std::stod(m[4].str());
  if (m[5].matched) {
    p.first_column = std::stoi(m[5].str());
    p.first_row = std::stoi(m[6].str());
  }
  return p;
}

// "PLANE:C0[-C1],R0[-R1]" -> the plane's name and the gap.
Expected<std::pair<std::string, GridGap>> ParseGapSpec(const std::string& text) {
  static const std::regex spec(R"(^([^:]+):(\d{1,3})(?:-(\d{1,3}))?,(\d{1,3})(?:-(\d{1,3}))?$)");
  std::smatch m;
  if (!std::regex_match(text, m, spec)) {
    return MakeError(EscapeControlBytes(
        fmt::format("--gap '{}' is not PLANE:C0-C1,R0-R1 (columns and rows, e.g. north:3-4,0-6)",
                    text.substr(0, 60))));
  }
  GridGap g;
  g.first_column = std::stoi(m[2].str());
  g.last_column = m[3].matched ? std::stoi(m[3].str()) : g.first_column;
  g.first_row = std::stoi(m[4].str());
  g.last_row = m[5].matched ? std::stoi(m[5].str()) : g.first_row;
  return std::pair{m[1].str(), g};
}

// --out may replace a field file (a layout being redesigned), never anything
// else unless --force says so: a typo must not destroy a survey's notes or
// a result.
Status CheckOut(const fs::path& out, bool force) {
  std::error_code ec;
  if (fs::is_directory(out, ec)) return MakeError("--out " + out.string() + " is a directory");
  if (force || CheckFieldFileOut(out).ok()) return OkStatus();
  return MakeError("--out " + out.string() +
                   " exists and is not a field file: give --force to replace it");
}

}  // namespace

int RunFieldLayoutCommand(const std::vector<std::string>& raw_args, Io io) {
  CLI::App app(
      "Writes an unsurveyed field.csv (plane rows, docs/unsurveyed-fields.md) from a description "
      "of its planes: each plane a grid of COLS x ROWS positions PITCH_MM apart, position "
      "(column, row) holding the marker with external code CCRR (column and row in hex), at "
      "u = (column - FIRST_COL) x pitch, v = (row - FIRST_ROW) x pitch. Coded markers go every "
      "--coded-every positions along both, plus --coded; --gap leaves rectangles empty; --free "
      "adds coded markers on no plane (a scale bar, 'rigcal target scalebar'). The first plane "
      "is the object frame. Print each plane with 'rigcal target plane --field FIELD --plane "
      "NAME'.",
      "field layout");
  std::vector<std::string> plane_specs, gap_specs, distance_specs;
  std::string coded, free_codes, out;
  bool force = false;
  FieldLayout layout;
  app.add_option("--plane", plane_specs,
                 "a plane, NAME:COLSxROWS:PITCH_MM[:FIRST_COL,FIRST_ROW] (first column and row "
                 "default 0,0; planes must not share a column and row); repeat for each plane, "
                 "the first is the object frame")
      ->required();
  app.add_option("--coded-every", layout.coded_every,
                 "a coded marker where the column and the row offsets from the plane's first "
                 "position are both multiples of N (0: none by this rule)")
      ->capture_default_str();
  app.add_option("--coded", coded,
                 "further grid positions holding coded markers, external codes CCRR, "
                 "comma-separated (default: none)");
  app.add_option("--gap", gap_specs,
                 "grid positions left empty, PLANE:C0-C1,R0-R1 (columns and rows inclusive, "
                 "decimal); repeatable (default: none)");
  app.add_option("--free", free_codes,
                 "coded markers on no plane (a scale bar, a pillar), external codes CCRR not on "
                 "any plane, comma-separated (default: none)");
  app.add_option("--distance", distance_specs,
                 "a measured distance CODE_A,CODE_B,LENGTH_MM,SIGMA_MM between two markers' "
                 "centres; repeatable (default: none; it can be added to the file later)");
  app.add_option("--sigma-mm", layout.sigma_mm,
                 "standard deviation of each marker's nominal position within its plane: about "
                 "0.1 for markers printed on one sheet, a few mm for markers placed by hand")
      ->required();
  app.add_option("--sigma-n-mm", layout.sigma_n_mm,
                 "the same across the plane (unflatness) (default: --sigma-mm)");
  app.add_option("--coded-radius-mm", layout.coded_radius_mm,
                 "coded marker radius R (default: 0.2 x the smallest pitch)");
  app.add_option("--common-side-mm", layout.common_side_mm,
                 "common marker side S (default: 0.32 x the smallest pitch)");
  app.add_option("--out", out, "field.csv to write")->required();
  app.add_flag("--force", force, "replace --out even when it is not a field file");

  // The table chose this variant by the word "layout"; it is not an option.
  std::vector<std::string> args = raw_args;
  if (const auto word = std::find(args.begin(), args.end(), "layout"); word != args.end()) {
    args.erase(word);
  }
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;
  auto fail = [&](const std::string& what, int status = kExitFailed) {
    io.err << "rigcal field layout: " << what << '\n';
    return status;
  };

  for (const std::string& text : plane_specs) {
    auto plane = ParsePlaneSpec(text);
    if (!plane.ok()) return fail(plane.error(), kExitUsage);
    layout.planes.push_back(std::move(plane).value());
  }
  for (const std::string& text : gap_specs) {
    auto gap = ParseGapSpec(text);
    if (!gap.ok()) return fail(gap.error(), kExitUsage);
    const auto plane = std::find_if(layout.planes.begin(), layout.planes.end(),
                                    [&](const PlaneGrid& p) { return p.name == gap->first; });
    if (plane == layout.planes.end()) {
      return fail(EscapeControlBytes("--gap '" + text.substr(0, 60) + "' names no --plane"),
                  kExitUsage);
    }
    plane->gaps.push_back(gap->second);
  }
  for (const auto& [option, text, codes] :
       {std::tuple{"--coded", &coded, &layout.coded},
        std::tuple{"--free", &free_codes, &layout.free_coded}}) {
    if (text->empty()) continue;
    auto parsed = ParseExternalCodeList(*text);
    if (!parsed.ok()) return fail(std::string(option) + ": " + parsed.error(), kExitUsage);
    *codes = std::move(parsed).value();
  }
  for (const std::string& text : distance_specs) {
    auto distance = ParseFieldDistance(text);
    if (!distance.ok()) return fail("--distance: " + distance.error(), kExitUsage);
    layout.distances.push_back(*distance);
  }
  const auto field = LayOutField(layout);
  if (!field.ok()) return fail(field.error());
  // What is written must read back as the same field: the parser is the
  // judge of the file, not this command.
  const std::string text = FormatField(*field);
  if (const auto back = ParseField(text, out); !back.ok()) return fail(back.error());
  if (const Status s = CheckOut(out, force); !s.ok()) return fail(s.error());
  if (const Status s = WriteFieldFile(
          out, *field, force ? FieldFileReplace::kAnyFile : FieldFileReplace::kFieldFilesOnly);
      !s.ok())
    return fail(s.error());

  size_t coded_count = 0;
  for (const FieldMarker& m : field->markers) coded_count += m.kind == MarkerKind::kCoded;
  io.out << fmt::format(
      "wrote {}: {} markers ({} coded, internal 0-{}) on {} plane(s), {} free "
      "coded, {} distance(s); object frame: plane '{}'\n",
      out, field->markers.size(), coded_count, coded_count - 1, field->planes.size(),
      layout.free_coded.size(), field->distances.size(), EscapeControlBytes(field->planes[0]));
  for (const PlaneGrid& p : layout.planes) {
    const std::string name = EscapeControlBytes(p.name);
    io.out << fmt::format(
        "  {}: columns {}-{}, rows {}-{}, pitch {:g} mm; print: rigcal target plane --field {} "
        "--plane {} --pack --pdf {}.pdf\n",
        name, p.first_column, p.first_column + p.columns - 1, p.first_row, p.first_row + p.rows - 1,
        p.pitch_mm, out, name, name);
  }
  return kExitOk;
}

}  // namespace rigcal::cli
