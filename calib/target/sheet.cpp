// SPDX-License-Identifier: Apache-2.0
#include "calib/target/sheet.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>

#include "calib/report/svg.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

constexpr double kPointsPerMm = 72.0 / 25.4;
// Cut lines: 0.2 mm grey, 2 mm dashes 1.5 mm apart.
constexpr double kCutLineMm = 0.2, kCutDashMm = 2.0, kCutGapMm = 1.5;
// Control-point distance of a cubic Bézier quarter circle.
constexpr double kBezierCircle = 0.5522847498307936;

std::string XmlEscape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '&')
      out += "&amp;";
    else
      out += c;
  }
  return out;
}

std::string PdfEscape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    if (c == '(' || c == ')' || c == '\\') out += '\\';
    out += c;
  }
  return out;
}

void AddMarker(const PrintedMarker& marker, const Eigen::Vector2d& at, SheetPage* page) {
  for (PrintedShape s : marker.shapes) {
    s.centre += at;
    page->shapes.push_back(s);
  }
}

// A 100 mm bar in the page's bottom margin, or at the top of a band of
// `band` mm above it.
void AddScaleBar(SheetPage* page, double margin, double band = 0.0) {
  PrintedShape bar;
  bar.type = PrintedShape::Type::kRect;
  const double y =
      band > 0.0 ? page->height_mm - margin - band + 3.0 : page->height_mm - margin * 0.5;
  bar.centre = {margin + 50.0, y};
  bar.half_size = {50.0, 0.5};
  page->shapes.push_back(bar);
  page->texts.push_back({{margin + 102.0, y + 1.0}, 3.0, "100 mm (check the print scale)"});
}

std::string InternalBits(int internal) {
  std::string bits;
  for (int q = 5; q >= 0; --q) bits += ((internal >> q) & 1) ? '1' : '0';
  return bits;
}

}  // namespace

Status MarkerSheetOptions::Validate() const {
  if (!(page_width_mm > 0.0) || !(page_height_mm > 0.0) || !(margin_mm >= 0.0)) {
    return MakeError("sheet: page size must be > 0 and margin >= 0");
  }
  if (!(coded_radius_mm > 0.0) || !(common_side_mm > 0.0)) {
    return MakeError("sheet: marker sizes must be > 0");
  }
  for (const int c : coded) {
    if (c < 0 || c >= kNumInternalCodes) {
      return MakeError(fmt::format("sheet: internal code {} is not in 0..63", c));
    }
  }
  if (unlabelled_common < 0) return MakeError("sheet: unlabelled_common must be >= 0");
  return OkStatus();
}

Status PackOptions::Validate() const {
  if (!(page_width_mm > 0.0) || !(page_height_mm > 0.0) || !std::isfinite(page_width_mm) ||
      !std::isfinite(page_height_mm) || !(margin_mm >= 0.0)) {
    return MakeError("sheet: page size must be > 0 and margin >= 0");
  }
  return OkStatus();
}

double PieceBorder(double half_extent_mm) { return std::max(4.0, 0.2 * half_extent_mm); }

namespace {

constexpr double kPieceTextMm = 3.0;
constexpr double kPieceLineMm = 4.0;
// The bottom margin's scale bar and footer.
constexpr double kFooterMm = 10.0;

// A piece's size: the marker, its border and the lines of small print,
// wide enough for the longest line.
Eigen::Vector2d PieceSize(const PackedPiece& piece) {
  const double half = piece.print.HalfExtent(), border = PieceBorder(half);
  double text_width = 0.0;
  for (const std::string& line : piece.lines) {
    text_width = std::max(text_width, EstimatedTextWidth(line, kPieceTextMm) + 2.0);
  }
  return {std::max(2.0 * (half + border), text_width),
          2.0 * (half + border) + kPieceLineMm * static_cast<double>(piece.lines.size())};
}

// Where each piece goes: its page and its top-left corner, rows filled left
// to right and pages top to bottom, in the pieces' order.
struct Placement {
  size_t page = 0;
  Eigen::Vector2d corner = Eigen::Vector2d::Zero();
  double row_height = 0.0;
};

// Places `pieces` on pages of w x h mm; false when one does not fit at all.
bool PlacePieces(const std::vector<Eigen::Vector2d>& sizes, double w, double h, double margin,
                 std::vector<Placement>* out) {
  const double right = w - margin, bottom = h - margin - kFooterMm;
  out->assign(sizes.size(), {});
  size_t page = 0, row_start = 0;
  Eigen::Vector2d at(margin, margin);
  double row_height = 0.0;
  auto close_row = [&](size_t end) {
    for (size_t k = row_start; k < end; ++k) (*out)[k].row_height = row_height;
    row_start = end;
  };
  for (size_t i = 0; i < sizes.size(); ++i) {
    const Eigen::Vector2d size = sizes[i];
    if (size.x() > right - margin + 1e-9 || size.y() > bottom - margin + 1e-9) return false;
    if (at.x() + size.x() > right + 1e-9) {  // next row
      close_row(i);
      at = {margin, at.y() + row_height};
      row_height = 0.0;
    }
    if (at.y() + size.y() > bottom + 1e-9) {  // next page
      close_row(i);
      ++page;
      at = {margin, margin};
      row_height = 0.0;
    }
    (*out)[i] = {page, at, 0.0};
    at.x() += size.x();
    row_height = std::max(row_height, size.y());
  }
  close_row(sizes.size());
  return true;
}

void AddDashedOutline(const Eigen::Vector2d& min, const Eigen::Vector2d& max, SheetPage* page) {
  page->cut_lines.push_back({min, {max.x(), min.y()}});
  page->cut_lines.push_back({{min.x(), max.y()}, max});
  page->cut_lines.push_back({min, {min.x(), max.y()}});
  page->cut_lines.push_back({{max.x(), min.y()}, max});
}

}  // namespace

