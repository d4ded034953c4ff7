// SPDX-License-Identifier: Apache-2.0
#include "calib/target/sheet.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <regex>
#include <set>

#include "calib/decode/detect.h"
#include "calib/field/field_layout.h"
#include "calib/sim/field_generator.h"
#include "tests/calib/target/rasterise.h"

namespace rigcal {
namespace {

struct SvgCircle {
  double cx, cy, r;
  bool black;
};
struct SvgRect {
  double x, y, w, h;
  bool black;
};

// Reads the shapes back from the SVG text, as a print shop's RIP would.
void ReadSvg(const std::string& svg, std::vector<SvgCircle>* circles, std::vector<SvgRect>* rects) {
  const std::regex circle(
      R"re(<circle cx="([-0-9.e]+)" cy="([-0-9.e]+)" r="([-0-9.e]+)" fill="(black|white)"/>)re");
  for (std::sregex_iterator it(svg.begin(), svg.end(), circle), end; it != end; ++it) {
    circles->push_back(
        {std::stod((*it)[1]), std::stod((*it)[2]), std::stod((*it)[3]), (*it)[4] == "black"});
  }
  const std::regex rect(
      R"re(<rect x="([-0-9.e]+)" y="([-0-9.e]+)" width="([-0-9.e]+)" height="([-0-9.e]+)" fill="(black|white)"/>)re");
  for (std::sregex_iterator it(svg.begin(), svg.end(), rect), end; it != end; ++it) {
    rects->push_back({std::stod((*it)[1]), std::stod((*it)[2]), std::stod((*it)[3]),
                      std::stod((*it)[4]), (*it)[5] == "black"});
  }
}

TEST(MarkerSheet, CodedMarkerGeometryReadsBackFromTheSvg) {
  MarkerSheetOptions o;
  o.coded = {42};  // 101010: code dots C0, C2, C4 printed
  o.coded_radius_mm = 40.0;
  const auto sheet = MakeMarkerSheet(o);
  ASSERT_TRUE(sheet.ok()) << sheet.error();
  ASSERT_EQ(sheet->pages.size(), 1u);
  const std::string svg = FormatSvg(sheet->pages[0]);
  EXPECT_NE(svg.find("width=\"210mm\" height=\"297mm\" viewBox=\"0 0 210 297\""),
            std::string::npos);
  EXPECT_NE(svg.find("int 42 (101010)"), std::string::npos);
  std::vector<SvgCircle> circles;
  std::vector<SvgRect> rects;
  ReadSvg(svg, &circles, &rects);
  ASSERT_EQ(circles.size(), 1u + 3u + 3u);
  const SvgCircle disk = circles[0];
  EXPECT_TRUE(disk.black);
  EXPECT_DOUBLE_EQ(disk.r, 40.0);
  const double p = 20.0;  // lattice pitch 0.5 R
  std::vector<SvgCircle> orientation, code;
  for (size_t i = 1; i < circles.size(); ++i) {
    EXPECT_FALSE(circles[i].black);
    (std::abs(circles[i].r - 0.15 * 40.0) < 1e-12 ? orientation : code).push_back(circles[i]);
  }
  ASSERT_EQ(orientation.size(), 3u);
  ASSERT_EQ(code.size(), 3u);
  for (const SvgCircle& c : code) EXPECT_DOUBLE_EQ(c.r, 0.09 * 40.0);
  auto rel = [&](const SvgCircle& c) { return Eigen::Vector2d(c.cx - disk.cx, c.cy - disk.cy); };
  // D1 (1,0), D2 (1,-1), D3 (-1,-1) in lattice units, v down.
  EXPECT_NEAR((rel(orientation[0]) - Eigen::Vector2d(p, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((rel(orientation[1]) - Eigen::Vector2d(p, -p)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((rel(orientation[2]) - Eigen::Vector2d(-p, -p)).norm(), 0.0, 1e-12);
  // The distance rule: |D1D2| = p, |D2D3| = 2p, |D1D3| = sqrt(5) p.
  EXPECT_NEAR((rel(orientation[0]) - rel(orientation[1])).norm(), p, 1e-12);
  EXPECT_NEAR((rel(orientation[1]) - rel(orientation[2])).norm(), 2 * p, 1e-12);
  EXPECT_NEAR((rel(orientation[0]) - rel(orientation[2])).norm(), std::sqrt(5.0) * p, 1e-12);
  // C0 (0,-1), C2 (0,0), C4 (0,1).
  EXPECT_NEAR((rel(code[0]) - Eigen::Vector2d(0, -p)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((rel(code[1]) - Eigen::Vector2d(0, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR((rel(code[2]) - Eigen::Vector2d(0, p)).norm(), 0.0, 1e-12);
  // The scale bar is 100 mm long.
  ASSERT_FALSE(rects.empty());
  bool bar = false;
  for (const SvgRect& r : rects) bar |= r.black && std::abs(r.w - 100.0) < 1e-12;
  EXPECT_TRUE(bar);
}

TEST(MarkerSheet, CommonMarkerGeometryReadsBackFromTheSvg) {
  MarkerSheetOptions o;
  o.common = {MakeExternalCode(10, 3)};
  o.common_side_mm = 80.0;
  const auto sheet = MakeMarkerSheet(o);
  ASSERT_TRUE(sheet.ok());
  const std::string svg = FormatSvg(sheet->pages[0]);
  EXPECT_NE(svg.find("common ext 0A03"), std::string::npos);
  std::vector<SvgCircle> circles;
  std::vector<SvgRect> rects;
  ReadSvg(svg, &circles, &rects);
  ASSERT_EQ(circles.size(), 1u);
  EXPECT_DOUBLE_EQ(circles[0].r, 0.30 * 80.0);
  EXPECT_FALSE(circles[0].black);
  // Page background, scale bar, square, two bars.
  ASSERT_EQ(rects.size(), 5u);
  const SvgRect& square = rects[2];
  EXPECT_DOUBLE_EQ(square.w, 80.0);
  EXPECT_DOUBLE_EQ(square.h, 80.0);
  EXPECT_NEAR(square.x + 40.0, circles[0].cx, 1e-12);
  EXPECT_NEAR(square.y + 40.0, circles[0].cy, 1e-12);
  for (const SvgRect& bar : {rects[3], rects[4]}) {
    EXPECT_TRUE(bar.black);
    EXPECT_NEAR(std::max(bar.w, bar.h), 0.40 * 80.0, 1e-12);
    EXPECT_NEAR(std::min(bar.w, bar.h), 0.05 * 80.0, 1e-12);
    EXPECT_NEAR(bar.x + 0.5 * bar.w, circles[0].cx, 1e-12);
    EXPECT_NEAR(bar.y + 0.5 * bar.h, circles[0].cy, 1e-12);
  }
}

TEST(MarkerSheet, AllSixtyFourCodesFillSeveralPagesWithTheirExternalCodes) {
  const auto field = MakeField(FieldOptions{}, 3);
  ASSERT_TRUE(field.ok());
  MarkerSheetOptions o;
  for (int i = 0; i < 64; ++i) o.coded.push_back(i);
  o.field = &field->surveyed;
  o.page_width_mm = 297.0;
  o.page_height_mm = 420.0;
  const auto sheet = MakeMarkerSheet(o);
  ASSERT_TRUE(sheet.ok());
  EXPECT_GT(sheet->pages.size(), 1u);
  size_t labels = 0;
  for (const SheetPage& page : sheet->pages) {
    for (const SheetText& t : page.texts) labels += t.text.find(" ext ") != std::string::npos;
  }
  EXPECT_EQ(labels, 64u);
  const std::string pdf = FormatPdf(*sheet);
  EXPECT_EQ(pdf.rfind("%PDF-1.4", 0), 0u);
  EXPECT_NE(pdf.find("/Count " + std::to_string(sheet->pages.size())), std::string::npos);
  // Every xref offset points at its object.
  const size_t xref = std::stoul(pdf.substr(pdf.rfind("startxref\n") + 10));
  EXPECT_EQ(pdf.compare(xref, 4, "xref"), 0);
  const std::regex entry(R"((\d{10}) 00000 n )");
  int object = 1;
  const std::string table = pdf.substr(xref);
  for (std::sregex_iterator it(table.begin(), table.end(), entry), end; it != end; ++it, ++object) {
    const size_t offset = std::stoul((*it)[1]);
    EXPECT_EQ(
        pdf.compare(offset, std::to_string(object).size() + 6, std::to_string(object) + " 0 obj"),
        0);
  }
  EXPECT_EQ(object - 1, 3 + 2 * static_cast<int>(sheet->pages.size()));
}

TEST(PlaneSheet, MarkersSitAtTheirSurveyedPlanePositions) {
  FieldOptions fo;
  fo.survey_sigma_mm = 0.0;
  const auto field = MakeField(fo, 3);
  ASSERT_TRUE(field.ok());
  const std::vector<FieldPlaneLayout> planes = FieldPlanes(field->surveyed);
  ASSERT_EQ(planes.size(), 4u);
  EXPECT_EQ(planes[1].markers.size(), 16u * 9u);
  const auto sheet = MakePlaneSheet(field->surveyed, 1);
  ASSERT_TRUE(sheet.ok()) << sheet.error();
  // True size: 16 columns x 9 rows at 250 mm plus the margins.
  EXPECT_NEAR(sheet->pages[0].width_mm, 15 * 250.0 + 2 * (50.0 + 50.0), 1e-9);
  std::vector<SvgCircle> circles;
  std::vector<SvgRect> rects;
  ReadSvg(FormatSvg(sheet->pages[0]), &circles, &rects);
  // Centres of the common markers' white disks and of the coded disks.
  std::vector<Eigen::Vector2d> centres;
  for (const SvgCircle& c : circles) {
    if ((c.black && c.r == 50.0) || (!c.black && std::abs(c.r - 24.0) < 1e-9)) {
      centres.emplace_back(c.cx, c.cy);
    }
  }
  ASSERT_EQ(centres.size(), 144u);
  // Every marker has grid neighbours one pitch away and none closer.
  for (const Eigen::Vector2d& a : centres) {
    double nearest = INFINITY;
    for (const Eigen::Vector2d& b : centres) {
      if (&a != &b) nearest = std::min(nearest, (a - b).norm());
    }
    EXPECT_NEAR(nearest, 250.0, 1e-6);
  }
  // Columns run along the page's x axis, rows down its y axis.
  const FieldMarker* first = field->surveyed.FindByCode(MakeExternalCode(12, 0));
  const FieldMarker* right = field->surveyed.FindByCode(MakeExternalCode(13, 0));
  const FieldMarker* below = field->surveyed.FindByCode(MakeExternalCode(12, 1));
  ASSERT_TRUE(first && right && below);
  EXPECT_NEAR((*right->position - *first->position).dot(planes[1].u_axis), 250.0, 1e-9);
  EXPECT_NEAR((*below->position - *first->position).dot(planes[1].v_axis), 250.0, 1e-9);
  EXPECT_FALSE(MakePlaneSheet(field->surveyed, 9).ok());
}

// The rectangles the cut lines of a page enclose (each piece's outline is
// four lines, in order).
std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> CutPieces(const SheetPage& page) {
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> pieces;
  EXPECT_EQ(page.cut_lines.size() % 4, 0u);
  for (size_t i = 0; i + 3 < page.cut_lines.size(); i += 4) {
    Eigen::Vector2d lo = page.cut_lines[i].from, hi = lo;
    for (size_t k = i; k < i + 4; ++k) {
      for (const Eigen::Vector2d& p : {page.cut_lines[k].from, page.cut_lines[k].to}) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
    }
    pieces.emplace_back(lo, hi);
  }
  return pieces;
}

// The outer shape of every marker on a page: coded disks of radius r and
// common squares of side s.
std::vector<std::pair<Eigen::Vector2d, double>> MarkerBounds(const SheetPage& page, double r,
                                                             double s) {
  std::vector<std::pair<Eigen::Vector2d, double>> out;  // centre, half extent
  for (const PrintedShape& shape : page.shapes) {
    if (!shape.black) continue;
    if (shape.type == PrintedShape::Type::kDisk && std::abs(shape.radius - r) < 1e-9) {
      out.emplace_back(shape.centre, r);
    } else if (shape.type == PrintedShape::Type::kRect &&
               std::abs(shape.half_size.x() - 0.5 * s) < 1e-9 &&
               std::abs(shape.half_size.y() - 0.5 * s) < 1e-9) {
      out.emplace_back(shape.centre, 0.5 * s);
    }
  }
  return out;
}

TEST(PackedSheet, EveryMarkerHasAPieceOfItsOwnWithItsBorderAndThePagesAreFull) {
  MarkerSheetOptions o;
  for (int i = 0; i < 40; ++i) o.coded.push_back(i);
  o.unlabelled_common = 30;
  o.coded_radius_mm = 25.0;  // 50 mm disks: 60 x 64 mm pieces
  o.common_side_mm = 40.0;   // 48 x 52 mm pieces
  const auto sheet = MakeMarkerSheet(o);
  ASSERT_TRUE(sheet.ok()) << sheet.error();
  size_t markers = 0;
  for (const SheetPage& page : sheet->pages) {
    EXPECT_EQ(page.width_mm, 210.0);
    const auto pieces = CutPieces(page);
    const auto bounds = MarkerBounds(page, 25.0, 40.0);
    EXPECT_EQ(pieces.size(), bounds.size());
    markers += bounds.size();
    for (size_t a = 0; a < pieces.size(); ++a) {
      // Inside the page's margins and apart from every other piece.
      EXPECT_GE(pieces[a].first.minCoeff(), o.margin_mm - 1e-9);
      EXPECT_LE(pieces[a].second.x(), page.width_mm - o.margin_mm + 1e-9);
      EXPECT_LE(pieces[a].second.y(), page.height_mm - o.margin_mm + 1e-9);
      for (size_t b = a + 1; b < pieces.size(); ++b) {
        const Eigen::Vector2d lo = pieces[a].first.cwiseMax(pieces[b].first);
        const Eigen::Vector2d hi = pieces[a].second.cwiseMin(pieces[b].second);
        EXPECT_FALSE(lo.x() < hi.x() - 1e-9 && lo.y() < hi.y() - 1e-9) << a << " " << b;
      }
    }
    // Each marker in exactly one piece, with at least 4 mm (and a tenth of
    // its width) of white to every cut line.
    for (const auto& [centre, half] : bounds) {
      int holders = 0;
      for (const auto& [lo, hi] : pieces) {
        const double clear = std::min((centre - Eigen::Vector2d::Constant(half) - lo).minCoeff(),
                                      (hi - centre - Eigen::Vector2d::Constant(half)).minCoeff());
        if (clear > 0.0) {
          ++holders;
          EXPECT_GE(clear, std::max(4.0, 0.2 * half) - 1e-9);
        }
      }
      EXPECT_EQ(holders, 1);
    }
  }
  EXPECT_EQ(markers, 70u);
  // A4 less 8 mm margins and the 10 mm footer: 194 x 271 mm, so 3 x 4 coded
  // pieces (60 x 64) a page. The 40 coded fill 3 pages and 4 on a fourth
  // (a row of 3, then 1 with 2 common pieces, 48 x 52, beside it); below
  // them 2 rows of 4 common pieces, then the last 20 on a fifth page (5 rows
  // of 4). Turned (281 x 184) a page would hold only 4 x 2 coded.
  EXPECT_EQ(sheet->pages.size(), 5u);
  const std::string svg = FormatSvg(sheet->pages[0]);
  EXPECT_NE(svg.find("stroke-dasharray"), std::string::npos);
  EXPECT_NE(svg.find("sheet 1 of 5; cut along the dashed lines"), std::string::npos);
  EXPECT_NE(FormatPdf(*sheet).find("] 0 d"), std::string::npos);  // dashed in the PDF too
}

TEST(PackedSheet, ThePageTurnsWhenThatTakesFewerPages) {
  MarkerSheetOptions o;
  o.coded = {0, 1, 2};
  // 132 x 136 mm pieces: A4 upright (194 x 271 mm inside the margins and
  // the footer) holds one, turned (281 x 184) two.
  o.coded_radius_mm = 55.0;
  auto sheet = MakeMarkerSheet(o);
  ASSERT_TRUE(sheet.ok()) << sheet.error();
  EXPECT_EQ(sheet->pages.size(), 2u);
  EXPECT_EQ(sheet->pages[0].width_mm, 297.0);
  EXPECT_EQ(sheet->pages[0].height_mm, 210.0);
  // A3 landscape holds all three either way: a tie keeps the page as given.
  o.page_width_mm = 420.0;
  o.page_height_mm = 297.0;
  sheet = MakeMarkerSheet(o);
  ASSERT_TRUE(sheet.ok());
  EXPECT_EQ(sheet->pages.size(), 1u);
  EXPECT_EQ(sheet->pages[0].width_mm, 420.0);
  o.page_width_mm = 150.0;  // a piece 132 wide and 136 tall fits neither way
  o.page_height_mm = 150.0;
  const auto none = MakeMarkerSheet(o);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.error().find("does not fit"), std::string::npos) << none.error();
}

TEST(PackedSheet, ThePrintedPiecesDecodeWithTheirCodesBesideTheirLabelsAndCutLines) {
  MarkerSheetOptions o;
  for (int i = 0; i < 12; ++i) o.coded.push_back(5 * i);
  o.unlabelled_common = 3;
  o.coded_radius_mm = 25.0;
  o.common_side_mm = 40.0;
  const auto sheet = MakeMarkerSheet(o);
  ASSERT_TRUE(sheet.ok()) << sheet.error();
  std::multiset<int> printed(o.coded.begin(), o.coded.end()), found;
  size_t common = 0;
  for (const SheetPage& page : sheet->pages) {
    const auto detections = DetectMarkersWithoutField(Rasterise(page, 2.0));
    ASSERT_TRUE(detections.ok()) << detections.error();
    for (const MarkerDetection& m : detections->unlabelled) {
      if (m.kind == MarkerKind::kCoded) {
        found.insert(m.internal);
      } else {
        ++common;
      }
    }
  }
  EXPECT_EQ(found, printed);
  EXPECT_EQ(common, 3u);
}

TEST(PackedPlaneSheet, AMapThenEveryMarkerOnceSayingWhereItGoes) {
  FieldLayout layout;
  PlaneGrid north;
  north.name = "north";
  north.columns = 12;
  north.rows = 8;
  north.pitch_mm = 200.0;
  north.gaps.push_back({5, 6, 4, 7});
  layout.planes.push_back(north);
  layout.coded_every = 3;
  layout.sigma_mm = 3.0;
  const auto field = LayOutField(layout);
  ASSERT_TRUE(field.ok()) << field.error();
  PackedPlaneOptions o;
  o.field_name = "room.csv";
  const auto sheet = MakePackedPlaneSheet(*field, 0, o);
  ASSERT_TRUE(sheet.ok()) << sheet.error();
  // The map: landscape for a wide plane, every code on it.
  const SheetPage& map = sheet->pages[0];
  EXPECT_EQ(map.width_mm, 297.0);
  std::string map_text;
  for (const SheetText& t : map.texts) map_text += t.text + "\n";
  EXPECT_NE(map_text.find("plane 'north' of room.csv: 88 markers"), std::string::npos) << map_text;
  EXPECT_NE(map_text.find("(marker 0000)"), std::string::npos) << map_text;
  // Every marker once on the pieces, at its nominal (u, v).
  std::map<std::string, int> seen;
  for (size_t p = 1; p < sheet->pages.size(); ++p) {
    for (const SheetText& t : sheet->pages[p].texts) {
      if (t.text.rfind("north  u ", 0) == 0) ++seen[t.text];
    }
  }
  ASSERT_EQ(seen.size(), 88u);
  for (const FieldMarker& m : field->markers) {
    ASSERT_TRUE(m.on_plane);
    EXPECT_NE(map_text.find(FormatExternalCode(m.code) + "\n"), std::string::npos);
    const std::string where =
        fmt::format("north  u {:.0f}  v {:.0f} mm", m.on_plane->uv_mm.x(), m.on_plane->uv_mm.y());
    EXPECT_EQ(seen[where], 1) << where;
  }
  // A few sheets, where tiling the 2.3 x 1.5 m layout at true size takes
  // dozens of A4 pages.
  EXPECT_LE(sheet->pages.size(), 1u + 18u);
  const std::string last = FormatSvg(sheet->pages.back());
  EXPECT_NE(
      last.find(fmt::format("plane 'north' of room.csv, sheet {0} of {0}", sheet->pages.size())),
      std::string::npos);
}

TEST(MarkerSheet, RejectsBadChoices) {
  MarkerSheetOptions o;
  o.coded = {64};
  EXPECT_FALSE(MakeMarkerSheet(o).ok());
  o.coded = {1};
  o.coded_radius_mm = 200.0;
  const auto big = MakeMarkerSheet(o);
  ASSERT_FALSE(big.ok());
  EXPECT_NE(big.error().find("does not fit"), std::string::npos);
  EXPECT_FALSE(MakeMarkerSheet(MarkerSheetOptions{}).ok());
}

}  // namespace
}  // namespace rigcal
