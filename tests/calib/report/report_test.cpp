// SPDX-License-Identifier: Apache-2.0
// The residuals sidecar and the report page, from real adjustments of the
// simulator's ring: what the sidecar keeps agrees with the result, survives
// its JSON, and bad files are named; the page holds every figure, no
// reference outside itself, and verdicts that follow their thresholds.

#include "calib/report/report.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

#include "calib/field/field.h"
#include "calib/model/rig.h"
#include "calib/present/calibration_result.h"
#include "calib/report/figures.h"
#include "calib/report/residuals.h"
#include "tests/calib/adjust/sim_data.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;

struct Calibrated {
  CalibrationData data;
  CalibrationReport report;
  CalibrationResult result;
  ResidualsData residuals;
};

Calibrated Calibrate(CalibrationData data, int check_points) {
  CalibrateOptions options;
  options.check_points = check_points;
  options.batch_stability = !testing::kSanitizedBuild;
  auto report = rigcal::Calibrate(data, options);
  EXPECT_TRUE(report.ok()) << report.error();
  Calibrated c{std::move(data), std::move(*report), {}, {}};
  c.result = MakeCalibrationResult(c.data, c.report);
  c.residuals = MakeResiduals(c.data, c.report);
  return c;
}

const Calibrated& Ring() {
  static const Calibrated ring = [] {
    auto scene = MakeSyntheticScene(testing::SmallSceneOptions(4, 2, 3));
    if (!scene.ok()) throw std::runtime_error(scene.error());
    return Calibrate(testing::CalibrationDataFromScene(*scene, NoisyObservations(*scene, 0.1, 9)),
                     10);
  }();
  return ring;
}

TEST(Residuals, KeepEveryImagePointWithAResidualThatTheResultReproduces) {
  const Calibrated& c = Ring();
  // Every labelled image point of a control point in every shot the
  // adjustment used (the start may leave a shot out, with a warning).
  std::set<std::pair<int, int>> adjusted;
  for (const ResidualShot& s : c.residuals.shots) adjusted.insert({s.epoch, s.camera});
  const CalibrationData used_data = WithoutMarkers(c.data, c.report.check_codes);
  size_t points = 0, shots = 0;
  for (size_t e = 0; e < used_data.epochs.size(); ++e) {
    for (const Shot& s : used_data.epochs[e].shots) {
      ++shots;
      if (!adjusted.count({static_cast<int>(e), s.camera})) continue;
      for (const ImagePoint& p : s.points) points += c.data.FindControl(p.code) != nullptr;
    }
  }
  EXPECT_GT(adjusted.size(), 0.9 * shots);
  EXPECT_EQ(c.residuals.observations.size(), points);
  ASSERT_EQ(c.residuals.covariance.size(), c.result.cameras.size());
  for (const auto& cov : c.residuals.covariance) ASSERT_TRUE(cov);
  // σ of f from the covariance block is the result's.
  for (const ResultCamera& cam : c.result.cameras) {
    const auto& cov = *c.residuals.covariance[static_cast<size_t>(cam.index)];
    EXPECT_NEAR(std::sqrt(cov(kF, kF)), cam.interior_sigma[kF], 1e-9 * cam.interior_sigma[kF]);
    if (cam.index != c.result.master) {
      EXPECT_GT(cov(12, 12), 0.0);  // T_x of the relative orientation
      EXPECT_NE(cov(kF, 12), 0.0);  // with its cross terms
    }
  }
  // One residual recomputed from the result and the stored pose.
  std::map<std::pair<int, int>, Rigid3d> poses;
  for (const ResidualShot& s : c.residuals.shots) poses[{s.epoch, s.camera}] = s.world_from_cam;
  int checked = 0;
  std::vector<Eigen::Vector2d> rms(c.result.cameras.size(), Eigen::Vector2d::Zero());
  std::vector<int> used(c.result.cameras.size(), 0);
  for (const ResidualObservation& o : c.residuals.observations) {
    const ResultCamera& cam = c.result.cameras[static_cast<size_t>(o.camera)];
    const ControlPoint* cp = c.data.FindControl(*ParseExternalCode(o.code));
    ASSERT_NE(cp, nullptr);
    Eigen::Vector2d projected;
    ASSERT_TRUE(ProjectToPixel(cam.interior, cam.geometry, poses.at({o.epoch, o.camera}),
                               cp->position, &projected));
    EXPECT_NEAR((projected - o.pixel - o.residual_px).norm(), 0.0, 1e-6);
    ++checked;
    if (o.weight > 0) {
      rms[static_cast<size_t>(o.camera)] += o.residual_px.cwiseAbs2();
      ++used[static_cast<size_t>(o.camera)];
    }
  }
  EXPECT_GT(checked, 1000);
  for (const ResultCamera& cam : c.result.cameras) {
    EXPECT_EQ(used[static_cast<size_t>(cam.index)], cam.observations);
    EXPECT_NEAR(std::sqrt(rms[static_cast<size_t>(cam.index)].sum() / cam.observations),
                cam.rms_xy_px, 1e-9);
  }
}

