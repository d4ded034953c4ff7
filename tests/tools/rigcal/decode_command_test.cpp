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
  EXPECT_EQ(Decode({P("cam0.png")}).code, kExitUsage);
  EXPECT_EQ(Decode({"--help"}).code, kExitOk);
}

}  // namespace
}  // namespace rigcal::cli
