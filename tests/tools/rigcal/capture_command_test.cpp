// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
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

TEST(CamerasCommand, NoCamerasSaysWhyAndPointsToTheMockCameras) {
  const auto empty = std::filesystem::temp_directory_path() / "rigcal_no_cameras";
  std::filesystem::create_directories(empty);
  const CliRun r = Rigcal({"cameras", "--dev-root", empty.string(), "--sys-root", empty.string()});
  EXPECT_EQ(r.status, kExitFailed);
  EXPECT_EQ(r.err.rfind("rigcal: no V4L2 video capture camera found under " + empty.string(), 0),
            0u)
      << r.err;
  EXPECT_NE(r.err.find("/video* device node: is a webcam plugged in"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("'rigcal cameras --mock 4'"), std::string::npos) << r.err;

  // Nodes that are there but no capture devices are named.
  const auto nodes = std::filesystem::temp_directory_path() / "rigcal_no_capture_nodes";
  std::filesystem::create_directories(nodes);
  std::ofstream(nodes / "video0") << "";
  const CliRun n = Rigcal({"cameras", "--dev-root", nodes.string(), "--sys-root", empty.string()});
  EXPECT_EQ(n.status, kExitFailed);
  EXPECT_NE(n.err.find((nodes / "video0").string() + " open but none offers video capture"),
            std::string::npos)
      << n.err;
  // grab says the same.
  const CliRun g = Rigcal({"grab", "--dev-root", empty.string(), "--sys-root", empty.string()});
  EXPECT_EQ(g.status, kExitFailed);
  EXPECT_NE(g.err.find("--mock 4"), std::string::npos) << g.err;
  std::filesystem::remove_all(nodes);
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