TEST(Residuals, SurviveTheirJsonAndBadFilesAreNamed) {
  const Calibrated& c = Ring();
  const auto back = ResidualsFromJson(ResidualsToJson(c.residuals), "r.json");
  ASSERT_TRUE(back.ok()) << back.error();
  ASSERT_EQ(back->observations.size(), c.residuals.observations.size());
  ASSERT_EQ(back->shots.size(), c.residuals.shots.size());
  ASSERT_EQ(back->epochs.size(), c.residuals.epochs.size());
  for (size_t i = 0; i < back->observations.size(); i += 97) {
    const auto& a = back->observations[i];
    const auto& b = c.residuals.observations[i];
    EXPECT_EQ(a.code, b.code);
    EXPECT_EQ(a.epoch, b.epoch);
    EXPECT_NEAR((a.residual_px - b.residual_px).norm(), 0.0, 1e-5);
    EXPECT_NEAR((a.pixel - b.pixel).norm(), 0.0, 1e-3);
  }
  EXPECT_NEAR(
      (back->shots[3].world_from_cam.translation - c.residuals.shots[3].world_from_cam.translation)
          .norm(),
      0.0, 1e-5);
  EXPECT_TRUE(back->covariance[1]->isApprox(*c.residuals.covariance[1]));
  EXPECT_EQ(ResidualsPathFor("out/result.json"), fs::path("out/result.residuals.json"));

  nlohmann::json bad = ResidualsToJson(c.residuals);
  bad["observations"]["rows"][5][1] = 99;    // camera out of range is fine to read...
  bad["observations"]["rows"][6][0] = 1000;  // ...an epoch that does not exist is not
  const auto e1 = ResidualsFromJson(bad, "r.json");
  ASSERT_FALSE(e1.ok());
  EXPECT_EQ(e1.error(), "r.json: observations.rows[6]: epoch or camera out of range");
  nlohmann::json bad2 = ResidualsToJson(c.residuals);
  bad2["shots"][2]["world_from_cam"]["R"][1] = "x";
  const auto e2 = ResidualsFromJson(bad2, "r.json");
  ASSERT_FALSE(e2.ok());
  EXPECT_EQ(e2.error(), "r.json: shots[2].world_from_cam.R[1]: is not an array of 3");
  const auto e3 = ResidualsFromJson(nlohmann::json::object(), "r.json");
  ASSERT_FALSE(e3.ok());
  EXPECT_NE(e3.error().find("rigcal.residuals/1"), std::string::npos);
}

TEST(Report, PageHoldsEveryFigureAndNothingFromOutside) {
  const Calibrated& c = Ring();
  const std::string html = MakeReportHtml(c.result, &c.residuals, ReportOptions{});
  for (const ResultCamera& cam : c.result.cameras) {
    for (const char* fig :
         {"residuals", "histogram", "coverage", "distortion", "uncertainty", "per-image"}) {
      const std::string id = "id=\"cam" + std::to_string(cam.index) + "-" + fig + "\"";
      EXPECT_NE(html.find(id), std::string::npos) << id;
    }
  }
  for (const char* fig : {"rig-top", "rig-side", "scene-top", "scene-side", "check-points-top"})
    EXPECT_NE(html.find("id=\"" + std::string(fig) + "\""), std::string::npos) << fig;
  if (!testing::kSanitizedBuild) {
    EXPECT_NE(html.find("id=\"batch-stability\""), std::string::npos);
  }
  // Nothing that a browser would fetch.
  const std::regex outside(
      R"((https?:|ftp:|//[a-z]|\bsrc\s*=|url\(|@import|<link|<script|<img|<iframe))",
      std::regex::icase);
  std::smatch m;
  EXPECT_FALSE(std::regex_search(html, m, outside)) << m.str();
  // The worst observations: 20 rows per camera.
  size_t rows = 0;
  for (size_t p = html.find("<h3>The 20 worst"); p != std::string::npos;
       p = html.find("<h3>The 20 worst", p + 1))
    ++rows;
  EXPECT_EQ(rows, c.result.cameras.size());
}