Expected<Sheet> PackPieces(const std::vector<PackedPiece>& pieces, const PackOptions& o) {
  if (const Status s = o.Validate(); !s.ok()) return s.failure();
  if (pieces.empty()) return MakeError("sheet: no markers chosen");
  // Tallest first, in the given order among equals: rows of one size waste
  // least.
  std::vector<size_t> order(pieces.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::vector<Eigen::Vector2d> sizes;
  for (const PackedPiece& p : pieces) sizes.push_back(PieceSize(p));
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return sizes[a].y() > sizes[b].y() + 1e-9; });
  {
    std::vector<Eigen::Vector2d> sorted;
    for (const size_t i : order) sorted.push_back(sizes[i]);
    sizes = std::move(sorted);
  }
  std::vector<Placement> upright, turned;
  const bool fits_upright =
      PlacePieces(sizes, o.page_width_mm, o.page_height_mm, o.margin_mm, &upright);
  const bool fits_turned =
      PlacePieces(sizes, o.page_height_mm, o.page_width_mm, o.margin_mm, &turned);
  if (!fits_upright && !fits_turned) {
    const Eigen::Vector2d biggest = std::accumulate(
        sizes.begin(), sizes.end(), Eigen::Vector2d(Eigen::Vector2d::Zero()),
        [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.cwiseMax(b); });
    return MakeError(fmt::format(
        "sheet: a {:.0f} x {:.0f} mm piece (marker, border, label) does not fit on a {:.0f} x "
        "{:.0f} mm page with {:.0f} mm margins either way: give a larger page",
        biggest.x(), biggest.y(), o.page_width_mm, o.page_height_mm, o.margin_mm));
  }
  const bool turn = !fits_upright || (fits_turned && turned.back().page < upright.back().page);
  const std::vector<Placement>& placed = turn ? turned : upright;
  const double w = turn ? o.page_height_mm : o.page_width_mm;
  const double h = turn ? o.page_width_mm : o.page_height_mm;
  const size_t pages = placed.back().page + 1;

  Sheet sheet;
  for (size_t p = 0; p < pages; ++p) {
    SheetPage page{w, h, {}, {}, {}, {}};
    AddScaleBar(&page, o.margin_mm, kFooterMm);
    std::string footer = fmt::format("sheet {} of {}; cut along the dashed lines",
                                     o.sheets_before + p + 1, o.sheets_before + pages);
    if (!o.footer.empty()) footer = o.footer + ", " + footer;
    page.texts.push_back({{o.margin_mm, h - o.margin_mm - 0.5}, 2.5, footer});
    sheet.pages.push_back(std::move(page));
  }
  for (size_t i = 0; i < pieces.size(); ++i) {
    const Placement& at = placed[i];
    SheetPage& page = sheet.pages[at.page];
    const PackedPiece& piece = pieces[order[i]];
    const double half = piece.print.HalfExtent(), border = PieceBorder(half);
    const Eigen::Vector2d centre = at.corner + Eigen::Vector2d(0.5 * sizes[i].x(), border + half);
    AddMarker(piece.print, centre, &page);
    double baseline = centre.y() + half + border + kPieceTextMm - 0.5;
    for (const std::string& line : piece.lines) {
      page.texts.push_back({{at.corner.x() + 1.0, baseline}, kPieceTextMm, line});
      baseline += kPieceLineMm;
    }
    AddDashedOutline(at.corner, at.corner + Eigen::Vector2d(sizes[i].x(), at.row_height), &page);
  }
  return sheet;
}

Expected<Sheet> MakeMarkerSheet(const MarkerSheetOptions& in) {
  if (const Status s = in.Validate(); !s.ok()) return s.failure();
  MarkerSheetOptions o = in;
  if (o.field) {
    if (o.field->coded_radius_mm) o.coded_radius_mm = *o.field->coded_radius_mm;
    if (o.field->common_side_mm) o.common_side_mm = *o.field->common_side_mm;
  }
  std::vector<PackedPiece> pieces;
  for (const int c : o.coded) {
    std::string text = fmt::format("int {} ({})", c, InternalBits(c));
    if (o.field) {
      if (const FieldMarker* m = o.field->FindByInternal(c)) {
        text += " ext " + FormatExternalCode(m->code);
      }
    }
    pieces.push_back({CodedMarkerPrint(c, o.coded_radius_mm), {text}});
  }
  const PrintedMarker common = CommonMarkerPrint(o.common_side_mm);
  for (const uint16_t code : o.common) {
    pieces.push_back({common, {"common ext " + FormatExternalCode(code)}});
  }
  for (int i = 0; i < o.unlabelled_common; ++i) pieces.push_back({common, {"common"}});
  PackOptions pack;
  pack.page_width_mm = o.page_width_mm;
  pack.page_height_mm = o.page_height_mm;
  pack.margin_mm = o.margin_mm;
  return PackPieces(pieces, pack);
}

