// SPDX-License-Identifier: Apache-2.0
// rigcal calibrate end to end on simulator sessions with stored detections,
// and its bad-input behaviour: one line naming camera and epoch, no result
// file written.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "calib/result/result.h"
#include "tests/calib/adjust/sim_data.h"
#include "tests/calib/adjust/sim_session.h"
#include "tools/rigcal/command.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;

class CalibrateCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(RIGCAL_BINARY_DIR) / "test_tmp" /
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    auto scene = MakeSyntheticScene(testing::SmallSceneOptions(5, /*batches=*/2, /*stations=*/3));
    ASSERT_TRUE(scene.ok()) << scene.error();
    scene_ = std::move(*scene);
    observations_ = NoisyObservations(scene_, 0.1, 11);
    ASSERT_TRUE(WriteFieldFile(dir_ / "field.csv", scene_.field.surveyed).ok());
  }

  void WriteSessions() {
    for (size_t b = 0; b < scene_.batches.size(); ++b) {
      testing::WriteSimSession(scene_, observations_, b, dir_ / scene_.batches[b].name);
    }
  }

  int Run(std::vector<std::string> args) {
    out_.str("");
    err_.str("");
    args.insert(args.begin(), "calibrate");
    return cli::RunRigcal(args, {out_, err_});
  }

  fs::path dir_;
  SyntheticScene scene_;
  Observations observations_;
  std::ostringstream out_, err_;
};

TEST_F(CalibrateCommand, CalibratesTwoBatchesAndWritesTheResult) {
  WriteSessions();
  const fs::path out = dir_ / "result.json";
  std::vector<std::string> args = {"--field",        (dir_ / "field.csv").string(),
                                   "--epochs",       (dir_ / "s1").string(),
                                   "--epochs",       (dir_ / "s2").string(),
                                   "--check-points", "12",
                                   "--threads",      "2",
                                   "--out",          out.string()};
  // Sanitizer builds leave the per-batch analysis (4 more adjustments) to
  // the accuracy test.
  if (testing::kSanitizedBuild) args.push_back("--no-batches");
  ASSERT_EQ(Run(args), 0) << err_.str();
  const auto result = ReadCalibrationResult(out);
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_EQ(result->method, "rig");
  ASSERT_EQ(result->cameras.size(), 8u);
  EXPECT_NEAR(result->adjustment.sigma0_px, 0.1, 0.015);
  EXPECT_EQ(result->adjustment.dof, result->adjustment.observations - result->adjustment.unknowns);
  EXPECT_EQ(result->check_points.count, 12);
  EXPECT_LT(result->check_points.rms_mm.maxCoeff(), 1.0);  // survey noise 0, 0.1 px image noise
  for (const ResultCamera& c : result->cameras) {
    EXPECT_NEAR(c.interior[kF], scene_.rig.cameras[static_cast<size_t>(c.index)].interior[kF],
                0.01);
    EXPECT_LT(c.rms_xy_px, 0.2);
    EXPECT_GT(c.interior_sigma[kF], 0.0);
    EXPECT_LT(
        (c.t_mm - scene_.rig.cameras[static_cast<size_t>(c.index)].master_from_cam.translation)
            .norm(),
        2.0);
  }
  if (!testing::kSanitizedBuild) {
    ASSERT_TRUE(result->extra.contains("batches"));
    EXPECT_EQ(result->extra["batches"]["rig"]["per_batch"].size(), 2u);
  }
  // The summary has the paper's table header.
  EXPECT_NE(out_.str().find("RMS xy/um"), std::string::npos);
  EXPECT_NE(out_.str().find("RMS Z/mm"), std::string::npos);
  // It fits a 100-column terminal, and gives the pixel camera matrix and the
  // relative orientation in OpenCV's convention (docs/formats.md "Exports").
  const std::string summary = out_.str();
  std::istringstream lines(summary);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("result written to ", 0) == 0) continue;  // a path of any length
    EXPECT_LE(line.size(), 100u) << line;
  }
  const ResultCamera& c3 = result->cameras[3];
  const double px = c3.geometry.pixel_size_mm;
  char fx[32], cy[32];
  std::snprintf(fx, sizeof fx, "%.2f", c3.interior[kF] / px / (1.0 - c3.interior[kB1]));
  std::snprintf(cy, sizeof cy, "%.2f", 0.5 * (c3.geometry.height - 1) - c3.interior[kY0] / px);
  EXPECT_NE(summary.find("In pixels (OpenCV camera matrix"), std::string::npos) << summary;
  EXPECT_NE(summary.find(fx), std::string::npos) << fx << "\n" << summary;
  EXPECT_NE(summary.find(cy), std::string::npos) << cy << "\n" << summary;
  const Eigen::Matrix3d flip = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  const Eigen::Vector3d t_cv = -flip * c3.r.transpose() * c3.t_mm;
  char tx[32];
  std::snprintf(tx, sizeof tx, "%.2f", t_cv.x());
  const size_t cv_table = summary.find("The same in OpenCV's camera convention");
  ASSERT_NE(cv_table, std::string::npos) << summary;
  EXPECT_NE(summary.find(std::string("  3"), cv_table), std::string::npos);
  EXPECT_NE(summary.find(tx, cv_table), std::string::npos) << tx << "\n" << summary;

  // Method A writes its spread over epochs.
  ASSERT_EQ(Run({"--field", (dir_ / "field.csv").string(), "--epochs", (dir_ / "s1").string(),
                 "--method", "single", "--fix", "b1,b2", "--out", out.string()}),
            0)
      << err_.str();
  const auto single = ReadCalibrationResult(out);
  ASSERT_TRUE(single.ok()) << single.error();
  EXPECT_EQ(single->method, "single");
  ASSERT_TRUE(single->cameras[1].spread);
  EXPECT_GT(single->cameras[1].spread->epochs, 1);
  EXPECT_EQ(single->cameras[2].interior[kB1], 0.0);
  EXPECT_EQ(single->cameras[2].interior_sigma[kB1], 0.0);
}

