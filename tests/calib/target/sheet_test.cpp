// SPDX-License-Identifier: Apache-2.0
#include "calib/target/sheet.h"

#include <gtest/gtest.h>

#include <cmath>
#include <regex>

#include "calib/sim/field_generator.h"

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