std::vector<FieldPlaneLayout> FieldPlanes(const Field& field) {
  std::vector<FieldPlaneLayout> planes;
  std::vector<double> offsets;  // of the surveyed planes; NaN for named ones
  // Field::planes index -> index into `planes`.
  std::vector<size_t> named(field.planes.size(), SIZE_MAX);
  for (size_t i = 0; i < field.markers.size(); ++i) {
    const FieldMarker& m = field.markers[i];
    if (m.on_plane) {
      // Plane rows say their plane and their (u, v) on it; nothing to infer.
      size_t& p = named.at(m.on_plane->plane);
      if (p == SIZE_MAX) {
        p = planes.size();
        planes.push_back({});
        planes.back().name = field.planes[m.on_plane->plane];
        offsets.push_back(NAN);
      }
      planes[p].markers.push_back(i);
      planes[p].uv_mm.push_back(m.on_plane->uv_mm);
      continue;
    }
    if (!m.position || !m.normal || !m.u_axis) continue;
    const Eigen::Vector3d n = m.normal->normalized();
    const double offset = n.dot(*m.position);
    size_t p = 0;
    for (; p < planes.size(); ++p) {
      // Same plane: normals within 2.5° and offsets within 20 mm, which
      // survey noise and printed tolerances stay well inside.
      if (planes[p].name.empty() && planes[p].normal.dot(n) > 0.999 &&
          std::abs(offsets[p] - offset) < 20.0) {
        break;
      }
    }
    if (p == planes.size()) {
      FieldPlaneLayout layout;
      layout.normal = n;
      layout.u_axis = (*m.u_axis - m.u_axis->dot(n) * n).normalized();
      layout.v_axis = layout.u_axis.cross(n);  // v = u x n (docs/markers.md)
      planes.push_back(layout);
      offsets.push_back(offset);
    }
    planes[p].markers.push_back(i);
    planes[p].uv_mm.emplace_back(m.position->dot(planes[p].u_axis),
                                 m.position->dot(planes[p].v_axis));
  }
  return planes;
}

namespace {

// One plane's markers at true size on one page, `margin_mm` around them and
// 10 mm below for a scale bar, without the bar.
Expected<SheetPage> LayOutPlane(const Field& field, size_t plane, double margin_mm) {
  const std::vector<FieldPlaneLayout> planes = FieldPlanes(field);
  if (planes.empty()) {
    return MakeError(
        "field has no plane rows and no marker with position, normal and u axis: no plane to lay "
        "out");
  }
  if (plane >= planes.size()) {
    return MakeError(fmt::format("field has {} planes (0..{}); there is no plane {}", planes.size(),
                                 planes.size() - 1, plane));
  }
  if (!field.coded_radius_mm || !field.common_side_mm) {
    return MakeError(
        "field lacks '# coded_radius_mm=' or '# common_side_mm=': marker sizes unknown");
  }
  const FieldPlaneLayout& layout = planes[plane];
  const double r = *field.coded_radius_mm, s = *field.common_side_mm;
  const double half = std::max(r, 0.5 * s);
  const std::vector<Eigen::Vector2d>& uv = layout.uv_mm;
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(INFINITY), hi = -lo;
  for (const Eigen::Vector2d& at : uv) {
    lo = lo.cwiseMin(at);
    hi = hi.cwiseMax(at);
  }
  const Eigen::Vector2d origin = lo - Eigen::Vector2d::Constant(half + margin_mm);
  SheetPage page;
  page.width_mm = hi.x() - lo.x() + 2.0 * (half + margin_mm);
  page.height_mm = hi.y() - lo.y() + 2.0 * (half + margin_mm) + 10.0;
  const PrintedMarker common = CommonMarkerPrint(s);
  for (size_t k = 0; k < layout.markers.size(); ++k) {
    const FieldMarker& m = field.markers[layout.markers[k]];
    const Eigen::Vector2d centre = uv[k] - origin;
    AddMarker(m.kind == MarkerKind::kCoded ? CodedMarkerPrint(m.internal, r) : common, centre,
              &page);
    std::string text = FormatExternalCode(m.code);
    if (m.kind == MarkerKind::kCoded)
      text += fmt::format(" int {} ({})", m.internal, InternalBits(m.internal));
    page.texts.push_back({centre + Eigen::Vector2d(-half, half + 8.0), 6.0, text});
  }
  return page;
}

}  // namespace

Expected<Sheet> MakePlaneSheet(const Field& field, size_t plane, double margin_mm) {
  auto page = LayOutPlane(field, plane, margin_mm);
  if (!page.ok()) return page.failure();
  AddScaleBar(&*page, std::max(margin_mm, 12.0));
  Sheet sheet;
  sheet.pages.push_back(std::move(page).value());
  return sheet;
}

