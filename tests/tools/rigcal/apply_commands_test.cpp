// SPDX-License-Identifier: Apache-2.0
// rigcal project, unproject, undistort: the library's figures through CSV
// files, one line on bad input with nothing written, and images written
// under names that do not collide.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "calib/apply/projection.h"
#include "calib/result/result.h"
#include "tests/calib/apply/apply_test_support.h"
#include "tests/testing/test_directory.h"
#include "tests/tools/rigcal/run_rigcal.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;
using cli::Rigcal;

std::vector<std::vector<double>> ParseCsv(const std::string& text) {
  std::vector<std::vector<double>> rows;
  std::istringstream lines(text);
  std::string line;
  std::getline(lines, line);  // header
  while (std::getline(lines, line)) {
    std::vector<double> row;
    std::istringstream fields(line);
    for (std::string f; std::getline(fields, f, ',');) row.push_back(std::stod(f));
    rows.push_back(row);
  }
  return rows;
}

class ApplyCommands : public ::testing::Test {
 protected:
  void SetUp() override {
    ring_ = testing::ApplyRing(LensModelId::kKannalaBrandt);
    result_ = dir_.path() / "result.json";
    ASSERT_TRUE(WriteCalibrationResult(result_, ring_).ok());
  }
  fs::path Write(const std::string& name, const std::string& text) {
    const fs::path p = dir_.path() / name;
    EXPECT_TRUE(WriteFileAtomically(p, text).ok());
    return p;
  }

  testing::TestDirectory dir_{"apply_cmd"};
  CalibrationResult ring_;
  fs::path result_;
};

TEST_F(ApplyCommands, ProjectWritesTheLibrarysPixelsAndNanOutsideTheDomain) {
  const fs::path points = Write("points.csv",
                                "x,y,z\n# in front of the master, then behind it\n100,-50,2000\n"
                                "-300 200 1500\n\n0;0;-1000\n");
  const auto run = Rigcal({"project", result_.string(), "--camera", "0", points.string()});
  ASSERT_EQ(run.status, 0) << run.err;
  const auto rows = ParseCsv(run.out);
  ASSERT_EQ(rows.size(), 3u) << run.out;
  const double in[] = {100, -50, 2000, -300, 200, 1500};
  double expected[4];
  ASSERT_EQ(ProjectPoints(ring_.cameras[0], PointFrame::kOpenCv, in, 2, expected), 2u);
  for (int k = 0; k < 2; ++k) {
    EXPECT_NEAR(rows[k][0], expected[2 * k], 1e-8);
    EXPECT_NEAR(rows[k][1], expected[2 * k + 1], 1e-8);
  }
  EXPECT_TRUE(std::isnan(rows[2][0]));
  EXPECT_EQ(run.err,
            "rigcal project: warning: 1 of 3 points outside camera 0's kannala-brandt model's "
            "domain (written as nan)\n");
}

TEST_F(ApplyCommands, UnprojectGivesTheRaysThatProjectBackToThePixels) {
  const fs::path pixels = Write("pixels.csv", "col,row\n0,0\n319.5,239.5\n639,479\n");
  const fs::path rays = dir_.path() / "rays.csv";
  const auto run = Rigcal({"unproject", result_.string(), "--camera", "2", pixels.string(),
                           "--frame", "rigcal", "--out", rays.string()});
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_EQ(run.out, "");
  std::ifstream in(rays);
  std::stringstream text;
  text << in.rdbuf();
  const auto rows = ParseCsv(text.str());
  ASSERT_EQ(rows.size(), 3u);
  const ResultCamera& camera = ring_.cameras[2];
  const Rigid3d master_from_cam = CamFromMaster(camera, PointFrame::kRigcal).Inverse();
  const double expected[] = {0, 0, 319.5, 239.5, 639, 479};
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d ray(rows[k][0], rows[k][1], rows[k][2]);
    EXPECT_NEAR(ray.norm(), 1.0, 1e-9);
    const Eigen::Vector3d p = master_from_cam * (1000.0 * ray);
    double back[2];
    ASSERT_EQ(ProjectPoints(camera, PointFrame::kRigcal, p.data(), 1, back), 1u);
    EXPECT_NEAR(back[0], expected[2 * k], 1e-6);
    EXPECT_NEAR(back[1], expected[2 * k + 1], 1e-6);
  }
}

