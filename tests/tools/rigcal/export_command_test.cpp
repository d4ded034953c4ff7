// SPDX-License-Identifier: Apache-2.0
// rigcal export: every format from a result.json, the fit figures printed,
// the warning past 0.1 px, and one line on bad input with nothing written.

#include <gtest/gtest.h>

#include <filesystem>

#include "calib/result/result.h"
#include "tests/calib/export/export_test_support.h"
#include "tests/testing/test_directory.h"
#include "tests/tools/rigcal/run_rigcal.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;
using cli::Rigcal;

class ExportCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    result_ = dir_.path() / "result.json";
    ASSERT_TRUE(WriteCalibrationResult(result_, testing::DefaultRingResult()).ok());
  }

  int Lines(const std::string& text) {
    return static_cast<int>(std::count(text.begin(), text.end(), '\n'));
  }

  testing::TestDirectory dir_{"export_cmd"};
  fs::path result_;
};

TEST_F(ExportCommand, WritesEveryFormatAndPrintsEachCamerasFit) {
  const std::vector<std::pair<std::string, std::string>> formats = {
      {"opencv", "opencv.yaml"},
      {"ros", "ros/cam7.yaml"},
      {"kalibr", "camchain.yaml"},
      {"colmap", "rig_config.json"},
      {"mrcal", "mrcal/cam7.cameramodel"}};
  for (const auto& [format, file] : formats) {
    const fs::path out = dir_.path() / fs::path(file).begin()->string();
    const auto run =
        Rigcal({"export", "--format", format, result_.string(), "--out", out.string()});
    EXPECT_EQ(run.status, 0) << format << ": " << run.err;
    if (format == "kalibr" || format == "colmap") {
      // Their 4 coefficients lack k3: three of the ring's cameras fit to
      // 0.11-0.13 px at worst, a warning each.
      EXPECT_EQ(Lines(run.err), 3) << run.err;
      EXPECT_NE(run.err.find("warning: cam5: the " + format + " model"), std::string::npos);
    } else {
      EXPECT_EQ(run.err, "") << format;
    }
    EXPECT_TRUE(fs::exists(dir_.path() / file)) << file;
    // One line per camera with its RMS and max, and where it went; for
    // COLMAP also how to lay the epochs out as its rig configurator reads
    // them.
    EXPECT_EQ(Lines(run.out), format == "colmap" ? 12 : 9) << run.out;
    if (format == "colmap") {
      EXPECT_NE(run.out.find("for f in SESSIONS/*/e*/cam*.*; do"), std::string::npos) << run.out;
    }
    EXPECT_NE(run.out.find(format + " cam3: "), std::string::npos) << run.out;
    EXPECT_NE(run.out.find(" px, max 0.0"), std::string::npos) << run.out;
  }
  const auto rational = Rigcal({"export", "--format", "opencv", "--opencv-model", "rational",
                                result_.string(), "--out", (dir_.path() / "r.yaml").string()});
  EXPECT_EQ(rational.status, 0) << rational.err;
  EXPECT_NE(rational.out.find("k1 k2 p1 p2 k3 k4 k5 k6"), std::string::npos) << rational.out;
}

TEST_F(ExportCommand, WarnsWhenTheFitIsWorseThanATenthOfAPixel) {
  CalibrationResult result = testing::DefaultRingResult();
  result.cameras[2].interior[kB2] = 1e-3;  // shear: no target model has it
  ASSERT_TRUE(WriteCalibrationResult(result_, result).ok());
  const auto run = Rigcal({"export", "--format", "opencv", result_.string(), "--out",
                           (dir_.path() / "c.yaml").string()});
  EXPECT_EQ(run.status, 0) << run.err;
  EXPECT_EQ(Lines(run.err), 1) << run.err;
  EXPECT_NE(run.err.find("warning: cam2:"), std::string::npos) << run.err;
  EXPECT_TRUE(fs::exists(dir_.path() / "c.yaml"));
}

TEST_F(ExportCommand, BadInputIsOneLineAndWritesNothing) {
  const fs::path out = dir_.path() / "out.yaml";
  auto run = Rigcal({"export", "--format", "opencv", (dir_.path() / "none.json").string(), "--out",
                     out.string()});
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(Lines(run.err), 1) << run.err;
  EXPECT_NE(run.err.find("none.json"), std::string::npos) << run.err;

  ASSERT_TRUE(
      WriteFileAtomically(dir_.path() / "broken.json", "{\"format\": \"rigcal.calibration/1\"")
          .ok());
  run = Rigcal({"export", "--format", "opencv", (dir_.path() / "broken.json").string(), "--out",
                out.string()});
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(Lines(run.err), 1) << run.err;
  EXPECT_NE(run.err.find("broken.json"), std::string::npos) << run.err;

  CalibrationResult bad = testing::DefaultRingResult();
  bad.cameras[4].interior[kF] = -1.0;
  // Not one rigcal writes (WriteCalibrationResult refuses it): written by hand.
  ASSERT_FALSE(WriteCalibrationResult(dir_.path() / "bad.json", bad).ok());
  ASSERT_TRUE(
      WriteFileAtomically(dir_.path() / "bad.json", CalibrationResultToJson(bad).dump()).ok());
  run = Rigcal({"export", "--format", "ros", (dir_.path() / "bad.json").string(), "--out",
                (dir_.path() / "ros").string()});
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(Lines(run.err), 1) << run.err;
  EXPECT_NE(run.err.find("cameras[4].interior.f: -1 is not a focal length"), std::string::npos)
      << run.err;
  EXPECT_FALSE(fs::exists(dir_.path() / "ros"));

  run = Rigcal({"export", "--format", "matlab", result_.string(), "--out", out.string()});
  EXPECT_EQ(run.status, 2);
  EXPECT_EQ(Lines(run.err), 1) << run.err;
  run = Rigcal({"export", "--format", "opencv", result_.string()});
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.err.find("--out"), std::string::npos) << run.err;
  EXPECT_FALSE(fs::exists(out));

  // An output folder that does not exist.
  run = Rigcal({"export", "--format", "colmap", result_.string(), "--out",
                (dir_.path() / "no" / "rig.json").string()});
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(Lines(run.err), 1) << run.err;
}

TEST_F(ExportCommand, HelpNamesEveryFormat) {
  const auto run = Rigcal({"export", "--help"});
  EXPECT_EQ(run.status, 0);
  for (const char* f : {"opencv", "ros", "kalibr", "colmap", "mrcal", "--opencv-model"}) {
    EXPECT_NE(run.out.find(f), std::string::npos) << f;
  }
}

}  // namespace
}  // namespace rigcal