TEST_F(CalibrateCommand, CameraThatNeverSeesTheFieldIsNamedAndNothingIsWritten) {
  for (auto& batch : observations_) {
    for (auto& epoch : batch) epoch[3].clear();
  }
  WriteSessions();
  const fs::path out = dir_ / "result.json";
  EXPECT_EQ(Run({"--field", (dir_ / "field.csv").string(), "--epochs", (dir_ / "s1").string(),
                 "--out", out.string()}),
            1);
  EXPECT_NE(err_.str().find("camera 3 never sees the field"), std::string::npos) << err_.str();
  const std::string err = err_.str();
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1);
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(CalibrateCommand, TooFewPointsNamesCameraAndEpochAndAnExistingResultSurvives) {
  // Camera 5 sees only 3 markers in every epoch.
  for (auto& batch : observations_) {
    for (auto& epoch : batch) {
      if (epoch[5].size() > 3) epoch[5].resize(3);
    }
  }
  WriteSessions();
  const fs::path out = dir_ / "result.json";
  const std::string previous = "{\"format\": \"rigcal.calibration/1\", \"previous\": true}";
  std::ofstream(out) << previous;
  EXPECT_EQ(Run({"--field", (dir_ / "field.csv").string(), "--epochs", (dir_ / "s1").string(),
                 "--out", out.string()}),
            1);
  EXPECT_NE(err_.str().find("camera 5"), std::string::npos) << err_.str();
  EXPECT_NE(err_.str().find("/cam5: 3"), std::string::npos) << err_.str();
  std::ifstream in(out);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text, previous);
}

TEST_F(CalibrateCommand, MissingDetectionsAndUnreadableImagesNameTheImage) {
  WriteSessions();
  // An epoch without stored detections: cam2 in epoch.json has none.
  const fs::path epoch_json = dir_ / "s1" / "e0001" / "epoch.json";
  std::ifstream in(epoch_json);
  nlohmann::json doc = nlohmann::json::parse(in);
  in.close();
  doc["cameras"][2].erase("detections");
  std::ofstream(epoch_json) << doc.dump();
  const fs::path out = dir_ / "result.json";
  EXPECT_EQ(Run({"--field", (dir_ / "field.csv").string(), "--epochs", (dir_ / "s1").string(),
                 "--out", out.string()}),
            1);
  // Without stored detections the image is decoded, and the placeholder cannot be.
  EXPECT_NE(err_.str().find("s1/e0001/cam2"), std::string::npos) << err_.str();
  EXPECT_NE(err_.str().find("cannot decode"), std::string::npos) << err_.str();
  EXPECT_FALSE(fs::exists(out));

  // A chessboard target needs the images: the placeholder cannot be decoded.
  EXPECT_EQ(Run({"--target", "chessboard:9x6:25", "--epochs", (dir_ / "s1").string(), "--out",
                 out.string()}),
            1);
  EXPECT_NE(err_.str().find("s1/e0000/cam0"), std::string::npos) << err_.str();
  EXPECT_NE(err_.str().find("cannot decode"), std::string::npos) << err_.str();
  EXPECT_FALSE(fs::exists(out));
}

