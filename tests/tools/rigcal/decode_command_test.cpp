// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <unistd.h>
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "calib/decode/detections.h"
#include "tests/calib/decode/synthetic.h"
#include "tools/rigcal/command.h"

namespace rigcal::cli {
namespace {

struct CommandRun {
  int code;
  std::string out, err;
};

CommandRun Decode(const std::vector<std::string>& args) {
  std::ostringstream out, err;
  std::vector<std::string> full = {"decode"};
  full.insert(full.end(), args.begin(), args.end());
  const int code = RunRigcal(full, Io{out, err});
  return {code, out.str(), err.str()};
}

class DecodeCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("rigcal_decode_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    testing::PlaneScene s;
    const Field field = testing::GridField(&s, 4, 3, {{1, 1, 9}});
    s.image_from_plane << 3.0, 0, 100, 0, 3.0, 100, 0, 0, 1;
    ASSERT_TRUE(WriteFieldFile(dir_ / "field.csv", field).ok());
    ASSERT_TRUE(cv::imwrite((dir_ / "cam0.png").string(), testing::Render(s)));
    // The same markers 16 px across: seen, too small to read.
    s.image_from_plane << 0.8, 0, 200, 0, 0.8, 200, 0, 0, 1;
    ASSERT_TRUE(cv::imwrite((dir_ / "far.png").string(), testing::Render(s)));
    std::ofstream(dir_ / "broken.jpg") << "\xff\xd8\xff\xe0 not really a jpeg";
    cv::imwrite((dir_ / "deep.png").string(), cv::Mat(100, 100, CV_16U, cv::Scalar(4000)));
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string P(const char* name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

TEST_F(DecodeCommand, PrintsDetectionsAndWritesOverlays) {
  const CommandRun r =
      Decode({"--field", P("field.csv"), "--overlay", P("overlay"), P("cam0.png")});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  const auto d = ParseDetections(r.out, "stdout");
  ASSERT_TRUE(d.ok()) << d.error();
  ASSERT_EQ(d->images.size(), 1u);
  EXPECT_EQ(d->images[0].markers.size(), 12u);
  EXPECT_EQ(d->images[0].width, 640);
  EXPECT_TRUE(std::filesystem::exists(dir_ / "overlay" / "cam0.overlay.png"));
  EXPECT_TRUE(d->images[0].too_small.empty());
  EXPECT_EQ(r.err.find("too small"), std::string::npos) << r.err;
}

TEST_F(DecodeCommand, WarnsWhenMarkersAreSeenButTooSmallToRead) {
  const CommandRun r = Decode({"--field", P("field.csv"), P("far.png")});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  const auto d = ParseDetections(r.out, "stdout");
  ASSERT_TRUE(d.ok()) << d.error();
  ASSERT_EQ(d->images.size(), 1u);
  EXPECT_TRUE(d->images[0].markers.empty());
  EXPECT_GE(d->images[0].too_small.size(), 10u);
  EXPECT_NE(r.err.find("warning: " + P("far.png") + ": "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("seen but too small to read"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST_F(DecodeCommand, BadInputFailsWithOneLine) {
  for (const char* image : {"broken.jpg", "missing.png", "deep.png"}) {
    const CommandRun r = Decode({"--field", P("field.csv"), P(image)});
    EXPECT_EQ(r.code, kExitFailed) << image;
    EXPECT_NE(r.err.find(image), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  EXPECT_EQ(Decode({"--field", P("nofield.csv"), P("cam0.png")}).code, kExitFailed);
  EXPECT_EQ(Decode({"--field", P("field.csv")}).code, kExitUsage);
  EXPECT_EQ(Decode({"--help"}).code, kExitOk);
}

// Images of the same name in different epochs get overlays of their own,
// under their paths; each overlay carries its legend.
TEST_F(DecodeCommand, OverlaysMirrorTheImagePathsAndCarryALegend) {
  for (const char* epoch : {"s1/e0001", "s1/e0002", "s2/e0002"}) {
    std::filesystem::create_directories(dir_ / epoch);
    std::filesystem::copy_file(dir_ / "cam0.png", dir_ / epoch / "cam0.png");
  }
  const CommandRun r =
      Decode({"--field", P("field.csv"), "--overlay", P("ov"), P("s1/e0001/cam0.png"),
              P("s1/e0002/cam0.png"), P("s2/e0002/cam0.png")});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  for (const char* overlay :
       {"s1/e0001/cam0.overlay.png", "s1/e0002/cam0.overlay.png", "s2/e0002/cam0.overlay.png"}) {
    EXPECT_TRUE(std::filesystem::exists(dir_ / "ov" / overlay)) << overlay;
  }
  const cv::Mat overlay = cv::imread((dir_ / "ov" / "s2/e0002/cam0.overlay.png").string());
  ASSERT_FALSE(overlay.empty());
  // The legend's colour swatches: labelled green, unlabelled orange, rejected
  // red, too small to read magenta (the field page's).
  EXPECT_EQ(overlay.at<cv::Vec3b>(15, 10), cv::Vec3b(0, 200, 0));
  EXPECT_EQ(overlay.at<cv::Vec3b>(33, 10), cv::Vec3b(0, 200, 255));
  EXPECT_EQ(overlay.at<cv::Vec3b>(51, 10), cv::Vec3b(0, 0, 255));
  EXPECT_EQ(overlay.at<cv::Vec3b>(69, 10), cv::Vec3b(224, 64, 224));
}

TEST_F(DecodeCommand, ADirectoryStandsForItsImagesSorted) {
  for (const char* epoch : {"s1/e0002", "s1/e0001"}) {
    std::filesystem::create_directories(dir_ / epoch);
    std::filesystem::copy_file(dir_ / "cam0.png", dir_ / epoch / "cam1.png");
    std::filesystem::copy_file(dir_ / "cam0.png", dir_ / epoch / "cam0.png");
    std::ofstream(dir_ / epoch / "epoch.json") << "{}";
  }
  const CommandRun r = Decode({"--field", P("field.csv"), P("s1")});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  const auto d = ParseDetections(r.out, "stdout");
  ASSERT_TRUE(d.ok()) << d.error();
  std::vector<std::string> names;
  for (const ImageDetections& image : d->images) {
    names.push_back(std::filesystem::path(image.image).lexically_relative(dir_).string());
    EXPECT_EQ(image.markers.size(), 12u);
  }
  EXPECT_EQ(names, (std::vector<std::string>{"s1/e0001/cam0.png", "s1/e0001/cam1.png",
                                             "s1/e0002/cam0.png", "s1/e0002/cam1.png"}));
  std::filesystem::create_directories(dir_ / "empty");
  const CommandRun empty = Decode({"--field", P("field.csv"), P("empty")});
  EXPECT_EQ(empty.code, kExitFailed);
  EXPECT_NE(empty.err.find("empty: a directory with no .jpg, .png or .pgm image"),
            std::string::npos)
      << empty.err;
  EXPECT_EQ(std::count(empty.err.begin(), empty.err.end(), '\n'), 1);
}

// Before the field is surveyed: markers found, internal codes read, nothing labelled.
TEST_F(DecodeCommand, WithoutAFieldFindsMarkersAndReadsInternalCodesOnly) {
  const CommandRun r = Decode({"--overlay", P("ov"), P("cam0.png")});
  ASSERT_EQ(r.code, kExitOk) << r.err;
  const auto d = ParseDetections(r.out, "stdout");
  ASSERT_TRUE(d.ok()) << d.error();
  ASSERT_EQ(d->images.size(), 1u);
  const ImageDetections& image = d->images[0];
  EXPECT_TRUE(image.markers.empty());
  EXPECT_TRUE(image.rejected.empty());
  ASSERT_EQ(image.unlabelled.size(), 12u);
  int coded = 0;
  for (const MarkerDetection& m : image.unlabelled) {
    EXPECT_FALSE(m.code);
    if (m.kind == MarkerKind::kCoded) {
      ++coded;
      EXPECT_EQ(m.internal, 9);
    }
  }
  EXPECT_EQ(coded, 1);
  EXPECT_TRUE(std::filesystem::exists(dir_ / "ov" / "cam0.overlay.png"));
}

}  // namespace
}  // namespace rigcal::cli
