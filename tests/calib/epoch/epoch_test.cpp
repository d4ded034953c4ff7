// SPDX-License-Identifier: Apache-2.0
#include "calib/epoch/epoch.h"
#include "tests/testing/test_directory.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

namespace rigcal {
namespace {

namespace fs = std::filesystem;

class EpochTest : public ::testing::Test {
 protected:
  testing::TestDirectory tmp_{"epoch"};
  const fs::path dir_ = tmp_.path();

  static void Write(const fs::path& path, const std::string& text) {
    fs::create_directories(path.parent_path());
    std::ofstream(path, std::ios::binary) << text;
  }

  static EpochImageData Png(int index, int width, int height, int value) {
    const cv::Mat image(height, width, CV_8U, cv::Scalar(value));
    EpochImageData data;
    data.index = index;
    data.extension = "png";
    cv::imencode(".png", image, data.bytes);
    data.width = width;
    data.height = height;
    data.pixel_size_mm = 0.0025;
    data.timestamp_ns = 1000 + index;
    return data;
  }
};

TEST(CameraIndexFromFileName, AcceptsTheThreeFormatsOnly) {
  EXPECT_EQ(CameraIndexFromFileName("cam0.jpg"), 0);
  EXPECT_EQ(CameraIndexFromFileName("cam12.png"), 12);
  EXPECT_EQ(CameraIndexFromFileName("cam3.pgm"), 3);
  EXPECT_EQ(CameraIndexFromFileName("cam3.jpeg"), std::nullopt);
  EXPECT_EQ(CameraIndexFromFileName("cam03.png"), std::nullopt);
  EXPECT_EQ(CameraIndexFromFileName("cam.png"), std::nullopt);
  EXPECT_EQ(CameraIndexFromFileName("camx.png"), std::nullopt);
  EXPECT_EQ(CameraIndexFromFileName("epoch.json"), std::nullopt);
}

TEST_F(EpochTest, WrittenEpochReadsBackWithItsMetadata) {
  ASSERT_TRUE(WriteEpoch(dir_ / "s1", "e0001", {Png(0, 32, 24, 10), Png(2, 32, 24, 200)}).ok());
  ASSERT_TRUE(WriteEpoch(dir_ / "s1", "e0000", {Png(1, 16, 8, 90)}).ok());
  const auto session = ReadSession(dir_ / "s1");
  ASSERT_TRUE(session.ok()) << session.error();
  ASSERT_EQ(session->epochs.size(), 2u);
  EXPECT_EQ(session->epochs[0].id, "e0000");
  const Epoch& e = session->epochs[1];
  EXPECT_TRUE(e.has_metadata);
  ASSERT_EQ(e.images.size(), 2u);
  EXPECT_EQ(e.images[1].index, 2);
  EXPECT_EQ(e.images[1].width, 32);
  EXPECT_EQ(e.images[1].pixel_size_mm, 0.0025);
  EXPECT_EQ(e.images[1].timestamp_ns, 1002);
  EXPECT_EQ(e.FindCamera(1), nullptr);
  const auto image = LoadEpochImage(*e.FindCamera(2));
  ASSERT_TRUE(image.ok()) << image.error();
  EXPECT_EQ(image->cols, 32);
  EXPECT_EQ(image->at<uint8_t>(5, 5), 200);
  // No temporary directory is left behind.
  size_t entries = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir_ / "s1")) ++entries;
  EXPECT_EQ(entries, 2u);
}

TEST_F(EpochTest, WritingAnExistingEpochFailsAndKeepsIt) {
  ASSERT_TRUE(WriteEpoch(dir_, "e0", {Png(0, 8, 8, 1)}).ok());
  const Status again = WriteEpoch(dir_, "e0", {Png(0, 8, 8, 2)});
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.error().find("exists"), std::string::npos);
  const auto epoch = ReadEpoch(dir_ / "e0");
  ASSERT_TRUE(epoch.ok());
  EXPECT_EQ(LoadEpochImage(epoch->images[0])->at<uint8_t>(0, 0), 1);
}