SheetClip ScaledShapes(const SheetPage& source, const Eigen::Vector2d& at, double scale) {
  SheetClip clip;
  clip.min = at;
  clip.max = at + scale * Eigen::Vector2d(source.width_mm, source.height_mm);
  for (PrintedShape s : source.shapes) {
    s.centre = at + scale * s.centre;
    s.radius *= scale;
    s.half_size *= scale;
    clip.shapes.push_back(s);
  }
  return clip;
}

namespace {

// The smallest of 1, 2, 2.5, 5 x 10^k at least `x` (a map's 1:N).
double NiceScaleDenominator(double x) {
  const double decade = std::pow(10.0, std::floor(std::log10(x)));
  for (const double step : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    if (step * decade >= x * (1.0 - 1e-9)) return step * decade;
  }
  return 10.0 * decade;
}

}  // namespace

Expected<Sheet> MakePackedPlaneSheet(const Field& field, size_t plane,
                                     const PackedPlaneOptions& o) {
  constexpr double kMargin = 8.0;
  // The true-size layout: its shapes make the map, its frame the positions.
  constexpr double kLayoutMargin = 0.0;
  const auto laid_out = LayOutPlane(field, plane, kLayoutMargin);
  if (!laid_out.ok()) return laid_out.failure();
  const SheetPage& layout_page = *laid_out;
  const FieldPlaneLayout layout = FieldPlanes(field)[plane];
  const double r = *field.coded_radius_mm, s = *field.common_side_mm;
  const double half = std::max(r, 0.5 * s);
  // Plane rows are placed in the plane's own (u, v) frame; a surveyed plane
  // from its layout's top-left corner (the projection's origin means
  // nothing on the wall).
  const bool plane_rows = !layout.name.empty();
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(INFINITY);
  for (const Eigen::Vector2d& at : layout.uv_mm) lo = lo.cwiseMin(at);
  const Eigen::Vector2d origin_uv = plane_rows ? Eigen::Vector2d::Zero() : lo;
  // uv -> layout page: as MakePlaneSheet lays it out.
  const Eigen::Vector2d page_from_uv = Eigen::Vector2d::Constant(half + kLayoutMargin) - lo;
  // "plane 'north'" or "plane 2" in titles; "north" or "plane 2" on the pieces.
  const std::string plane_name = plane_rows ? "'" + layout.name + "'" : std::to_string(plane);
  const std::string where = plane_rows ? layout.name : "plane " + plane_name;

  std::vector<PackedPiece> pieces;
  size_t coded = 0;
  const PrintedMarker common = CommonMarkerPrint(s);
  for (size_t k = 0; k < layout.markers.size(); ++k) {
    const FieldMarker& m = field.markers[layout.markers[k]];
    const Eigen::Vector2d uv = layout.uv_mm[k] - origin_uv;
    std::string first = FormatExternalCode(m.code);
    if (m.kind == MarkerKind::kCoded) {
      first += fmt::format("  int {} ({})", m.internal, InternalBits(m.internal));
      ++coded;
    } else {
      first += "  common";
    }
    pieces.push_back({m.kind == MarkerKind::kCoded ? CodedMarkerPrint(m.internal, r) : common,
                      {first, fmt::format("{}  u {:.0f}  v {:.0f} mm", where, uv.x(), uv.y())}});
  }
  PackOptions pack;
  pack.page_width_mm = o.page_width_mm;
  pack.page_height_mm = o.page_height_mm;
  pack.margin_mm = kMargin;
  pack.footer =
      fmt::format("plane {}{}", plane_name, o.field_name.empty() ? "" : " of " + o.field_name);
  pack.sheets_before = 1;  // the map
  auto packed = PackPieces(pieces, pack);
  if (!packed.ok()) return packed.failure();

  // The map, on paper of the same size, turned to suit the plane's shape.
  const Eigen::Vector2d extent(layout_page.width_mm, layout_page.height_mm);
  const bool wide = extent.x() >= extent.y();
  const bool page_wide = o.page_width_mm >= o.page_height_mm;
  const double w = wide == page_wide ? o.page_width_mm : o.page_height_mm;
  const double h = wide == page_wide ? o.page_height_mm : o.page_width_mm;
  SheetPage map{w, h, {}, {}, {}, {}};
  const size_t sheets = packed->pages.size();
  const std::vector<std::string> lines = {
      fmt::format("plane {}{}: {} markers ({} coded, {} common) on sheets 2-{}", plane_name,
                  o.field_name.empty() ? "" : " of " + o.field_name, pieces.size(), coded,
                  pieces.size() - coded, sheets + 1),
      "print at 100 % (no 'fit to page') and check the 100 mm bar; cut the pieces along the "
      "dashed lines;",
      plane_rows ? "tape each marker with its centre at the u, v its piece gives (mm from the "
                   "plane's origin; u right, v down),"
                 : "tape each marker with its centre at the u, v its piece gives (mm from the "
                   "layout's top-left marker; u right, v down),",
      "its printed top towards -v (up on this map), within the field's sigma_mm of that place."};
  double y = kMargin + 4.0;
  for (size_t i = 0; i < lines.size(); ++i) {
    map.texts.push_back({{kMargin, y}, i == 0 ? 4.0 : 3.0, lines[i]});
    y += i == 0 ? 6.0 : 4.5;
  }
  const Eigen::Vector2d map_min(kMargin + 6.0, y + 10.0);
  const Eigen::Vector2d room =
      Eigen::Vector2d(w, h) - map_min - Eigen::Vector2d(kMargin, kMargin + kFooterMm + 6.0);
  const double denominator =
      NiceScaleDenominator(std::max(extent.x() / room.x(), extent.y() / room.y()));
  const double k = 1.0 / denominator;
  map.clipped = ScaledShapes(layout_page, map_min, k);
  // Codes beside the markers, as large as the markers' spacing allows.
  double spacing = INFINITY;
  for (size_t a = 0; a < layout.uv_mm.size(); ++a) {
    for (size_t b = a + 1; b < layout.uv_mm.size(); ++b) {
      spacing = std::min(spacing, (layout.uv_mm[a] - layout.uv_mm[b]).norm());
    }
  }
  const double code_mm = std::clamp(std::isfinite(spacing) ? 0.22 * k * spacing : 3.0, 1.0, 3.0);
  for (size_t m = 0; m < layout.markers.size(); ++m) {
    const Eigen::Vector2d at = map_min + k * (layout.uv_mm[m] + page_from_uv);
    map.texts.push_back({at + Eigen::Vector2d(-1.2 * code_mm, k * half + 1.1 * code_mm), code_mm,
                         FormatExternalCode(field.markers[layout.markers[m]].code)});
  }
  // The axes beside the map, outside its markers: u along the top, v down
  // the left, each from a tick in line with the origin.
  const Eigen::Vector2d origin = map_min + k * (origin_uv + page_from_uv);
  const double arrow = 15.0, axis_gap = 3.0;
  auto bar = [&](const Eigen::Vector2d& from, const Eigen::Vector2d& to) {
    PrintedShape line;
    line.type = PrintedShape::Type::kRect;
    line.centre = 0.5 * (from + to);
    line.half_size = 0.5 * (to - from).cwiseAbs() + Eigen::Vector2d::Constant(0.15);
    map.shapes.push_back(line);
  };
  const double u_y = map_min.y() - axis_gap, v_x = map_min.x() - axis_gap;
  bar({origin.x(), u_y}, {origin.x() + arrow, u_y});
  bar({origin.x(), u_y - 1.5}, {origin.x(), u_y + 1.5});
  bar({v_x, origin.y()}, {v_x, origin.y() + arrow});
  bar({v_x - 1.5, origin.y()}, {v_x + 1.5, origin.y()});
  map.texts.push_back({{origin.x() + arrow + 1.0, u_y + 1.0}, 3.0, "u"});
  map.texts.push_back({{v_x - 1.0, origin.y() + arrow + 3.5}, 3.0, "v"});
  std::string at_origin;
  for (size_t m = 0; m < layout.markers.size(); ++m) {
    if ((layout.uv_mm[m] - origin_uv).norm() < 0.5) {
      at_origin = " (marker " + FormatExternalCode(field.markers[layout.markers[m]].code) + ")";
    }
  }
  map.texts.push_back({{kMargin, h - kMargin - kFooterMm - 2.0},
                       3.0,
                       fmt::format("map 1:{:g}: the layout, {:.0f} x {:.0f} mm; u = v = 0 in "
                                   "line with the ticks on the axes{}",
                                   denominator, extent.x(), extent.y(), at_origin)});
  AddScaleBar(&map, kMargin, kFooterMm);
  map.texts.push_back({{kMargin, h - kMargin - 0.5},
                       2.5,
                       fmt::format("{}, sheet 1 of {}: the map", pack.footer, sheets + 1)});

  Sheet sheet;
  sheet.pages.push_back(std::move(map));
  for (SheetPage& page : packed->pages) sheet.pages.push_back(std::move(page));
  return sheet;
}

