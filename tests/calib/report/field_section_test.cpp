// SPDX-License-Identifier: Apache-2.0
// The report's field section (calib/report/field_section.h) from field
// blocks written by hand: what it shows follows the block, the farthest
// markers come first, and a block cut short or of the wrong types leaves
// out what it lacks with a note, never a crash.

#include "calib/report/field_section.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

namespace rigcal {
namespace {

using nlohmann::json;

json Point(const std::string& code, double x, double z, double sigma, double off, int rays) {
  return {{"code", code},
          {"xyz_mm", {x, 0.0, z}},
          {"sigma_mm", {sigma, 0.5 * sigma, 0.25 * sigma}},
          {"off_nominal_mm", {off, 0.0, 0.0}},
          {"rays", rays}};
}

json Block() {
  return {{"surveyed", false},
          {"frame", "plane 'north': X along +u"},
          {"sigma", "of the field's shape"},
          {"scale_sigma_ppm", 42.5},
          {"nominal_sigma_factor",
           {{"in_plane", 2.5},
            {"across", 1.0},
            {"redundancy_in_plane", 300.0},
            {"redundancy_across", 3.0}}},
          {"points",
           {Point("0001", 0, 0, 0.1, 1.0, 12), Point("0002", 1000, 0, 0.3, 7.5, 4),
            Point("0A01", 2000, 500, 1.2, 3.25, 2)}},
          {"planes",
           {{{"name", "north"},
             {"R", {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}},
             {"T_mm", {0, 0, 0}},
             {"flatness_rms_mm", 0.4},
             {"points", 2}},
            {{"name", "<east>"},
             {"R", {{0, 0, -1}, {0, 1, 0}, {1, 0, 0}}},
             {"T_mm", {2000, 0, 0}},
             {"flatness_rms_mm", 1.25},
             {"points", 1}}}},
          {"distances",
           {{{"a", "0001"},
             {"b", "0A01"},
             {"given_mm", 2000.0},
             {"sigma_mm", 0.05},
             {"estimated_mm", 2000.1},
             {"residual_mm", 0.1}}}}};
}

TEST(FieldSection, ShowsThePointsPlanesDistancesAndTheFarthestMarkers) {
  const std::string html = FieldSection(Block());
  EXPECT_EQ(html.rfind("<section id=\"field\">", 0), 0u);
  EXPECT_NE(html.find("3 points estimated with the rig"), std::string::npos);
  EXPECT_NE(html.find("Largest point σ 1.200 mm, scale σ 42.5 ppm"), std::string::npos);
  // The in-plane factor has redundancy, the across one has not.
  EXPECT_NE(html.find("a-posteriori σ 2.50 × stated in the plane, not estimated across"),
            std::string::npos);
  EXPECT_NE(html.find("id=\"field-sigma\""), std::string::npos);
  EXPECT_NE(html.find("id=\"field-off-nominal\""), std::string::npos);
  // A tooltip per point, on both figures.
  EXPECT_NE(html.find("0002: σ 0.300 mm, off its nominal place 7.50 mm, 4 rays"),
            std::string::npos);
  // Planes: names escaped, normals from R's third column.
  EXPECT_NE(html.find("<td>&lt;east&gt;</td><td>1</td><td>1.250</td><td>-1.000, 0.000, 0.000</td>"),
            std::string::npos);
  EXPECT_NE(html.find("<td>0001–0A01</td><td>2000.000</td><td>0.050</td><td>2000.100</td>"
                      "<td>0.100</td><td>50.0</td>"),
            std::string::npos);
  // Farthest first.
  const size_t farthest = html.find("Farthest from their nominal places");
  ASSERT_NE(farthest, std::string::npos);
  const size_t a = html.find("<td>0002</td><td>7.50</td>", farthest);
  const size_t b = html.find("<td>0A01</td><td>3.25</td>", farthest);
  const size_t c = html.find("<td>0001</td><td>1.00</td>", farthest);
  ASSERT_NE(a, std::string::npos);
  ASSERT_NE(b, std::string::npos);
  ASSERT_NE(c, std::string::npos);
  EXPECT_LT(a, b);
  EXPECT_LT(b, c);
}

TEST(FieldSection, ABlockCutShortOrOfTheWrongTypesSaysWhatIsMissing) {
  json no_distances = Block();
  no_distances.erase("distances");
  EXPECT_NE(FieldSection(no_distances).find("rests on the nominal positions alone"),
            std::string::npos);
  json no_points = Block();
  no_points["points"] = json::array();
  EXPECT_NE(FieldSection(no_points).find("The field block lists no point."), std::string::npos);
  EXPECT_NE(FieldSection(json("a string")).find("not an object"), std::string::npos);
  json wrong = Block();
  wrong["points"][0]["xyz_mm"] = "here";      // left out
  wrong["points"][1]["sigma_mm"] = {1, "x"};  // no σ
  wrong["planes"][0]["R"] = 5;                // no normal
  wrong["scale_sigma_ppm"] = nullptr;         // "-"
  const std::string html = FieldSection(wrong);
  EXPECT_NE(html.find("2 points estimated"), std::string::npos);
  EXPECT_NE(html.find("0002: σ - mm"), std::string::npos);
  EXPECT_NE(html.find("<td>north</td><td>2</td><td>0.400</td><td>-</td>"), std::string::npos);
  EXPECT_NE(html.find("scale σ - ppm"), std::string::npos);
}

}  // namespace
}  // namespace rigcal