TEST_F(EpochTest, ImagesOnlyEpochIsAccepted) {
  const cv::Mat image(6, 10, CV_8U, cv::Scalar(7));
  fs::create_directories(dir_ / "e5");
  cv::imwrite((dir_ / "e5" / "cam4.pgm").string(), image);
  cv::imwrite((dir_ / "e5" / "cam1.jpg").string(), image);
  Write(dir_ / "e5" / "notes.txt", "ignored");
  const auto epoch = ReadEpoch(dir_ / "e5");
  ASSERT_TRUE(epoch.ok()) << epoch.error();
  EXPECT_FALSE(epoch->has_metadata);
  ASSERT_EQ(epoch->images.size(), 2u);
  EXPECT_EQ(epoch->images[0].index, 1);
  EXPECT_EQ(epoch->images[1].index, 4);
  EXPECT_FALSE(epoch->images[0].pixel_size_mm.has_value());
  EXPECT_EQ(LoadEpochImage(epoch->images[1])->rows, 6);
}

TEST_F(EpochTest, HiddenDirectoriesAreEpochsInProgress) {
  ASSERT_TRUE(WriteEpoch(dir_, "e1", {Png(0, 8, 8, 1)}).ok());
  fs::create_directories(dir_ / ".e2.tmp.1f");
  Write(dir_ / ".e2.tmp.1f" / "cam0.png", "half");
  const auto session = ReadSession(dir_);
  ASSERT_TRUE(session.ok());
  EXPECT_EQ(session->epochs.size(), 1u);
}

TEST_F(EpochTest, MalformedMetadataIsOneLineNamingFileAndKey) {
  struct Case {
    std::string json;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {"{", "not valid JSON"},
      {R"({"cameras": []})", "key 'format': missing"},
      {R"({"format": "rigcal.epoch/2", "cameras": []})", "key 'format': must be"},
      {R"({"format": "rigcal.epoch/1"})", "key 'cameras': missing"},
      {R"({"format": "rigcal.epoch/1", "cameras": {}})", "key 'cameras': must be an array"},
      {R"({"format": "rigcal.epoch/1", "cameras": [{"image": "cam0.png"}]})",
       "key 'cameras[0].index'"},
      {R"({"format": "rigcal.epoch/1", "cameras": [{"index": 0, "image": "cam1.png"}]})",
       "key 'cameras[0].image': 'cam1.png' is not cam0"},
      {R"({"format": "rigcal.epoch/1", "cameras": [{"index": 3, "image": "cam3.png"}]})",
       "key 'cameras[0].image': 'cam3.png' is not in the epoch"},
      {R"({"format": "rigcal.epoch/1", "cameras": [{"index": 0, "image": "cam0.png", "width": -4}]})",
       "key 'cameras[0].width'"},
      {R"({"format": "rigcal.epoch/1", "cameras": [{"index": 0, "image": "cam0.png", "pixel_size_mm": "small"}]})",
       "key 'cameras[0].pixel_size_mm'"},
      {R"({"format": "rigcal.epoch/1", "cameras": [{"index": 0, "image": "cam0.png"}, {"index": 0, "image": "cam0.png"}]})",
       "key 'cameras[1].index': camera 0 is listed twice"},
  };
  const cv::Mat image(4, 4, CV_8U, cv::Scalar(0));
  fs::create_directories(dir_ / "e0");
  cv::imwrite((dir_ / "e0" / "cam0.png").string(), image);
  for (const Case& c : cases) {
    Write(dir_ / "e0" / "epoch.json", c.json);
    const auto epoch = ReadEpoch(dir_ / "e0");
    ASSERT_FALSE(epoch.ok()) << c.json;
    EXPECT_NE(epoch.error().find((dir_ / "e0" / "epoch.json").string()), std::string::npos)
        << epoch.error();
    EXPECT_NE(epoch.error().find(c.expected), std::string::npos) << epoch.error();
    EXPECT_EQ(epoch.error().find('\n'), std::string::npos);
    // The session reader reports the same line.
    EXPECT_EQ(ReadSession(dir_).error(), epoch.error());
  }
}

