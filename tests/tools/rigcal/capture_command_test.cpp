#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

#include "tests/tools/rigcal/run_rigcal.h"

namespace rigcal::cli {
namespace {

TEST(GrabCommand, GrabsEpochsFromMockCamerasAndReportsEachCamera) {
  const CliRun r = Rigcal({"grab", "--mock", "4", "--epochs", "5", "--size", "640x480", "--decode",
                           "--log-level", "warn"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("grabbed 5 epochs from 4 cameras"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("0 with a camera missing"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("camera mock-usb-0:4:1.0-video-index0:"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("decode failures 0"), std::string::npos) << r.out;
}

TEST(GrabCommand, AnUnofferedFormatFailsWithOneLinePerCamera) {
  const CliRun r = Rigcal({"grab", "--mock", "2", "--size", "999x999", "--log-level", "off"});
  EXPECT_EQ(r.status, kExitFailed);
  EXPECT_NE(r.err.find("does not offer 999x999 MJPG"), std::string::npos) << r.err;
}

TEST(CamerasCommand, NoCamerasIsOneClearLine) {
  const auto empty = std::filesystem::temp_directory_path() / "rigcal_no_cameras";
  std::filesystem::create_directories(empty);
  const CliRun r = Rigcal({"cameras", "--dev-root", empty.string(), "--sys-root", empty.string()});
  EXPECT_EQ(r.status, kExitFailed);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find("no V4L2 video capture camera found"), std::string::npos) << r.err;
}

TEST(CamerasCommand, SetsControlsByNameAndReadsThemBack) {
  const CliRun r = Rigcal({"cameras", "--mock", "1", "--set", "gain=300", "--set",
                           "Power Line Frequency=2", "--controls"});
  ASSERT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("set Gain = 255 (asked 300)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Power Line Frequency = 2"), std::string::npos) << r.out;
  const CliRun bad = Rigcal({"cameras", "--mock", "1", "--set", "zoom=3"});
  EXPECT_EQ(bad.status, kExitFailed);
  EXPECT_NE(bad.err.find("no control 'zoom'"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace rigcal::cli