Status ScaleBarSheetOptions::Validate() const {
  if (internal_a < 0 || internal_a >= kNumInternalCodes || internal_b < 0 ||
      internal_b >= kNumInternalCodes || internal_a == internal_b || code_a == code_b) {
    return MakeError("scale bar: two different coded markers (internal codes 0-63) are needed");
  }
  if (!(coded_radius_mm > 0.0) || !std::isfinite(coded_radius_mm)) {
    return MakeError("scale bar: the coded marker radius must be > 0");
  }
  // The disks and the quiet white ring the detector needs around each.
  if (!(separation_mm >= 3.0 * coded_radius_mm) || !std::isfinite(separation_mm)) {
    return MakeError(fmt::format(
        "scale bar: a separation of {:g} mm is too short for markers of radius {:g} mm (at "
        "least 3R = {:g} mm)",
        separation_mm, coded_radius_mm, 3.0 * coded_radius_mm));
  }
  if (!(margin_mm >= 0.0)) return MakeError("scale bar: the margin must be >= 0");
  return OkStatus();
}

std::string ScaleBarDistanceLine(uint16_t code_a, uint16_t code_b) {
  return fmt::format("# distance={},{},MEASURED_MM,SIGMA_MM", FormatExternalCode(code_a),
                     FormatExternalCode(code_b));
}