TEST_F(ApplyCommands, BadInputIsOneLineAndWritesNothing) {
  const fs::path out = dir_.path() / "pixels_out.csv";
  const fs::path bad = Write("bad.csv", "x,y,z\n1,2,3\n4,five,6\n");
  auto run =
      Rigcal({"project", result_.string(), "--camera", "0", bad.string(), "--out", out.string()});
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(run.err, "rigcal project: " + bad.string() + ":3: 'five' is not a number\n");
  EXPECT_FALSE(fs::exists(out));
  const fs::path short_row = Write("short.csv", "1,2,3\n4,5\n");
  run = Rigcal({"project", result_.string(), "--camera", "0", short_row.string()});
  EXPECT_EQ(run.err, "rigcal project: " + short_row.string() + ":2: 2 numbers, expected 3\n");
  run = Rigcal({"project", result_.string(), "--camera", "9", bad.string()});
  EXPECT_EQ(run.status, 2);
  EXPECT_EQ(run.err, "rigcal project: " + result_.string() +
                         ": no camera 9 (the result has cameras 0, 1, 2, 3)\n");
  run = Rigcal({"project", bad.string(), "--camera", "0", bad.string()});
  EXPECT_EQ(run.status, 1);
  EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
  run = Rigcal(
      {"project", result_.string(), "--camera", "0", bad.string(), "--out", result_.string()});
  EXPECT_EQ(run.status, 2) << run.err;
}

TEST_F(ApplyCommands, UndistortWritesEachImageUnderANameOfItsOwnAndThePinhole) {
  const cv::Mat grey(480, 640, CV_8UC1, cv::Scalar(200));
  for (const std::string epoch : {"e0001", "e0002"}) {
    fs::create_directories(dir_.path() / epoch);
    ASSERT_TRUE(cv::imwrite((dir_.path() / epoch / "cam1.png").string(), grey));
  }
  const fs::path und = dir_.path() / "und";
  const auto run =
      Rigcal({"undistort", result_.string(), "--camera", "1",
              (dir_.path() / "e0001/cam1.png").string(), (dir_.path() / "e0002/cam1.png").string(),
              "--out", und.string(), "--fov", "100", "--size", "800x600"});
  ASSERT_EQ(run.status, 0) << run.err;
  EXPECT_NE(run.out.find("undistorted 2 image(s) of camera 1 (kannala-brandt) to a 800x600 "
                         "pinhole, f 335.6"),
            std::string::npos)
      << run.out;
  const cv::Mat out = cv::imread((und / "e0002_cam1.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(out.size(), cv::Size(800, 600));
  EXPECT_EQ(out.at<uint8_t>(300, 400), 200);
  EXPECT_TRUE(fs::exists(und / "e0001_cam1.png"));
  EXPECT_TRUE(fs::exists(und / "pinhole.json"));

  // An image of another size, and a damaged one: one line, nothing written.
  const fs::path small = dir_.path() / "small.png";
  ASSERT_TRUE(cv::imwrite(small.string(), cv::Mat(100, 100, CV_8UC1, cv::Scalar(1))));
  const fs::path other = dir_.path() / "other";
  auto refused = Rigcal(
      {"undistort", result_.string(), "--camera", "1", small.string(), "--out", other.string()});
  EXPECT_EQ(refused.status, 1);
  EXPECT_EQ(refused.err, "rigcal undistort: " + small.string() +
                             ": 100x100, but camera 1 was calibrated at 640x480\n");
  EXPECT_FALSE(fs::exists(other / "small.png"));
  const fs::path broken = Write("broken.png", "\x89PNG\r\n\x1a\nnot really");
  refused = Rigcal(
      {"undistort", result_.string(), "--camera", "1", broken.string(), "--out", other.string()});
  EXPECT_EQ(refused.status, 1);
  EXPECT_EQ(std::count(refused.err.begin(), refused.err.end(), '\n'), 1) << refused.err;
  EXPECT_FALSE(fs::exists(other / "broken.png"));
  refused = Rigcal({"undistort", result_.string(), "--camera", "1", small.string(), "--out",
                    other.string(), "--fov", "200"});
  EXPECT_EQ(refused.status, 2);
  EXPECT_EQ(refused.err, "rigcal undistort: --fov 200 is not between 0 and 180 degrees\n");
}

}  // namespace
}  // namespace rigcal
