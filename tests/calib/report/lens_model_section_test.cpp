// SPDX-License-Identifier: Apache-2.0
// The report's lens-model section (calib/report/lens_model_section.h) from
// comparison blocks written by hand as docs/formats.md gives them: each
// camera's pick and reason, a figure with one line per model that adjusted,
// the table with the picked row marked and a failed model's error; a block
// cut short or of the wrong types leaves out what it lacks, never a crash.

#include "calib/report/lens_model_section.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>

namespace rigcal {
namespace {

using nlohmann::json;

json Camera(double sigma, double outer) {
  return {{"sigma_px", sigma},
          {"rms_px", sigma * 1.2},
          {"bands",
           {{{"rms_px", sigma}, {"points", 40}},
            {{"rms_px", sigma}, {"points", 80}},
            {{"rms_px", outer}, {"points", 60}},
            {{"rms_px", nullptr}, {"points", 0}}}}};
}

json Block() {
  return {
      {"bands", 4},
      {"fits",
       {{{"model", "fraser"},
         {"ok", true},
         {"sigma0_px", 1.08},
         {"cameras", {Camera(0.77, 1.9), Camera(1.34, 2.2)}}},
        {{"model", "kannala-brandt"},
         {"ok", true},
         {"sigma0_px", 0.024},
         {"cameras", {Camera(0.023, 0.025), Camera(0.026, 0.027)}}},
        {{"model", "double-sphere"}, {"ok", false}, {"error", "camera 1 never sees the field"}}}},
      {"chosen",
       {{{"camera", 0}, {"model", "kannala-brandt"}, {"why", "fraser fails (33.6x)"}},
        {{"camera", 1}, {"model", "kannala-brandt"}, {"why", "fraser fails (52.4x)"}}}}};
}

size_t Count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(LensModelSection, ShowsEachCamerasPickFigureAndTable) {
  const std::string html = LensModelSection(Block());
  EXPECT_NE(html.find("<section id=\"lens-models\">"), std::string::npos);
  EXPECT_NE(html.find("Camera 0: kannala-brandt"), std::string::npos) << html;
  EXPECT_NE(html.find("fraser fails (52.4x)"), std::string::npos);
  EXPECT_EQ(Count(html, "<svg"), 2u);
  EXPECT_EQ(Count(html, "<tr class=\"pass\"><td>kannala-brandt ✓</td>"), 2u) << html;
  // The failed model: its error in its row, no line in the figure.
  EXPECT_EQ(Count(html, "camera 1 never sees the field"), 2u);
  EXPECT_EQ(Count(html, "double-sphere, 0–25 %"), 0u);
  EXPECT_NE(html.find("fraser, 50–75 %: 1.900 px"), std::string::npos) << html;
  EXPECT_NE(html.find("<th>75–100 %</th>"), std::string::npos);
  EXPECT_NE(html.find("title=\"0 points\">-</td>"), std::string::npos);
}

TEST(LensModelSection, ABlockCutShortOrOfTheWrongTypesLeavesOutWhatItLacks) {
  EXPECT_NE(LensModelSection(json("a string")).find("<section id=\"lens-models\">"),
            std::string::npos);
  json wrong = Block();
  wrong["fits"][0]["cameras"][0]["bands"] = "not bands";
  wrong["fits"][1]["cameras"] = 7;
  wrong["chosen"][0]["camera"] = "zero";
  wrong["bands"] = 1e9;
  const std::string html = LensModelSection(wrong);
  EXPECT_NE(html.find("Camera 1: kannala-brandt"), std::string::npos);
  EXPECT_EQ(html.find("Camera 0: kannala-brandt"), std::string::npos);
  json empty = Block();
  empty["fits"] = json::array();
  EXPECT_EQ(Count(LensModelSection(empty), "<svg"), 0u);
}

}  // namespace
}  // namespace rigcal