Expected<Sheet> MakeScaleBarSheet(const ScaleBarSheetOptions& o) {
  if (const Status s = o.Validate(); !s.ok()) return s.failure();
  const double r = o.coded_radius_mm;
  const double tick = std::max(0.4 * r, 5.0);  // tick length beyond the white ring
  const double ring = 0.2 * r;                 // white kept around each disk
  const double line_mm = 4.0, text_mm = 3.0;
  const std::vector<std::string> lines = {
      fmt::format("rigcal scale bar: coded markers {} (int {}) and {} (int {}), centres {:g} mm "
                  "apart as printed",
                  FormatExternalCode(o.code_a), o.internal_a, FormatExternalCode(o.code_b),
                  o.internal_b, o.separation_mm),
      "mount it rigid and flat, measure the distance between the two centres (the ticks) and "
      "add to field.csv:",
      ScaleBarDistanceLine(o.code_a, o.code_b)};
  SheetPage page;
  page.width_mm = o.separation_mm + 2.0 * (r + o.margin_mm);
  page.height_mm = 2.0 * (o.margin_mm + r + ring + tick) + lines.size() * line_mm;
  const double y = o.margin_mm + ring + tick + r;
  const Eigen::Vector2d a(o.margin_mm + r, y), b = a + Eigen::Vector2d(o.separation_mm, 0.0);
  AddMarker(CodedMarkerPrint(o.internal_a, r), a, &page);
  AddMarker(CodedMarkerPrint(o.internal_b, r), b, &page);
  PrintedShape hair;
  hair.type = PrintedShape::Type::kRect;
  hair.half_size = {0.15, 0.5 * tick};  // 0.3 mm wide
  for (const Eigen::Vector2d& centre : {a, b}) {
    for (const double side : {-1.0, 1.0}) {
      hair.centre = centre + Eigen::Vector2d(0.0, side * (r + ring + 0.5 * tick));
      page.shapes.push_back(hair);
    }
  }
  // Between the disks, clear of their white rings: the line to measure along.
  hair.half_size = {0.5 * (o.separation_mm - 2.0 * (r + ring)), 0.15};
  hair.centre = 0.5 * (a + b);
  page.shapes.push_back(hair);
  double baseline = y + r + ring + tick + o.margin_mm * 0.5 + text_mm;
  for (const std::string& text : lines) {
    page.texts.push_back({{o.margin_mm, baseline}, text_mm, text});
    baseline += line_mm;
  }
  Sheet sheet;
  sheet.pages.push_back(std::move(page));
  return sheet;
}

Status ChessboardSheetOptions::Validate() const {
  if (columns < 2 || rows < 2 || columns > 255 || rows > 255) {
    return MakeError("sheet: a chessboard has 2 to 255 inner corners per side");
  }
  if (!(square_mm > 0.0)) return MakeError("sheet: the square size must be > 0");
  if (!(page_width_mm >= 0.0) || !(page_height_mm >= 0.0) || !(margin_mm >= 0.0)) {
    return MakeError("sheet: page size and margin must be >= 0");
  }
  return OkStatus();
}

namespace {

// The white quiet zone around the squares (OpenCV's detector needs one); the
// label is printed small inside its lower part.
double QuietZone(const ChessboardSheetOptions& o) { return std::max(0.5 * o.square_mm, 6.0); }

// The board with its quiet zone (mm).
Eigen::Vector2d ChessboardExtent(const ChessboardSheetOptions& o) {
  const double quiet = QuietZone(o);
  return {(o.columns + 1) * o.square_mm + 2.0 * quiet, (o.rows + 1) * o.square_mm + 2.0 * quiet};
}

}  // namespace

Eigen::Vector2d ChessboardSheetSize(const ChessboardSheetOptions& o) {
  return ChessboardExtent(o) + Eigen::Vector2d::Constant(2.0 * o.margin_mm);
}

Expected<Sheet> MakeChessboardSheet(const ChessboardSheetOptions& o) {
  if (const Status s = o.Validate(); !s.ok()) return s.failure();
  const Eigen::Vector2d need = ChessboardSheetSize(o);
  SheetPage page;
  page.width_mm = o.page_width_mm > 0.0 ? o.page_width_mm : need.x();
  page.height_mm = o.page_height_mm > 0.0 ? o.page_height_mm : need.y();
  if (page.width_mm + 1e-9 < need.x() || page.height_mm + 1e-9 < need.y()) {
    return MakeError(fmt::format(
        "sheet: a {:.0f} x {:.0f} mm chessboard (with its quiet zone and margins) does not fit on "
        "a {:.0f} x {:.0f} mm page",
        need.x(), need.y(), page.width_mm, page.height_mm));
  }
  const double quiet = QuietZone(o);
  const Eigen::Vector2d board = ChessboardExtent(o);
  // Top-left corner of the first (black) square.
  const Eigen::Vector2d first = 0.5 * (Eigen::Vector2d(page.width_mm, page.height_mm) - board) +
                                Eigen::Vector2d::Constant(quiet);
  const double half = 0.5 * o.square_mm;
  for (int r = 0; r <= o.rows; ++r) {
    for (int c = 0; c <= o.columns; ++c) {
      if ((r + c) % 2 != 0) continue;
      PrintedShape square;
      square.type = PrintedShape::Type::kRect;
      square.centre = first + Eigen::Vector2d((c + 0.5) * o.square_mm, (r + 0.5) * o.square_mm);
      square.half_size = {half, half};
      page.shapes.push_back(square);
    }
  }
  const double text = std::min(3.0, 0.35 * quiet);
  page.texts.push_back(
      {{first.x(), first.y() + (o.rows + 1) * o.square_mm + 0.55 * quiet + 0.5 * text},
       text,
       fmt::format("chessboard:{}x{}:{:g}  {} x {} inner corners; every square {:g} mm (check "
                   "with a ruler); keep this white border, mount flat",
                   o.columns, o.rows, o.square_mm, o.columns, o.rows, o.square_mm)});
  Sheet sheet;
  sheet.pages.push_back(std::move(page));
  return sheet;
}

