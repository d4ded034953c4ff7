// SPDX-License-Identifier: Apache-2.0
// rigcal target: printable SVG and PDF sheets of the markers at true size.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <array>
#include <charconv>
#include <filesystem>
#include <ostream>

#include "calib/board/board.h"
#include "calib/field/field.h"
#include "calib/target/sheet.h"
#include "calib/target/tiling.h"
#include "tools/rigcal/command.h"
#include "tools/rigcal/option_checks.h"
#include "util/escape.h"

namespace rigcal::cli {
namespace {

// "0-63", "1,5,9-12" -> the numbers; nullopt when malformed.
std::optional<std::vector<int>> ParseRanges(const std::string& text) {
  std::vector<int> out;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t comma = std::min(text.find(',', start), text.size());
    const std::string part = text.substr(start, comma - start);
    const size_t dash = part.find('-');
    int lo = 0, hi = 0;
    auto parse = [](const std::string& s, int* v) {
      const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), *v);
      return !s.empty() && ec == std::errc() && p == s.data() + s.size();
    };
    if (dash == std::string::npos) {
      if (!parse(part, &lo)) return std::nullopt;
      hi = lo;
    } else if (!parse(part.substr(0, dash), &lo) || !parse(part.substr(dash + 1), &hi) || hi < lo) {
      return std::nullopt;
    }
    for (int v = lo; v <= hi; ++v) out.push_back(v);
    start = comma + 1;
  }
  return out;
}

// --codes of a scale bar: two different coded markers of the field.
Expected<std::pair<const FieldMarker*, const FieldMarker*>> ParseScaleBarCodes(
    const Field& field, const std::string& field_path, const std::string& text) {
  const auto codes = ParseExternalCodeList(text);
  if (!codes.ok()) return MakeError("--codes: " + codes.error());
  if (codes->size() != 2) {
    return MakeError("scalebar: give --codes CODE_A,CODE_B (two coded markers of the field)");
  }
  std::array<const FieldMarker*, 2> markers{};
  for (size_t k = 0; k < 2; ++k) {
    const FieldMarker* m = field.FindByCode((*codes)[k]);
    if (m == nullptr || m->kind != MarkerKind::kCoded) {
      return MakeError(fmt::format("--codes: {} is not a coded marker of {}",
                                   FormatExternalCode((*codes)[k]), field_path));
    }
    markers[k] = m;
  }
  if (markers[0] == markers[1])
    return MakeError("--codes: a scale bar needs two different markers");
  return std::pair{markers[0], markers[1]};
}

// --plane: a plane row's plane name, else the index 'rigcal field' lists.
Expected<size_t> ChoosePlane(const std::vector<FieldPlaneLayout>& planes, const std::string& text) {
  for (size_t p = 0; p < planes.size(); ++p) {
    if (!planes[p].name.empty() && planes[p].name == text) return p;
  }
  size_t index = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), index);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size()) {
    std::string names;
    for (const FieldPlaneLayout& p : planes) {
      if (!p.name.empty()) names += (names.empty() ? "" : ", ") + p.name;
    }
    return MakeError(EscapeControlBytes(
        fmt::format("--plane '{}' is neither a plane of the field ({}) nor an index",
                    text.substr(0, 40), names.empty() ? "it names none" : names.substr(0, 200))));
  }
  return index;  // MakePlaneSheet says when there is no such plane
}

}  // namespace

int RunTargetCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Writes printable sheets at true size: 'coded' (chosen coded markers, internal and external "
      "code beside each), 'common' (common markers), 'plane' (the full layout of one plane of a "
      "field, listed by 'rigcal field', surveyed or plane rows), 'scalebar' (two coded markers of "
      "the field --separation-mm apart, with the distance line to add to the field once "
      "measured) or 'chessboard:COLSxROWS:SQUARE_MM' (the planar board "
      "'rigcal calibrate --target' takes). SVG (one file per page) and/or PDF. --tile cuts a "
      "large sheet into pages of office paper or strips of a roll, with overlap, registration "
      "marks and an index page. Every file written is listed.",
      "target");
  std::string kind, field_path, internal = "0-63", codes, svg, pdf, page = "a4", tile;
  int count = 0;
  double separation_mm = 0.0;
  std::string plane_choice = "0";
  MarkerSheetOptions options;
  TileOptions tiling;
  app.add_option("KIND", kind, "coded, common, plane, scalebar or chessboard:COLSxROWS:SQUARE_MM")
      ->required()
      ->check(CLI::Validator(
          [](const std::string& k) -> std::string {
            if (k == "coded" || k == "common" || k == "plane" || k == "scalebar") return {};
            const auto board = ParseBoardSpec(k);
            return board.ok() ? std::string() : board.error();
          },
          "KIND"));
  app.add_option(
      "--field", field_path,
      "field.csv: external codes, marker sizes, plane layout (needed for plane and scalebar; "
      "default: none)");
  app.add_option("--internal", internal, "coded: internal codes, e.g. 0-63 or 3,7,12-15")
      ->capture_default_str();
  app.add_option("--codes", codes,
                 "common: external codes CCRR, comma-separated (default: one marker without a "
                 "code); scalebar: the two coded markers' codes CODE_A,CODE_B (required there)");
  app.add_option(
      "--separation-mm", separation_mm,
      "scalebar: distance between the two markers' centres as printed (no default: required "
      "there)");
  app.add_option("--count", count, "common: markers without a code")
      ->capture_default_str()
      ->check(Within(0, 10000));
  app.add_option("--plane", plane_choice,
                 "plane: the plane's name (the field's plane column) or its index, as 'rigcal "
                 "field FIELD' lists them")
      ->capture_default_str();
  app.add_option("--radius-mm", options.coded_radius_mm,
                 "coded marker radius R (the field's coded_radius_mm when --field gives it)")
      ->capture_default_str();
  app.add_option("--side-mm", options.common_side_mm,
                 "common marker side S (the field's common_side_mm when --field gives it)")
      ->capture_default_str();
  app.add_option("--page", page,
                 "page of coded, common, chessboard and plane --pack sheets: a4, a3 or WxH (mm)")
      ->capture_default_str();
  app.add_option("--tile", tile,
                 "plane, chessboard: cut the true-size sheet into tiles of a4, a3, WxH (mm) or "
                 "roll:WIDTH (mm) (default: one page as large as the sheet)");
  bool pack = false;
  app.add_flag("--pack", pack,
               "plane: the plane's markers packed onto --page paper to cut out and tape up "
               "(a map page, then pieces that say where each goes), instead of the whole "
               "layout at true size");
  app.add_option("--overlap-mm", tiling.overlap_mm, "--tile: overlap of neighbouring tiles")
      ->capture_default_str();
  app.add_option("--svg", svg,
                 "SVG output; a sheet of several pages is written as NAME-1.svg, NAME-2.svg, ... "
                 "(no default: give --svg and/or --pdf)");
  app.add_option("--pdf", pdf, "PDF output, every page in one file (no default)");
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;
  auto fail = [&](const std::string& what) {
    io.err << "rigcal target: " << what << '\n';
    return kExitFailed;
  };
  auto usage = [&](const std::string& what) {
    io.err << "rigcal target: " << what << '\n';
    return kExitUsage;
  };
  if (svg.empty() && pdf.empty()) return usage("give --svg and/or --pdf");
  if (pack && kind != "plane") return usage("--pack is for plane sheets");
  if (pack && !tile.empty()) return usage("--pack and --tile exclude each other");
  const bool chessboard = kind.rfind("chessboard:", 0) == 0;
  if (!tile.empty()) {
    if (kind != "plane" && kind != "scalebar" && !chessboard) {
      return usage("--tile is for plane, scalebar and chessboard sheets");
    }
    if (!ParsePaper(tile, &tiling.paper_width_mm, &tiling.paper_height_mm)) {
      return usage("--tile '" + tile + "' is not a4, a3, WxH or roll:WIDTH");
    }
    if (const Status s = tiling.Validate(); !s.ok()) return usage(s.error());
  }
  double page_w = 0.0, page_h = 0.0;
  if (!ParsePaper(page, &page_w, &page_h) || page_h == 0.0) {
    return usage("--page '" + page + "' is not a4, a3 or WxH");
  }
  std::optional<Field> field;
  if (!field_path.empty()) {
    auto read = ReadFieldFile(field_path);
    if (!read.ok()) return fail(read.error());
    field = std::move(read).value();
  }

  Expected<Sheet> sheet = MakeError("");
  std::string title = kind;
  size_t plane_index = 0;
  std::string scalebar_note;
  if (kind == "scalebar") {
    if (!field) return usage("'scalebar' needs --field (its coded markers' codes)");
    if (!(separation_mm > 0.0)) return usage("'scalebar' needs --separation-mm");
    if (codes.empty()) return usage("'scalebar' needs --codes CODE_A,CODE_B");
    const auto pair = ParseScaleBarCodes(*field, field_path, codes);
    if (!pair.ok()) return fail(pair.error());
    ScaleBarSheetOptions o;
    o.code_a = pair->first->code;
    o.code_b = pair->second->code;
    o.internal_a = pair->first->internal;
    o.internal_b = pair->second->internal;
    o.separation_mm = separation_mm;
    o.coded_radius_mm = field->coded_radius_mm.value_or(options.coded_radius_mm);
    sheet = MakeScaleBarSheet(o);
    title =
        fmt::format("scale bar {}-{}", FormatExternalCode(o.code_a), FormatExternalCode(o.code_b));
    scalebar_note = fmt::format(
        "measure the distance between the centres of coded markers {} (int {}) and {} (int {}) "
        "once the bar is mounted (printed {:g} mm apart), then add to {}:\n  {}\n",
        FormatExternalCode(o.code_a), o.internal_a, FormatExternalCode(o.code_b), o.internal_b,
        separation_mm, field_path, ScaleBarDistanceLine(o.code_a, o.code_b));
  } else if (kind == "plane") {
    if (!field) return usage("'plane' needs --field");
    const std::vector<FieldPlaneLayout> planes = FieldPlanes(*field);
    const auto plane = ChoosePlane(planes, plane_choice);
    if (!plane.ok()) return fail(plane.error());
    plane_index = *plane;
    if (pack) {
      PackedPlaneOptions o;
      o.page_width_mm = page_w;
      o.page_height_mm = page_h;
      o.field_name = std::filesystem::path(field_path).filename().string();
      sheet = MakePackedPlaneSheet(*field, *plane, o);
    } else {
      sheet = MakePlaneSheet(*field, *plane);
    }
    const std::string name = *plane < planes.size() && !planes[*plane].name.empty()
                                 ? " '" + EscapeControlBytes(planes[*plane].name) + "'"
                                 : std::string();
    title = fmt::format("plane {}{} of {}", *plane, name,
                        std::filesystem::path(field_path).filename().string());
  } else if (chessboard) {
    const BoardSpec board = *ParseBoardSpec(kind);
    ChessboardSheetOptions o;
    o.columns = board.columns;
    o.rows = board.rows;
    o.square_mm = board.square_mm;
    if (tile.empty()) {
      // On the page, turned if it fits only that way.
      const Eigen::Vector2d need = ChessboardSheetSize(o);
      const bool upright = need.x() <= page_w && need.y() <= page_h;
      const bool turned = need.x() <= page_h && need.y() <= page_w;
      if (!upright && !turned) {
        return fail(fmt::format(
            "a {:.0f} x {:.0f} mm chessboard sheet does not fit on {} ({:.0f} x {:.0f} mm) "
            "either way: give a larger --page or --tile {}",
            need.x(), need.y(), page, page_w, page_h, page));
      }
      o.page_width_mm = upright ? page_w : page_h;
      o.page_height_mm = upright ? page_h : page_w;
    }
    sheet = MakeChessboardSheet(o);
  } else {
    options.page_width_mm = page_w;
    options.page_height_mm = page_h;
    options.field = field ? &*field : nullptr;
    if (kind == "coded") {
      const auto list = ParseRanges(internal);
      if (!list) return usage("--internal '" + internal + "' is not a list like 0-63 or 3,7");
      options.coded = *list;
    } else {
      options.unlabelled_common = count;
      if (!codes.empty()) {
        const auto parsed = ParseExternalCodeList(codes);
        if (!parsed.ok()) return fail("--codes: " + parsed.error());
        for (const uint16_t c : *parsed) {
          if (field && !field->FindByCode(c)) {
            return fail(fmt::format("--codes: {} is not in {}", FormatExternalCode(c), field_path));
          }
          options.common.push_back(c);
        }
      }
      if (options.common.empty() && count == 0) options.unlabelled_common = 1;
    }
    sheet = MakeMarkerSheet(options);
  }
  if (!sheet.ok()) return fail(sheet.error());
  const double full_w = sheet->pages[0].width_mm, full_h = sheet->pages[0].height_mm;
  if (!tile.empty()) {
    tiling.title = title;
    TileGrid grid;
    auto tiled = TileSheet(*sheet, tiling, &grid);
    if (!tiled.ok()) return fail(tiled.error());
    sheet = std::move(tiled);
    io.out << fmt::format(
        "{}: {:.0f} x {:.0f} mm at true size, tiled onto {} {} ({} x {}) of {:.0f} x {:.0f} mm, "
        "{:.0f} mm overlap, after an index page: {} pages\n",
        title, full_w, full_h, grid.count(), grid.roll ? "strip(s)" : "tile(s)", grid.columns,
        grid.rows, grid.paper.x(), grid.paper.y(), tiling.overlap_mm, sheet->pages.size());
  } else if (pack) {
    // Beside what tiling the layout at true size would take.
    std::string tiled;
    const auto layout = MakePlaneSheet(*field, plane_index);
    TileOptions paper;
    paper.paper_width_mm = page_w;
    paper.paper_height_mm = page_h;
    if (const auto grid =
            layout.ok() ? PlanTiles({layout->pages[0].width_mm, layout->pages[0].height_mm}, paper)
                        : Expected<TileGrid>(layout.failure());
        grid.ok()) {
      tiled = fmt::format(" (tiled at true size: {} pages)", grid->count() + 1);
    }
    io.out << fmt::format("{}: a map and {} sheet(s) of {:.0f} x {:.0f} mm to cut out{}\n", title,
                          sheet->pages.size() - 1, page_w, page_h, tiled);
  } else {
    io.out << fmt::format("{}: {} page(s) of {:.0f} x {:.0f} mm\n", title, sheet->pages.size(),
                          full_w, full_h);
  }
  const auto written = WriteSheet(*sheet, svg, pdf);
  if (!written.ok()) return fail(written.error());
  io.out << fmt::format("wrote {} file(s):\n", written->size());
  for (const WrittenFile& f : *written) {
    io.out << fmt::format("  {}  ({})\n", f.path.string(), f.holds);
  }
  io.out << scalebar_note;
  return kExitOk;
}

}  // namespace rigcal::cli
