// SPDX-License-Identifier: Apache-2.0
// An unsurveyed field as a user makes one: rigcal field layout writes it,
// rigcal field describes it, rigcal target prints its planes and a scale
// bar, and the commands that still need a survey refuse it in one line.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>

#include "calib/field/field.h"
#include "tests/testing/test_directory.h"
#include "tests/tools/rigcal/run_rigcal.h"
#include "util/atomic_file.h"

namespace rigcal::cli {
namespace {

namespace fs = std::filesystem;

class UnsurveyedFieldCommands : public ::testing::Test {
 protected:
  testing::TestDirectory tmp_{"unsurveyed_cli"};
  const fs::path dir_ = tmp_.path();
  const std::string field_ = (dir_ / "field.csv").string();

  CliRun Layout(std::vector<std::string> extra = {}) const {
    std::vector<std::string> args = {"field",         "layout",
                                     "--plane",       "north:10x6:200",
                                     "--plane",       "east:6x6:200:20,0",
                                     "--gap",         "north:4-5,3-5",
                                     "--coded-every", "3",
                                     "--free",        "6401,6402",
                                     "--distance",    "6401,6402,1000.5,0.05",
                                     "--sigma-mm",    "3",
                                     "--sigma-n-mm",  "1.5",
                                     "--out",         field_};
    args.insert(args.end(), extra.begin(), extra.end());
    return Rigcal(args);
  }
};

TEST_F(UnsurveyedFieldCommands, LayoutWritesAFieldThatFieldDescribes) {
  const CliRun r = Layout();
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("wrote " + field_ + ": 92 markers"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("object frame: plane 'north'"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("rigcal target plane --field " + field_ + " --plane east"),
            std::string::npos)
      << r.out;

  const auto field = ReadFieldFile(field_);
  ASSERT_TRUE(field.ok()) << field.error();
  EXPECT_EQ(field->planes, (std::vector<std::string>{"north", "east"}));
  EXPECT_EQ(field->FindByCode(0x0404), nullptr);  // in the gap
  EXPECT_EQ(field->FindByCode(0x1502)->on_plane->uv_mm, Eigen::Vector2d(200, 400));
  EXPECT_EQ(field->FindByCode(0x1502)->on_plane->sigma_n_mm, 1.5);
  ASSERT_EQ(field->distances.size(), 1u);
  EXPECT_EQ(field->distances[0].length_mm, 1000.5);

  const CliRun f = Rigcal({"field", field_});
  ASSERT_EQ(f.status, 0) << f.err;
  EXPECT_NE(f.out.find("unsurveyed: 90 plane row(s) on 2 plane(s)"), std::string::npos) << f.out;
  EXPECT_NE(f.out.find("the object frame is plane 'north'), 2 free coded marker(s), 1 distance(s)"),
            std::string::npos)
      << f.out;
  EXPECT_NE(f.out.find("free coded markers: 6401 (int "), std::string::npos) << f.out;
  EXPECT_NE(f.out.find("distance 6401-6402: 1000.5 mm, sigma 0.05 mm"), std::string::npos) << f.out;
  EXPECT_NE(f.out.find("  plane 0 'north': 54 markers"), std::string::npos) << f.out;
  EXPECT_NE(f.out.find("nominal, 1800 x 1000 mm, sigma 3 mm in the plane, 1.5 mm across"),
            std::string::npos)
      << f.out;
  EXPECT_NE(f.out.find("  plane 1 'east': 36 markers"), std::string::npos) << f.out;
}

TEST_F(UnsurveyedFieldCommands, TargetPlanePrintsAPlaneByNameOrIndex) {
  ASSERT_EQ(Layout().status, 0);
  const CliRun byname = Rigcal({"target", "plane", "--field", field_, "--plane", "east", "--svg",
                                (dir_ / "east.svg").string()});
  ASSERT_EQ(byname.status, 0) << byname.err;
  // 6 x 6 at 200 mm: 1000 mm between the outer centres, R 40 and a 50 mm margin either side.
  EXPECT_NE(byname.out.find("plane 1 'east' of field.csv: 1 page(s) of 1180 x 1190 mm"),
            std::string::npos)
      << byname.out;
  const std::string svg = *ReadFile(dir_ / "east.svg");
  EXPECT_NE(svg.find(">1400 int "), std::string::npos);  // codes CCRR beside the markers
  const std::regex disk(R"re(<circle cx="[-0-9.e]+" cy="[-0-9.e]+" r="40" fill="black"/>)re");
  EXPECT_EQ(
      std::distance(std::sregex_iterator(svg.begin(), svg.end(), disk), std::sregex_iterator()),
      4);  // coded every 3: offsets 0 and 3 along both

  const CliRun tiled = Rigcal({"target", "plane", "--field", field_, "--plane", "0", "--tile", "a4",
                               "--pdf", (dir_ / "north.pdf").string()});
  ASSERT_EQ(tiled.status, 0) << tiled.err;
  EXPECT_NE(tiled.out.find("plane 0 'north' of field.csv"), std::string::npos) << tiled.out;
  EXPECT_NE(tiled.out.find("tiled onto"), std::string::npos) << tiled.out;

  const CliRun missing = Rigcal({"target", "plane", "--field", field_, "--plane", "south", "--svg",
                                 (dir_ / "x.svg").string()});
  EXPECT_EQ(missing.status, kExitFailed);
  EXPECT_NE(missing.err.find("--plane 'south' is neither a plane of the field (north, east)"),
            std::string::npos)
      << missing.err;
  const CliRun beyond = Rigcal(
      {"target", "plane", "--field", field_, "--plane", "2", "--svg", (dir_ / "x.svg").string()});
  EXPECT_EQ(beyond.status, kExitFailed);
  EXPECT_NE(beyond.err.find("there is no plane 2"), std::string::npos) << beyond.err;
}

TEST_F(UnsurveyedFieldCommands, ScaleBarSaysWhatToMeasureAndTheLineToAdd) {
  ASSERT_EQ(Layout().status, 0);
  const CliRun r =
      Rigcal({"target", "scalebar", "--field", field_, "--codes", "6401,6402", "--separation-mm",
              "500", "--svg", (dir_ / "bar.svg").string(), "--pdf", (dir_ / "bar.pdf").string()});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("scale bar 6401-6402: 1 page(s) of 600 x "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("measure the distance between the centres of coded markers 6401"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("\n  # distance=6401,6402,MEASURED_MM,SIGMA_MM\n"), std::string::npos)
      << r.out;
  const std::string svg = *ReadFile(dir_ / "bar.svg");
  EXPECT_NE(svg.find("# distance=6401,6402,MEASURED_MM,SIGMA_MM"), std::string::npos);
  // The two disks at true size, their centres 500 mm apart.
  const std::regex disk(R"re(<circle cx="([-0-9.e]+)" cy="([-0-9.e]+)" r="40" fill="black"/>)re");
  std::vector<double> x;
  for (std::sregex_iterator it(svg.begin(), svg.end(), disk), end; it != end; ++it) {
    x.push_back(std::stod((*it)[1]));
  }
  ASSERT_EQ(x.size(), 2u);
  EXPECT_NEAR(x[1] - x[0], 500.0, 1e-9);
  EXPECT_TRUE(fs::exists(dir_ / "bar.pdf"));

  const CliRun common = Rigcal({"target", "scalebar", "--field", field_, "--codes", "6401,0101",
                                "--separation-mm", "500", "--svg", (dir_ / "x.svg").string()});
  EXPECT_EQ(common.status, kExitFailed);
  EXPECT_NE(common.err.find("0101 is not a coded marker of"), std::string::npos) << common.err;
  const CliRun short_bar = Rigcal({"target", "scalebar", "--field", field_, "--codes", "6401,6402",
                                   "--separation-mm", "50", "--svg", (dir_ / "x.svg").string()});
  EXPECT_EQ(short_bar.status, kExitFailed);
  EXPECT_NE(short_bar.err.find("too short"), std::string::npos) << short_bar.err;
  EXPECT_EQ(Rigcal({"target", "scalebar", "--field", field_, "--svg", "x.svg"}).status, kExitUsage);
}

TEST_F(UnsurveyedFieldCommands, CalibrateRefusesWhatNeedsASurveyInOneLine) {
  ASSERT_EQ(Layout().status, 0);
  // calibrate self-calibrates such a field; what needs a survey is refused.
  const CliRun check = Rigcal({"calibrate", "--field", field_, "--epochs", (dir_ / "none").string(),
                               "--check-points", "2", "--out", (dir_ / "result.json").string()});
  EXPECT_EQ(check.status, kExitUsage);
  EXPECT_NE(check.err.find(": check points need surveyed coordinates (--check-points)"),
            std::string::npos)
      << check.err;
  EXPECT_EQ(std::count(check.err.begin(), check.err.end(), '\n'), 1) << check.err;
  const CliRun over_field =
      Rigcal({"calibrate", "--field", field_, "--epochs", (dir_ / "none").string(), "--survey-out",
              field_, "--out", (dir_ / "result.json").string()});
  EXPECT_EQ(over_field.status, kExitUsage);
  EXPECT_NE(over_field.err.find("--survey-out " + field_ + " is the --field file"),
            std::string::npos)
      << over_field.err;
  EXPECT_FALSE(fs::exists(dir_ / "result.json"));
  EXPECT_TRUE(ReadFieldFile(field_).ok()) << "the field file is untouched";
}

TEST_F(UnsurveyedFieldCommands, DecodeLabelsAgainstPlaneRows) {
  ASSERT_EQ(Layout().status, 0);
  std::ofstream(dir_ / "img.pgm") << "P5\n4 4\n255\n" << std::string(16, '\0');
  const CliRun decode = Rigcal({"decode", "--field", field_, (dir_ / "img.pgm").string()});
  EXPECT_EQ(decode.status, 0) << decode.err;
  EXPECT_NE(decode.out.find("rigcal.detections/1"), std::string::npos) << decode.out;
}

TEST_F(UnsurveyedFieldCommands, OutReplacesOnlyAFieldFileUnlessForced) {
  std::ofstream(field_) << "my notes, not a field\n";
  const CliRun refused = Layout();
  EXPECT_EQ(refused.status, kExitFailed);
  EXPECT_NE(refused.err.find("exists and is not a field file: give --force"), std::string::npos)
      << refused.err;
  EXPECT_EQ(*ReadFile(field_), "my notes, not a field\n");
  ASSERT_EQ(Layout({"--force"}).status, 0);
  EXPECT_TRUE(ReadFieldFile(field_).ok());
  ASSERT_EQ(Layout().status, 0) << "a field file is replaced";
}

TEST_F(UnsurveyedFieldCommands, BadLayoutsAreOneLine) {
  struct Case {
    std::vector<std::string> args;
    int status;
    const char* expected;
  };
  const std::vector<Case> cases = {
      {{"--plane", "north:10by6:200"}, kExitUsage, "is not NAME:COLSxROWS:PITCH_MM"},
      {{"--gap", "south:1-2,1-2"}, kExitUsage, "names no --plane"},
      {{"--gap", "north:1-2"}, kExitUsage, "is not PLANE:C0-C1,R0-R1"},
      {{"--coded", "64O1"}, kExitUsage, "--coded: '64O1' is not four hex digits"},
      {{"--distance", "6401,6401,100,1"}, kExitUsage, "--distance: distance: names marker 6401"},
      {{"--distance", "6401,7777,100,1"}, kExitFailed, "marker 7777 is not in the layout"},
      {{"--plane", "west:6x6:200:21,0"}, kExitFailed, "both hold grid position"},
      {{"--plane", "big:30x30:200:40,0"}, kExitFailed, "more than 64 coded markers"},
  };
  for (const Case& c : cases) {
    const CliRun r = Layout(c.args);
    EXPECT_EQ(r.status, c.status) << c.args[1] << ": " << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(field_)) << c.args[1];
  }
}

}  // namespace
}  // namespace rigcal::cli
