// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "calib/epoch/epoch.h"
#include "calib/field/field.h"
#include "calib/result/result.h"
#include "calib/result/truth_comparison.h"
#include "tests/testing/test_directory.h"
#include "tests/tools/rigcal/run_rigcal.h"
#include "tools/rigcal/command.h"
#include "util/atomic_file.h"

namespace rigcal::cli {
namespace {

namespace fs = std::filesystem;

class SimCommandsTest : public ::testing::Test {
 protected:
  testing::TestDirectory tmp_{"sim_cli"};
  const fs::path dir_ = tmp_.path();
};

// Small images keep the test fast; the geometry is the default's (same
// field of view).
const std::vector<std::string> kSmall = {"--width",         "192",  "--height", "108",
                                         "--pixel-size-mm", "0.025"};

TEST_F(SimCommandsTest, SimulateWritesAMultiBatchDatasetTheReadersAccept) {
  std::vector<std::string> args = {"simulate", "--out",          dir_.string(), "--batches",
                                   "2",        "--min-stations", "3",           "--max-stations",
                                   "3",        "--headings",     "2",           "--seed",
                                   "5"};
  args.insert(args.end(), kSmall.begin(), kSmall.end());
  const CliRun r = Rigcal(args);
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("2 sessions, 12 epochs, 96 images"), std::string::npos) << r.out;

  const auto field = ReadFieldFile(dir_ / "field.csv");
  ASSERT_TRUE(field.ok()) << field.error();
  EXPECT_EQ(field->markers.size(), 408u);
  ASSERT_TRUE(ReadFieldFile(dir_ / "field_truth.csv").ok());