TEST_F(EpochTest, ASessionCanSkipADamagedEpochWithItsMessage) {
  ASSERT_TRUE(WriteEpoch(dir_, "e1", {Png(0, 8, 8, 1)}).ok());
  ASSERT_TRUE(WriteEpoch(dir_, "e2", {Png(0, 8, 8, 2)}).ok());
  ASSERT_TRUE(WriteEpoch(dir_, "e3", {Png(0, 8, 8, 3)}).ok());
  Write(dir_ / "e2" / "epoch.json", R"({"format": "rigcal.epoch/1", "cameras": [{"ind)");
  // Strict: the damaged epoch fails the session, naming its file.
  const auto strict = ReadSession(dir_);
  ASSERT_FALSE(strict.ok());
  EXPECT_NE(strict.error().find((dir_ / "e2" / "epoch.json").string()), std::string::npos);
  // Skipping: the others are read, the damaged one is said.
  std::vector<std::string> skipped;
  const auto session = ReadSession(dir_, &skipped);
  ASSERT_TRUE(session.ok()) << session.error();
  ASSERT_EQ(session->epochs.size(), 2u);
  EXPECT_EQ(session->epochs[0].id, "e1");
  EXPECT_EQ(session->epochs[1].id, "e3");
  ASSERT_EQ(skipped.size(), 1u);
  EXPECT_NE(skipped[0].find("e2"), std::string::npos) << skipped[0];
  EXPECT_NE(skipped[0].find("not valid JSON"), std::string::npos) << skipped[0];
}

TEST_F(EpochTest, ANumberOutOfRangeSkipsThatEpochOnly) {
  ASSERT_TRUE(WriteEpoch(dir_, "e1", {Png(0, 8, 8, 1)}).ok());
  ASSERT_TRUE(WriteEpoch(dir_, "e2", {Png(0, 8, 8, 2)}).ok());
  Write(dir_ / "e2" / "epoch.json",
        R"({"format": "rigcal.epoch/1", "cameras": [{"index": 0, "image": "cam0.png",)"
        R"( "timestamp_ns": 1e400}]})");
  std::vector<std::string> skipped;
  const auto session = ReadSession(dir_, &skipped);
  ASSERT_TRUE(session.ok()) << session.error();
  ASSERT_EQ(session->epochs.size(), 1u);
  EXPECT_EQ(session->epochs[0].id, "e1");
  ASSERT_EQ(skipped.size(), 1u);
  EXPECT_EQ(skipped[0],
            (dir_ / "e2" / "epoch.json").string() + ": not valid JSON: a number is out of range");
}

TEST_F(EpochTest, TwoImagesForOneCameraAreRejected) {
  const cv::Mat image(4, 4, CV_8U, cv::Scalar(0));
  fs::create_directories(dir_ / "e0");
  cv::imwrite((dir_ / "e0" / "cam2.png").string(), image);
  cv::imwrite((dir_ / "e0" / "cam2.pgm").string(), image);
  const auto epoch = ReadEpoch(dir_ / "e0");
  ASSERT_FALSE(epoch.ok());
  EXPECT_NE(epoch.error().find("two images for camera 2"), std::string::npos);
}

TEST_F(EpochTest, CorruptImageAndWrongSizeAreReported) {
  fs::create_directories(dir_ / "e0");
  Write(dir_ / "e0" / "cam0.jpg", "\xff\xd8\xff garbage");
  const auto epoch = ReadEpoch(dir_ / "e0");
  ASSERT_TRUE(epoch.ok());
  const auto image = LoadEpochImage(epoch->images[0]);
  ASSERT_FALSE(image.ok());
  EXPECT_NE(image.error().find("cam0.jpg: cannot decode"), std::string::npos) << image.error();

  ASSERT_TRUE(WriteEpoch(dir_, "e1", {Png(0, 8, 8, 1)}).ok());
  auto e1 = ReadEpoch(dir_ / "e1");
  ASSERT_TRUE(e1.ok());
  e1->images[0].width = 9;
  const auto wrong = LoadEpochImage(e1->images[0]);
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.error().find("image is 8x8, epoch.json says 9x8"), std::string::npos);
}

TEST_F(EpochTest, MissingOrEmptySessionIsAnError) {
  EXPECT_NE(ReadSession(dir_ / "nope").error().find("not a session directory"), std::string::npos);
  EXPECT_NE(ReadSession(dir_).error().find("no epoch directories"), std::string::npos);
}

}  // namespace
}  // namespace rigcal
