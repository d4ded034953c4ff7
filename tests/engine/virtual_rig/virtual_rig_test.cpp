// SPDX-License-Identifier: Apache-2.0
#include "engine/virtual_rig/virtual_rig.h"

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "capture/luma.h"
#include "tests/engine/virtual_rig/virtual_rig_test.h"

namespace rigcal::engine {
namespace {

double MeanAbsDiff(const capture::LumaImage& a, const cv::Mat& b) {
  double sum = 0.0;
  for (int y = 0; y < b.rows; ++y) {
    for (int x = 0; x < b.cols; ++x) {
      sum += std::abs(static_cast<double>(a.at(uint32_t(x), uint32_t(y))) -
                      static_cast<double>(b.at<uint8_t>(y, x)));
    }
  }
  return sum / static_cast<double>(b.total());
}

TEST(VirtualRig, ServesEachCamerasRenderOfTheCurrentPoseAsMjpeg) {
  auto rig = MakeVirtualRig(testing::SmallVirtualRig());
  ASSERT_TRUE(rig.ok()) << rig.error();
  ASSERT_TRUE(rig->generator->WaitUntilReady().ok());
  ASSERT_EQ(rig->cameras.size(), 3u);
  EXPECT_NE(rig->field.FindByInternal(0), nullptr);

  auto grabber = MakeVirtualGrabber(*rig);
  ASSERT_TRUE(grabber->Start().ok());
  capture::GrabbedEpoch epoch;
  ASSERT_EQ(grabber->GrabEpoch(&epoch, 2'000'000'000), 0);
  ASSERT_EQ(epoch.frames.size(), 3u);

  capture::LumaDecoder decoder;
  std::vector<capture::LumaImage> luma(3);
  for (const capture::EpochFrame& frame : epoch.frames) {
    ASSERT_EQ(frame.format.pixel_format, capture::MakeFourCc('M', 'J', 'P', 'G'));
    ASSERT_TRUE(
        decoder.Decode(frame.format, frame.data, &luma[static_cast<size_t>(frame.camera)]).ok());
    // What the camera sends is the render of its pose, up to JPEG loss.
    const size_t c = static_cast<size_t>(frame.camera);
    auto truth = RenderImage(rig->scene->field, rig->scene->rig.cameras[c],
                             rig->scene->WorldFromCam(0, 0, c), testing::SmallVirtualRig().render,
                             rig->scene->options.seed * 1'000'003ull + c);
    ASSERT_TRUE(truth.ok());
    EXPECT_LT(MeanAbsDiff(luma[c], *truth), 2.0) << "camera " << c;
  }
  // Cameras look different ways.
  EXPECT_NE(luma[0].pixels, luma[1].pixels);
  // Frames of one epoch are within half a period of each other.
  EXPECT_LE(epoch.spread_ns, 1'000'000'000 / 30);
}

TEST(VirtualRig, MovingOnChangesWhatTheCamerasSee) {
  auto rig = MakeVirtualRig(testing::SmallVirtualRig());
  ASSERT_TRUE(rig.ok()) << rig.error();
  ASSERT_TRUE(rig->generator->WaitUntilReady().ok());
  auto grabber = MakeVirtualGrabber(*rig);
  ASSERT_TRUE(grabber->Start().ok());
  capture::GrabbedEpoch before, after;
  ASSERT_EQ(grabber->GrabEpoch(&before, 2'000'000'000), 0);
  EXPECT_TRUE(rig->generator->MoveToNextPose());
  ASSERT_TRUE(rig->generator->WaitUntilReady().ok());
  ASSERT_EQ(grabber->GrabEpoch(&after, 2'000'000'000), 0);
  ASSERT_EQ(after.frames.size(), before.frames.size());
  EXPECT_NE(after.frames[0].data, before.frames[0].data);
  EXPECT_FALSE(rig->generator->MoveToNextPose());  // two poses only
  EXPECT_EQ(rig->generator->pose_index(), 1u);
}

TEST(VirtualRig, BadOptionsAreRefusedWithAReason) {
  VirtualRigOptions options = testing::SmallVirtualRig();
  options.jpeg_quality = 0;
  auto rig = MakeVirtualRig(options);
  ASSERT_FALSE(rig.ok());
  EXPECT_NE(rig.error().find("jpeg_quality"), std::string::npos) << rig.error();
}

}  // namespace
}  // namespace rigcal::engine