// docs/formats.md's per-point check point list (check_points.points), when the
// result carries it: one table row per point, the unintersected with why.
TEST(Report, CheckPointTableFollowsThePerPointList) {
  const Calibrated& c = Ring();
  ASSERT_GE(c.residuals.check_codes.size(), 2u);
  CalibrationResult result = c.result;
  const std::string a = c.residuals.check_codes[0], b = c.residuals.check_codes[1];
  result.check_points.extra["points"] =
      nlohmann::json::array({{{"code", a},
                              {"surveyed_mm", {100.0, 2000.0, 500.0}},
                              {"intersected_mm", {100.25, 1999.5, 500.125}},
                              {"diff_mm", {0.25, -0.5, 0.125}},
                              {"rays", 6},
                              {"rejected", nlohmann::json::array()}},
                             {{"code", b},
                              {"surveyed_mm", {0.0, 2000.0, 800.0}},
                              {"intersected_mm", nullptr},
                              {"why", "seen from one station <only>"},
                              {"rays", 1},
                              {"rejected", nlohmann::json::array()}}});
  const std::string html = MakeReportHtml(result, &c.residuals, ReportOptions{});
  const size_t table = html.find("<th>surveyed X, Y, Z mm</th>");
  ASSERT_NE(table, std::string::npos);
  EXPECT_NE(html.find("<td>" + a +
                          "</td><td>100.0, 2000.0, 500.0</td><td>0.250</td><td>-0.500</td>"
                          "<td>0.125</td><td>0.573</td><td>6</td>",
                      table),
            std::string::npos);
  EXPECT_NE(html.find("not intersected: seen from one station &lt;only&gt;", table),
            std::string::npos);
  EXPECT_NE(html.find(a + ": |d| 0.573 mm"), std::string::npos);  // on the field figure
}

TEST(Report, VerdictsFollowTheirThresholds) {
  const Calibrated& c = Ring();
  ReportOptions options;
  // One camera's images alone intersect the check points less well than
  // the rig: 1-2 mm here.
  options.thresholds.max_check_rms_mm = 5.0;
  for (const Verdict& v : MakeVerdicts(c.result, &c.residuals, options))
    EXPECT_TRUE(v.pass) << v.subject << ": " << v.text;
  options.thresholds.max_sigma0_px = 0.05;  // the noise is 0.1 px
  const auto strict = MakeVerdicts(c.result, &c.residuals, options);
  ASSERT_EQ(strict.size(), c.result.cameras.size() + 1);
  EXPECT_FALSE(strict.back().pass);
  EXPECT_NE(strict.back().text.find("σ0 0.1"), std::string::npos) << strict.back().text;
  EXPECT_TRUE(strict.front().pass);
  options.thresholds.max_sigma0_px = 0.5;
  options.thresholds.min_coverage = 1.01;
  for (const Verdict& v : MakeVerdicts(c.result, &c.residuals, options)) EXPECT_FALSE(v.pass);
  // Precision: the worst projection σ over the image, judged against its bound.
  options.thresholds.min_coverage = 0.5;
  const ResultCamera& cam0 = c.result.cameras[0];
  const auto sigma = ProjectionSigmaOverTheImage(cam0, *c.residuals.covariance[0], 2000.0);
  ASSERT_TRUE(sigma);
  EXPECT_GT(sigma->median_px, 0.0);
  EXPECT_GE(sigma->worst_px, sigma->median_px);
  options.thresholds.max_projection_sigma_px = 0.9 * sigma->median_px;
  const Verdict uncertain = MakeVerdicts(c.result, &c.residuals, options).front();
  EXPECT_FALSE(uncertain.pass) << uncertain.text;
  EXPECT_NE(uncertain.text.find("projection σ at 2 m "), std::string::npos) << uncertain.text;
  ASSERT_EQ(uncertain.advice.size(), 1u);
  EXPECT_NE(uncertain.advice[0].find("its calibration is uncertain"), std::string::npos);
  EXPECT_NE(uncertain.advice[0].find(PartOfImage(cam0.geometry.width, cam0.geometry.height,
                                                 sigma->worst_pixel.x(), sigma->worst_pixel.y())),
            std::string::npos);
  options.thresholds.max_projection_sigma_px = 1.1 * sigma->median_px;
  EXPECT_TRUE(MakeVerdicts(c.result, &c.residuals, options).front().pass);
  const double coverage = CoverageFraction(c.residuals, c.result.cameras[0].geometry, 0);
  EXPECT_GT(coverage, 0.3);
  EXPECT_LE(coverage, 1.0);
}

