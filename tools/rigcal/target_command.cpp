// rigcal target: printable SVG and PDF sheets of the markers at true size.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <charconv>
#include <ostream>

#include "calib/field/field.h"
#include "calib/target/sheet.h"
#include "tools/rigcal/command.h"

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

}  // namespace

int RunTargetCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Writes printable sheets at true size: 'coded' (chosen coded markers, internal and external "
      "code beside each), 'common' (common markers) or 'plane' (the full layout of one plane of a "
      "field). SVG and/or PDF.",
      "target");
  std::string kind, field_path, internal = "0-63", codes, svg, pdf, page = "a4";
  int count = 0;
  size_t plane = 0;
  MarkerSheetOptions options;
  app.add_option("KIND", kind, "coded, common or plane")
      ->required()
      ->check(CLI::IsMember({"coded", "common", "plane"}));
  app.add_option("--field", field_path, "field.csv: external codes, marker sizes, plane layout");
  app.add_option("--internal", internal, "coded: internal codes, e.g. 0-63 or 3,7,12-15")
      ->capture_default_str();
  app.add_option("--codes", codes, "common: external codes CCRR, comma-separated");
  app.add_option("--count", count, "common: markers without a code");
  app.add_option("--plane", plane, "plane: index of the plane (see the summary)");
  app.add_option("--radius-mm", options.coded_radius_mm, "coded marker radius R")
      ->capture_default_str();
  app.add_option("--side-mm", options.common_side_mm, "common marker side S")
      ->capture_default_str();
  app.add_option("--page", page, "a4, a3 or WxH in mm (coded, common)")->capture_default_str();
  app.add_option("--svg", svg, "SVG output (name-1.svg, ... for several pages)");
  app.add_option("--pdf", pdf, "PDF output");
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;
  auto fail = [&](const std::string& what) {
    io.err << "rigcal target: " << what << '\n';
    return kExitFailed;
  };
  if (svg.empty() && pdf.empty()) {
    io.err << "rigcal target: give --svg and/or --pdf\n";
    return kExitUsage;
  }
  std::optional<Field> field;
  if (!field_path.empty()) {
    auto read = ReadFieldFile(field_path);
    if (!read.ok()) return fail(read.error());
    field = std::move(read).value();
  }

  Expected<Sheet> sheet = MakeError("");
  if (kind == "plane") {
    if (!field) {
      io.err << "rigcal target: 'plane' needs --field\n";
      return kExitUsage;
    }
    sheet = MakePlaneSheet(*field, plane);
    if (sheet.ok()) {
      const std::vector<FieldPlaneLayout> planes = FieldPlanes(*field);
      io.out << fmt::format("{}: {} planes;", field_path, planes.size());
      for (size_t p = 0; p < planes.size(); ++p) {
        io.out << fmt::format(" {}: {} markers, n = ({:.3f}, {:.3f}, {:.3f}){}", p,
                              planes[p].markers.size(), planes[p].normal.x(), planes[p].normal.y(),
                              planes[p].normal.z(), p + 1 < planes.size() ? ";" : "\n");
      }
    }
  } else {
    if (page == "a4") {
      options.page_width_mm = 210.0;
      options.page_height_mm = 297.0;
    } else if (page == "a3") {
      options.page_width_mm = 297.0;
      options.page_height_mm = 420.0;
    } else if (std::sscanf(page.c_str(), "%lfx%lf", &options.page_width_mm,
                           &options.page_height_mm) != 2) {
      io.err << "rigcal target: --page '" << page << "' is not a4, a3 or WxH\n";
      return kExitUsage;
    }
    options.field = field ? &*field : nullptr;
    if (kind == "coded") {
      const auto list = ParseRanges(internal);
      if (!list) {
        io.err << "rigcal target: --internal '" << internal << "' is not a list like 0-63 or 3,7\n";
        return kExitUsage;
      }
      options.coded = *list;
    } else {
      options.unlabelled_common = count;
      if (!codes.empty()) {
        size_t start = 0;
        while (start <= codes.size()) {
          const size_t comma = std::min(codes.find(',', start), codes.size());
          const std::string one = codes.substr(start, comma - start);
          const auto parsed = ParseExternalCode(one);
          if (!parsed) return fail(fmt::format("--codes: '{}' is not four hex digits CCRR", one));
          if (field && !field->FindByCode(*parsed)) {
            return fail(fmt::format("--codes: {} is not in {}", one, field_path));
          }
          options.common.push_back(*parsed);
          start = comma + 1;
        }
      }
      if (options.common.empty() && count == 0) options.unlabelled_common = 1;
    }
    sheet = MakeMarkerSheet(options);
  }
  if (!sheet.ok()) return fail(sheet.error());
  if (const Status s = WriteSheet(*sheet, svg, pdf); !s.ok()) return fail(s.error());
  io.out << fmt::format("{} sheet: {} page(s), {:.0f} x {:.0f} mm{}{}\n", kind, sheet->pages.size(),
                        sheet->pages[0].width_mm, sheet->pages[0].height_mm,
                        svg.empty() ? "" : ", " + svg, pdf.empty() ? "" : ", " + pdf);
  return kExitOk;
}

}  // namespace rigcal::cli