namespace {

void AppendSvg(const std::vector<PrintedShape>& shapes, const std::vector<SheetText>& texts,
               std::string* out) {
  for (const PrintedShape& s : shapes) {
    const char* fill = s.black ? "black" : "white";
    if (s.type == PrintedShape::Type::kDisk) {
      *out += fmt::format("<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"{}\"/>\n", s.centre.x(),
                          s.centre.y(), s.radius, fill);
    } else {
      *out += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{}\"/>\n",
                          s.centre.x() - s.half_size.x(), s.centre.y() - s.half_size.y(),
                          2.0 * s.half_size.x(), 2.0 * s.half_size.y(), fill);
    }
  }
  for (const SheetText& t : texts) {
    *out += fmt::format(
        "<text x=\"{}\" y=\"{}\" font-family=\"Helvetica, Arial, sans-serif\" font-size=\"{}\" "
        "fill=\"black\">{}</text>\n",
        t.position.x(), t.position.y(), t.size_mm, XmlEscape(t.text));
  }
}

// PDF content operators for shapes and texts on a page `h` mm high
// (points, y up from the bottom edge).
std::string PdfContent(const std::vector<PrintedShape>& shapes, const std::vector<SheetText>& texts,
                       double h) {
  auto pt = [](double mm) { return mm * kPointsPerMm; };
  std::string content;
  for (const PrintedShape& s : shapes) {
    content += s.black ? "0 g\n" : "1 g\n";
    const double cx = pt(s.centre.x()), cy = pt(h - s.centre.y());
    if (s.type == PrintedShape::Type::kDisk) {
      const double r = pt(s.radius), k = kBezierCircle * r;
      content += fmt::format("{:.4f} {:.4f} m\n", cx + r, cy);
      content += fmt::format("{:.4f} {:.4f} {:.4f} {:.4f} {:.4f} {:.4f} c\n", cx + r, cy + k,
                             cx + k, cy + r, cx, cy + r);
      content += fmt::format("{:.4f} {:.4f} {:.4f} {:.4f} {:.4f} {:.4f} c\n", cx - k, cy + r,
                             cx - r, cy + k, cx - r, cy);
      content += fmt::format("{:.4f} {:.4f} {:.4f} {:.4f} {:.4f} {:.4f} c\n", cx - r, cy - k,
                             cx - k, cy - r, cx, cy - r);
      content += fmt::format("{:.4f} {:.4f} {:.4f} {:.4f} {:.4f} {:.4f} c\nf\n", cx + k, cy - r,
                             cx + r, cy - k, cx + r, cy);
    } else {
      content += fmt::format("{:.4f} {:.4f} {:.4f} {:.4f} re f\n", cx - pt(s.half_size.x()),
                             cy - pt(s.half_size.y()), pt(2.0 * s.half_size.x()),
                             pt(2.0 * s.half_size.y()));
    }
  }
  content += "0 g\n";
  for (const SheetText& t : texts) {
    content += fmt::format("BT /F1 {:.3f} Tf {:.4f} {:.4f} Td ({}) Tj ET\n", pt(t.size_mm),
                           pt(t.position.x()), pt(h - t.position.y()), PdfEscape(t.text));
  }
  return content;
}

}  // namespace

std::string FormatSvg(const SheetPage& page) {
  std::string out = fmt::format(
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<!-- rigcal target sheet, true size: 1 user unit = 1 mm -->\n"
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{0}mm\" height=\"{1}mm\" "
      "viewBox=\"0 0 {0} {1}\">\n"
      "<rect x=\"0\" y=\"0\" width=\"{0}\" height=\"{1}\" fill=\"white\"/>\n",
      page.width_mm, page.height_mm);
  if (page.clipped) {
    const SheetClip& c = *page.clipped;
    out += fmt::format(
        "<defs><clipPath id=\"tile\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/>"
        "</clipPath></defs>\n<g clip-path=\"url(#tile)\">\n",
        c.min.x(), c.min.y(), c.max.x() - c.min.x(), c.max.y() - c.min.y());
    AppendSvg(c.shapes, c.texts, &out);
    out += "</g>\n";
  }
  AppendSvg(page.shapes, page.texts, &out);
  for (const SheetLine& l : page.cut_lines) {
    out += fmt::format(
        "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"#808080\" "
        "stroke-width=\"{}\" stroke-dasharray=\"{} {}\"/>\n",
        l.from.x(), l.from.y(), l.to.x(), l.to.y(), kCutLineMm, kCutDashMm, kCutGapMm);
  }
  out += "</svg>\n";
  return out;
}