  const auto truth_text = ReadFile(dir_ / "truth.json");
  ASSERT_TRUE(truth_text.ok());
  const auto truth = nlohmann::json::parse(*truth_text);
  EXPECT_EQ(truth["format"], "rigcal.sim-truth/1");
  ASSERT_EQ(truth["cameras"].size(), 8u);
  EXPECT_EQ(truth["cameras"][0]["relative"]["T_mm"], nlohmann::json::array({0.0, 0.0, 0.0}));
  EXPECT_TRUE(truth["cameras"][3]["interior"].contains("k1"));
  ASSERT_EQ(truth["sessions"].size(), 2u);
  size_t points = 0;
  for (const auto& session : truth["sessions"]) {
    const auto read = ReadSession(dir_ / session["name"].get<std::string>());
    ASSERT_TRUE(read.ok()) << read.error();
    ASSERT_EQ(read->epochs.size(), session["epochs"].size());
    for (size_t e = 0; e < read->epochs.size(); ++e) {
      const Epoch& epoch = read->epochs[e];
      EXPECT_EQ(epoch.id, session["epochs"][e]["id"]);
      ASSERT_EQ(epoch.images.size(), 8u);
      EXPECT_EQ(epoch.images[2].pixel_size_mm, 0.025);
      for (const auto& image : session["epochs"][e]["images"]) {
        for (const auto& m : image["markers"]) {
          ++points;
          EXPECT_NE(field->FindByCode(*ParseExternalCode(m["code"].get<std::string>())), nullptr);
          EXPECT_GE(m["col"].get<double>(), 0.0);
          EXPECT_LE(m["col"].get<double>(), 191.0);
        }
      }
    }
  }
  EXPECT_GT(points, 100u);
  const auto image = LoadEpochImage(ReadEpoch(dir_ / "s2" / "e0003")->images[5]);
  ASSERT_TRUE(image.ok()) << image.error();
  EXPECT_EQ(image->cols, 192);
}

// What simulate's last lines tell a newcomer to do, done: calibrate the
// folder of sessions, then compare the result with the truth.
TEST_F(SimCommandsTest, SimulateThenCalibrateThenCompareAsItsOutputSays) {
  const fs::path data = dir_ / "data";
  // clang-format off
  const CliRun sim = Rigcal({"simulate", "--out", data.string(), "--cameras", "3",
                             "--width", "960", "--height", "540", "--pixel-size-mm", "0.005",
                             "--batches", "2", "--min-stations", "2", "--max-stations", "2",
                             "--headings", "3", "--seed", "3", "--threads", "2"});
  // clang-format on
  ASSERT_EQ(sim.status, 0) << sim.err;
  const std::string calibrate = "calibrate with: rigcal calibrate --field " +
                                (data / "field.csv").string() + " --sessions " + data.string() +
                                " --out result.json";
  EXPECT_NE(sim.out.find(calibrate), std::string::npos) << sim.out;
  const std::string compare =
      "then compare with the truth: rigcal compare result.json " + (data / "truth.json").string();
  EXPECT_NE(sim.out.find(compare), std::string::npos) << sim.out;

  const fs::path result = dir_ / "result.json";
  const CliRun cal = Rigcal({"calibrate", "--field", (data / "field.csv").string(), "--sessions",
                             data.string(), "--no-batches", "--out", result.string()});
  ASSERT_EQ(cal.status, 0) << cal.err;
  EXPECT_NE(cal.out.find(data.string() + ": a folder of 2 session(s), each one batch: s1, s2"),
            std::string::npos)
      << cal.out;
  // No error beyond 5 sigma: the sigmas mean what they say.
  const CliRun cmp =
      Rigcal({"compare", result.string(), (data / "truth.json").string(), "--max-z", "5"});
  ASSERT_EQ(cmp.status, 0) << cmp.err << cmp.out;
  std::printf("%s", cmp.out.c_str());
  // Every camera's interior and relative orientation, each against its sigma.
  EXPECT_NE(cmp.out.find("  0 f "), std::string::npos) << cmp.out;
  EXPECT_NE(cmp.out.find("  2 kappa "), std::string::npos) << cmp.out;
  EXPECT_NE(cmp.out.find("parameters: within 1 sigma"), std::string::npos) << cmp.out;
  EXPECT_NE(cmp.out.find("largest |z|: "), std::string::npos) << cmp.out;
}

// The unsurveyed workflow through the command line: a rendered room whose
// markers hang off their nominal places, self-calibrated with --survey-out,
// the field compared with where the markers hang, and the survey reused as
// a normal --field.
TEST_F(SimCommandsTest, AnUnsurveyedRoomSelfCalibratesAndItsSurveyIsAFieldFile) {
  const fs::path data = dir_ / "room";
  // clang-format off
  const CliRun sim = Rigcal({"simulate", "--unsurveyed", "hand", "--out", data.string(),
                             "--width", "960", "--height", "540", "--pixel-size-mm", "0.005",
                             "--batches", "2", "--min-stations", "3", "--max-stations", "3",
                             "--headings", "3", "--seed", "4", "--threads", "2"});
  // clang-format on
  ASSERT_EQ(sim.status, 0) << sim.err;
  EXPECT_NE(sim.out.find("--survey-out survey.csv --out result.json"), std::string::npos)
      << sim.out;
  const auto nominal = ReadFieldFile(data / "field.csv");
  ASSERT_TRUE(nominal.ok()) << nominal.error();
  const auto truth = ReadFieldFile(data / "field_truth.csv");
  ASSERT_TRUE(truth.ok()) << truth.error();
  EXPECT_EQ(nominal->planes.size(), 3u);  // the walls; no floor by default
  EXPECT_EQ(nominal->distances.size(), 1u);
  for (const FieldMarker& m : nominal->markers) {
    ASSERT_TRUE(m.on_plane && !m.position) << FormatExternalCode(m.code);
  }

  const fs::path result = dir_ / "result.json", survey = dir_ / "survey.csv";
  const CliRun cal =
      Rigcal({"calibrate", "--field", (data / "field.csv").string(), "--sessions", data.string(),
              "--survey-out", survey.string(), "--out", result.string()});
  ASSERT_EQ(cal.status, 0) << cal.err;
  EXPECT_NE(cal.out.find("Field (self-calibrated, object frame of plane 'wall0')"),
            std::string::npos)
      << cal.out;
  const CliRun cmp = Rigcal({"compare", result.string(), (data / "truth.json").string()});
  ASSERT_EQ(cmp.status, 0) << cmp.err;
  std::printf("%s", cmp.out.substr(cmp.out.find("Field against")).c_str());
  const auto read = ReadCalibrationResult(result);
  ASSERT_TRUE(read.ok()) << read.error();
  std::map<uint16_t, Eigen::Vector3d> hanging;
  for (const FieldMarker& m : truth->markers) hanging[m.code] = *m.position;
  const auto field = CompareResultField(*read, hanging, result.string());
  ASSERT_TRUE(field.ok() && *field) << (field.ok() ? "no field" : field.error());
  // Markers placed by hand to 3 mm, found to about half a millimetre (the
  // well-seen ones far better), with honest sigmas.
  EXPECT_GT((*field)->points, 150u);
  EXPECT_LT((*field)->rms_mm, 1.0);
  EXPECT_GT((*field)->error_over_sigma_rms, 0.5);
  EXPECT_LT((*field)->error_over_sigma_rms, 2.0);
  EXPECT_LT(std::abs((*field)->scale_ppm), 3.0 * (*field)->scale_sigma_ppm);

  // The report shows the field.
  const fs::path html = dir_ / "report.html";
  const CliRun report = Rigcal({"report", result.string(), "--out", html.string()});
  ASSERT_EQ(report.status, 0) << report.err;
  const auto page = ReadFile(html);
  ASSERT_TRUE(page.ok());
  EXPECT_NE(page->find("<section id=\"field\"><h2>Field (self-calibrated)</h2>"),
            std::string::npos);
  EXPECT_NE(page->find("<a href=\"#field\">field</a>"), std::string::npos);
  EXPECT_NE(page->find("<td>wall2</td>"), std::string::npos);

  // The survey: a surveyed field file, every point found with its sigma;
  // coded markers the images never showed keep their codes, no coordinates.
  const auto surveyed = ReadFieldFile(survey);
  ASSERT_TRUE(surveyed.ok()) << surveyed.error();
  size_t found = 0;
  for (const FieldMarker& m : surveyed->markers) {
    if (!m.position) {
      EXPECT_EQ(m.kind, MarkerKind::kCoded) << FormatExternalCode(m.code);
      continue;
    }
    ++found;
    EXPECT_TRUE(m.sigma_mm && *m.sigma_mm > 0.0) << FormatExternalCode(m.code);
  }
  EXPECT_EQ(found, (*field)->points);
  const fs::path again = dir_ / "again.json";
  const CliRun reuse = Rigcal({"calibrate", "--field", survey.string(), "--sessions", data.string(),
                               "--out", again.string()});
  ASSERT_EQ(reuse.status, 0) << reuse.err;
  EXPECT_EQ(reuse.out.find("self-calibrated"), std::string::npos);
  const CliRun cmp_again =
      Rigcal({"compare", again.string(), (data / "truth.json").string(), "--max-z", "5"});
  EXPECT_EQ(cmp_again.status, 0) << cmp_again.err << cmp_again.out;
}

TEST_F(SimCommandsTest, SimulateIsDeterministic) {
  std::vector<std::string> args = {"simulate", "--batches",      "1",  "--min-stations",
                                   "1",        "--max-stations", "1",  "--headings",
                                   "1",        "--format",       "jpg"};
  args.insert(args.end(), kSmall.begin(), kSmall.end());
  auto with_out = [&](const fs::path& out) {
    std::vector<std::string> a = args;
    a.insert(a.end(), {"--out", out.string()});
    return Rigcal(a);
  };
  ASSERT_EQ(with_out(dir_ / "a").status, 0);
  ASSERT_EQ(with_out(dir_ / "b").status, 0);
  EXPECT_EQ(*ReadFile(dir_ / "a" / "truth.json"), *ReadFile(dir_ / "b" / "truth.json"));
  for (int c = 0; c < 8; ++c) {
    const std::string name = "cam" + std::to_string(c) + ".jpg";
    EXPECT_EQ(*ReadFile(dir_ / "a" / "s1" / "e0000" / name),
              *ReadFile(dir_ / "b" / "s1" / "e0000" / name));
  }
}

TEST_F(SimCommandsTest, SimulateRefusesANonEmptyDirectoryAndBadOptions) {
  fs::create_directories(dir_);
  std::ofstream(dir_ / "keep.txt") << "precious";
  const CliRun r = Rigcal({"simulate", "--out", dir_.string(), "--no-images"});
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.err.find("not empty"), std::string::npos) << r.err;
  EXPECT_EQ(*ReadFile(dir_ / "keep.txt"), "precious");

