// SPDX-License-Identifier: Apache-2.0
// The embedded default with fewer epochs: rigcald on the virtual rig takes an
// epoch at every pose by its still trigger, decodes on the device and
// calibrates on board.

#include "engine/demo/demo.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <sstream>

#include "calib/epoch/epoch.h"
#include "calib/result/result.h"

namespace rigcal::engine {
namespace {

TEST(Demo, RigcaldEndToEndOnTheVirtualRig) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("rigcal_demo_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  DemoOptions options;
  options.dir = dir;
  options.rig = engine::ScaledVirtualRig(4, 1920, 1080, 4, 3);
  options.rig.clock = capture::MockV4l2Io::Clock::kVirtual;
  options.still_s = 0.2;
  options.timeout_s = 1200.0;  // a deadlock guard: the sanitized build on a loaded machine is slow
  std::ostringstream out;
  const auto report = RunDemo(options, out);
  ASSERT_TRUE(report.ok()) << report.error() << "\n" << out.str();
  EXPECT_EQ(report->epochs, 4);
  EXPECT_NE(out.str().find("epoch e0003 [ 4/4]"), std::string::npos) << out.str();

  const auto session = ReadSession(report->session);
  ASSERT_TRUE(session.ok()) << session.error();
  EXPECT_EQ(session->epochs.size(), 4u);

  const auto result = ReadCalibrationResult(report->result);
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_EQ(result->method, "rig");
  EXPECT_EQ(result->cameras.size(), 4u);
  EXPECT_LT(report->sigma0_px, 0.3);
  EXPECT_FALSE(report->summary.empty());
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace rigcal::engine