TEST(Report, WithoutTheSidecarSaysWhatIsMissing) {
  const Calibrated& c = Ring();
  const fs::path dir = fs::path(RIGCAL_BINARY_DIR) / "test_tmp" / "ReportWithoutSidecar";
  fs::remove_all(dir);
  fs::create_directories(dir);
  ASSERT_TRUE(WriteCalibrationResult(dir / "result.json", c.result).ok());
  ASSERT_TRUE(WriteReport(dir / "result.json", dir / "report.html", {}).ok());
  const auto html = ReadFile(dir / "report.html");
  ASSERT_TRUE(html.ok());
  EXPECT_NE(html->find("No residuals sidecar"), std::string::npos);
  EXPECT_NE(html->find("id=\"cam0-distortion\""), std::string::npos);
  // A sidecar of another result is left out, and the page says so.
  ASSERT_TRUE(WriteResiduals(dir / "result.residuals.json", c.residuals).ok());
  CalibrationResult other = c.result;
  other.adjustment.sigma0_px *= 1.01;
  ASSERT_TRUE(WriteCalibrationResult(dir / "result.json", other).ok());
  ASSERT_TRUE(WriteReport(dir / "result.json", dir / "report.html", {}).ok());
  const auto stale = ReadFile(dir / "report.html");
  ASSERT_TRUE(stale.ok());
  EXPECT_NE(stale->find("result.residuals.json was written with another result"),
            std::string::npos);
  EXPECT_EQ(stale->find("id=\"cam0-residuals\""), std::string::npos);
  ASSERT_TRUE(WriteCalibrationResult(dir / "result.json", c.result).ok());
  ASSERT_TRUE(WriteReport(dir / "result.json", dir / "report.html", {}).ok());
  const auto fresh = ReadFile(dir / "report.html");
  ASSERT_TRUE(fresh.ok());
  EXPECT_NE(fresh->find("id=\"cam0-residuals\""), std::string::npos);

  // A broken sidecar is an error naming it, and no page is written.
  std::ofstream(dir / "result.residuals.json") << "{\"format\": \"rigcal.residuals/1\"";
  fs::remove(dir / "report.html");
  const Status s = WriteReport(dir / "result.json", dir / "report.html", {});
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("result.residuals.json: not valid JSON (at byte "), std::string::npos)
      << s.error();
  EXPECT_EQ(s.error().find("json.exception"), std::string::npos) << s.error();
  EXPECT_FALSE(fs::exists(dir / "report.html"));
  fs::remove_all(dir);
}

// Issue 14: under 5 MB for 8 cameras x 40 epochs (the benchmark's dense
// room). Prints the sizes.
TEST(Report, EightCamerasFortyEpochsStayUnderFiveMegabytes) {
  if (testing::kSanitizedBuild) GTEST_SKIP() << "the ci preset measures the full size";
  const Calibrated c = Calibrate(testing::DenseRoomData(40), 12);
  const std::string html = MakeReportHtml(c.result, &c.residuals, ReportOptions{});
  const std::string sidecar = ResidualsToJson(c.residuals).dump();
  std::printf("8 cameras x 40 epochs, %zu image points: report %.2f MB, sidecar %.2f MB\n",
              c.residuals.observations.size(), html.size() / 1e6, sidecar.size() / 1e6);
  EXPECT_GT(c.residuals.observations.size(), 20000u);
  EXPECT_LT(html.size(), 5'000'000u);
}

}  // namespace
}  // namespace rigcal