  const CliRun bad = Rigcal({"simulate", "--out", (dir_ / "x").string(), "--cameras", "0"});
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.err.find("--cameras: 0 is not 1 to 64"), std::string::npos) << bad.err;
  EXPECT_EQ(Rigcal({"simulate"}).status, 2);
  EXPECT_EQ(Rigcal({"simulate", "--out", "x", "--format", "gif"}).status, 2);

  std::ofstream(dir_ / "rig.csv") << "x_mm,y_mm,z_mm,heading_deg,tilt_deg\n0,0,0,abc,0\n";
  const CliRun layout =
      Rigcal({"simulate", "--out", (dir_ / "y").string(), "--layout", (dir_ / "rig.csv").string()});
  EXPECT_EQ(layout.status, 1);
  EXPECT_NE(layout.err.find("rig.csv:2: 'heading_deg' is not a number"), std::string::npos)
      << layout.err;
}

TEST_F(SimCommandsTest, TargetWritesSheetsOfMarkersAndOfAFieldPlane) {
  fs::create_directories(dir_);
  const CliRun coded =
      Rigcal({"target", "coded", "--internal", "3,7-9", "--radius-mm", "30", "--svg",
              (dir_ / "coded.svg").string(), "--pdf", (dir_ / "coded.pdf").string()});
  ASSERT_EQ(coded.status, 0) << coded.err;
  EXPECT_TRUE(fs::exists(dir_ / "coded.pdf"));
  const std::string svg =
      *ReadFile(fs::exists(dir_ / "coded.svg") ? dir_ / "coded.svg" : dir_ / "coded-1.svg");
  EXPECT_NE(svg.find("<circle"), std::string::npos);
  EXPECT_NE(svg.find("int 3 (000011)"), std::string::npos);

  ASSERT_EQ(Rigcal({"simulate", "--out", (dir_ / "data").string(), "--no-images"}).status, 0);
  const CliRun plane = Rigcal({"target", "plane", "--field", (dir_ / "data" / "field.csv").string(),
                               "--plane", "3", "--svg", (dir_ / "floor.svg").string()});
  ASSERT_EQ(plane.status, 0) << plane.err;
  EXPECT_NE(plane.out.find("plane 3 of field.csv: 1 page(s)"), std::string::npos) << plane.out;
  EXPECT_NE(ReadFile(dir_ / "floor.svg")->find("int "), std::string::npos);

  EXPECT_EQ(Rigcal({"target", "coded", "--internal", "5-2", "--svg", "x.svg"}).status, 2);
  EXPECT_EQ(Rigcal({"target", "plane", "--svg", "x.svg"}).status, 2);
  EXPECT_EQ(Rigcal({"target", "coded"}).status, 2);
  const CliRun no_plane =
      Rigcal({"target", "plane", "--field", (dir_ / "data" / "field.csv").string(), "--plane", "7",
              "--svg", (dir_ / "p.svg").string()});
  EXPECT_EQ(no_plane.status, 1);
  EXPECT_NE(no_plane.err.find("there is no plane 7"), std::string::npos) << no_plane.err;
}

}  // namespace
}  // namespace rigcal::cli