std::string FormatPdf(const Sheet& sheet) {
  // Objects: 1 catalog, 2 page tree, 3 font, then a page and its content
  // stream per page. Coordinates in points, y up from the bottom edge.
  std::vector<std::string> objects(3);
  std::string kids;
  auto pt = [](double mm) { return mm * kPointsPerMm; };
  for (size_t p = 0; p < sheet.pages.size(); ++p) {
    const SheetPage& page = sheet.pages[p];
    const double h = page.height_mm;
    std::string content;
    if (page.clipped) {
      const SheetClip& c = *page.clipped;
      content +=
          fmt::format("q\n{:.4f} {:.4f} {:.4f} {:.4f} re W n\n", pt(c.min.x()), pt(h - c.max.y()),
                      pt(c.max.x() - c.min.x()), pt(c.max.y() - c.min.y()));
      content += PdfContent(c.shapes, c.texts, h) + "Q\n";
    }
    content += PdfContent(page.shapes, page.texts, h);
    if (!page.cut_lines.empty()) {
      content += fmt::format("q\n0.5 G {:.4f} w [{:.4f} {:.4f}] 0 d\n", pt(kCutLineMm),
                             pt(kCutDashMm), pt(kCutGapMm));
      for (const SheetLine& l : page.cut_lines) {
        content += fmt::format("{:.4f} {:.4f} m {:.4f} {:.4f} l S\n", pt(l.from.x()),
                               pt(h - l.from.y()), pt(l.to.x()), pt(h - l.to.y()));
      }
      content += "Q\n";
    }
    const size_t page_obj = objects.size() + 1;
    objects.push_back(fmt::format(
        "<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {:.4f} {:.4f}] /Resources << /Font << /F1 3 "
        "0 R >> >> /Contents {} 0 R >>",
        pt(page.width_mm), pt(page.height_mm), page_obj + 1));
    objects.push_back(
        fmt::format("<< /Length {} >>\nstream\n{}endstream", content.size(), content));
    kids += fmt::format("{} 0 R ", page_obj);
  }
  objects[0] = "<< /Type /Catalog /Pages 2 0 R >>";
  objects[1] = fmt::format("<< /Type /Pages /Kids [{}] /Count {} >>", kids, sheet.pages.size());
  objects[2] = "<< /Type /Font /Subtype /Type1 /BaseFont /Helvetica >>";

  std::string pdf = "%PDF-1.4\n%\xe2\xe3\xcf\xd3\n";
  std::vector<size_t> offsets;
  for (size_t i = 0; i < objects.size(); ++i) {
    offsets.push_back(pdf.size());
    pdf += fmt::format("{} 0 obj\n{}\nendobj\n", i + 1, objects[i]);
  }
  const size_t xref = pdf.size();
  pdf += fmt::format("xref\n0 {}\n0000000000 65535 f \n", objects.size() + 1);
  for (const size_t off : offsets) pdf += fmt::format("{:010d} 00000 n \n", off);
  pdf += fmt::format("trailer\n<< /Size {} /Root 1 0 R >>\nstartxref\n{}\n%%EOF\n",
                     objects.size() + 1, xref);
  return pdf;
}

std::vector<WrittenFile> SheetFiles(const Sheet& sheet, const std::filesystem::path& svg,
                                    const std::filesystem::path& pdf) {
  std::vector<WrittenFile> files;
  const size_t n = sheet.pages.size();
  if (!svg.empty()) {
    for (size_t p = 0; p < n; ++p) {
      std::filesystem::path path = svg;
      if (n > 1) {
        path.replace_filename(
            fmt::format("{}-{}{}", svg.stem().string(), p + 1, svg.extension().string()));
      }
      files.push_back({path, n > 1 ? fmt::format("page {} of {}", p + 1, n) : "1 page"});
    }
  }
  if (!pdf.empty()) files.push_back({pdf, n > 1 ? fmt::format("{} pages", n) : "1 page"});
  return files;
}

Expected<std::vector<WrittenFile>> WriteSheet(const Sheet& sheet, const std::filesystem::path& svg,
                                              const std::filesystem::path& pdf) {
  const std::vector<WrittenFile> files = SheetFiles(sheet, svg, pdf);
  const size_t svg_files = svg.empty() ? 0 : sheet.pages.size();
  for (size_t i = 0; i < files.size(); ++i) {
    if (const auto parent = files[i].path.parent_path(); !parent.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(parent, ec);
      if (ec) return MakeError(parent.string() + ": cannot create: " + ec.message());
    }
    const std::string text = i < svg_files ? FormatSvg(sheet.pages[i]) : FormatPdf(sheet);
    if (const Status s = WriteFileAtomically(files[i].path, text); !s.ok()) {
      return s.failure();
    }
  }
  return files;
}

}  // namespace rigcal