// The layout rigcal capture and rigcald write: a folder of sessions, each a batch.
TEST_F(CalibrateCommand, AFolderOfSessionsIsOneBatchPerSession) {
  const fs::path folder = dir_ / "cap" / "sessions";
  for (size_t b = 0; b < scene_.batches.size(); ++b) {
    testing::WriteSimSession(scene_, observations_, b, folder / scene_.batches[b].name);
  }
  fs::create_directories(folder / "notes");
  const fs::path out = dir_ / "result.json";
  ASSERT_EQ(Run({"--field", (dir_ / "field.csv").string(), "--sessions", folder.string(),
                 "--no-batches", "--out", out.string()}),
            0)
      << err_.str();
  EXPECT_NE(out_.str().find(folder.string() +
                            ": a folder of 2 session(s), each one batch: s1, s2 (not sessions, "
                            "skipped: notes)"),
            std::string::npos)
      << out_.str();
  EXPECT_NE(out_.str().find("epochs in 2 batch(es)"), std::string::npos) << out_.str();
  ASSERT_TRUE(ReadCalibrationResult(out).ok());

  // A folder with nothing in it is named, and nothing is written.
  fs::create_directories(dir_ / "empty" / "x");
  EXPECT_EQ(Run({"--field", (dir_ / "field.csv").string(), "--epochs", (dir_ / "empty").string(),
                 "--out", (dir_ / "none.json").string()}),
            1);
  EXPECT_NE(err_.str().find("empty: no epoch (a folder of cam<N>.jpg|png|pgm images) in it or in "
                            "its sub-folders"),
            std::string::npos)
      << err_.str();
  EXPECT_FALSE(fs::exists(dir_ / "none.json"));
}

TEST_F(CalibrateCommand, UsageErrors) {
  EXPECT_EQ(Run({"--epochs", "x", "--out", "y"}), 2);
  EXPECT_EQ(Run({"--target", "chessboard:9:25", "--epochs", "x", "--out", "y"}), 2);
  EXPECT_NE(err_.str().find("chessboard:COLSxROWS:SQUARE_MM"), std::string::npos);
  EXPECT_EQ(Run({"--field", "f", "--target", "chessboard:9x6:25", "--epochs", "x", "--out", "y"}),
            2);
}

}  // namespace
}  // namespace rigcal

namespace rigcal {
namespace {

// Issue 5, item 9: rendered images decoded on the fly by `rigcal calibrate`
// (the decoder of `rigcal decode`) give σ0 ≤ 0.10 px, and the interior agrees
// with the simulator's truth. Three cameras of the ring at 960x540 (the
// default field of view) keep the rendering to a few seconds.
TEST(CalibrateRendered, DecodedOnTheFlySigma0IsAtMostATenthOfAPixel) {
  const fs::path dir = fs::path(RIGCAL_BINARY_DIR) / "test_tmp" / "CalibrateRendered";
  fs::remove_all(dir);
  std::ostringstream out, err;
  ASSERT_EQ(
      cli::RunRigcal(
          {"simulate", "--out",          dir.string(), "--cameras",      "3",   "--batches",
           "1",        "--min-stations", "3",          "--max-stations", "3",   "--headings",
           "2",        "--width",        "960",        "--height",       "540", "--pixel-size-mm",
           "0.005",    "--threads",      "2",          "--seed",         "3"},
          {out, err}),
      0)
      << err.str();
  const fs::path result_path = dir / "result.json";
  ASSERT_EQ(cli::RunRigcal({"calibrate", "--field", (dir / "field.csv").string(), "--epochs",
                            (dir / "s1").string(), "--threads", "2", "--out", result_path.string()},
                           {out, err}),
            0)
      << err.str();
  const auto result = ReadCalibrationResult(result_path);
  ASSERT_TRUE(result.ok()) << result.error();
  ASSERT_EQ(result->cameras.size(), 3u);
  std::printf("rendered and decoded: sigma0 %.4f px, n %d\n", result->adjustment.sigma0_px,
              result->adjustment.observations);
  EXPECT_LE(result->adjustment.sigma0_px, 0.10);
  EXPECT_GT(result->adjustment.observations, 600);

  // field.csv carries the survey's sigma_mm: weighted control points, unless
  // --fixed-control holds them.
  EXPECT_NE(out.str().find("Weighted control points: "), std::string::npos);
  std::ostringstream fixed_out;
  ASSERT_EQ(cli::RunRigcal(
                {"calibrate", "--field", (dir / "field.csv").string(), "--epochs",
                 (dir / "s1").string(), "--fixed-control", "--out", (dir / "fixed.json").string()},
                {fixed_out, err}),
            0)
      << err.str();
  EXPECT_EQ(fixed_out.str().find("Weighted control points: "), std::string::npos);
  const auto fixed = ReadCalibrationResult(dir / "fixed.json");
  ASSERT_TRUE(fixed.ok()) << fixed.error();
  EXPECT_LT(fixed->adjustment.unknowns, result->adjustment.unknowns);

  const auto truth_text = ReadFile(dir / "truth.json");
  ASSERT_TRUE(truth_text.ok()) << truth_text.error();
  const auto truth = nlohmann::json::parse(*truth_text);
  for (const ResultCamera& c : result->cameras) {
    const double f_true =
        truth["cameras"][static_cast<size_t>(c.index)]["interior"]["f"].get<double>();
    EXPECT_NEAR(c.interior[kF], f_true, 1e-3 * f_true) << "camera " << c.index;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace rigcal
