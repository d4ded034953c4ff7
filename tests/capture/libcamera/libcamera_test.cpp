// SPDX-License-Identifier: Apache-2.0
// The libcamera backend where no camera is attached (CI, this machine): it
// must say so in one line, not crash or hang.
#include "capture/libcamera/libcamera_backend.h"

#include <gtest/gtest.h>

namespace rigcal::capture {
namespace {

TEST(LibcameraBackend, NoCameraIsReportedCleanly) {
  const auto cameras = ListLibcameraCameras();
  ASSERT_TRUE(cameras.ok()) << cameras.error();
  if (!cameras->empty()) GTEST_SKIP() << "a camera is attached; this test wants none";
  CameraConfig config;
  config.id = "/base/usb@0/camera";
  LibcameraGrabber grabber({config});
  const Status s = grabber.Start();
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error(), "libcamera: no camera found");
  GrabbedEpoch epoch;
  EXPECT_EQ(grabber.GrabEpoch(&epoch, 1'000'000), -ENODEV);
  grabber.Stop();
}

TEST(LibcameraBackend, BadOptionsAreRefusedBeforeLibcameraStarts) {
  GrabberOptions options;
  options.poll_timeout_ms = -1;
  LibcameraGrabber grabber({CameraConfig{}}, options);
  const Status s = grabber.Start();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("poll timeout"), std::string::npos);
}

}  // namespace
}  // namespace rigcal::capture
