// SPDX-License-Identifier: Apache-2.0
// V4l2Device against the mock kernel: the configuration calls read back what
// the driver chose, and streaming follows vb2's rules.
#include "capture/v4l2_device.h"

#include <gtest/gtest.h>

#include "capture/luma.h"
#include "capture/mock/mock_v4l2.h"

namespace rigcal::capture {
namespace {

constexpr FourCc kMjpg = MakeFourCc('M', 'J', 'P', 'G');
constexpr FourCc kGrey = MakeFourCc('G', 'R', 'E', 'Y');
constexpr FourCc kYuyv = MakeFourCc('Y', 'U', 'Y', 'V');

class V4l2DeviceTest : public ::testing::Test {
 protected:
  MockV4l2Io io_{std::make_shared<TestPatternGenerator>()};
  int camera_ = io_.AddCamera("/dev/video0");
};

TEST_F(V4l2DeviceTest, OpensAndQueriesCapabilities) {
  V4l2Device device(io_);
  ASSERT_EQ(device.Open("/dev/video0"), 0);
  EXPECT_EQ(device.capabilities().driver, "rigcal-mock");
  EXPECT_EQ(device.capabilities().bus_info, "usb-0000:00:14.0-1");
  EXPECT_TRUE(device.capabilities().IsVideoCapture());
  EXPECT_EQ(device.Open("/dev/video9"), -ENOENT);
  EXPECT_FALSE(device.is_open());
}

TEST_F(V4l2DeviceTest, EnumeratesFormatsSizesAndIntervals) {
  V4l2Device device(io_);
  ASSERT_EQ(device.Open("/dev/video0"), 0);
  std::vector<FormatDescription> formats;
  ASSERT_EQ(device.EnumerateFormats(&formats), 0);
  ASSERT_EQ(formats.size(), 3u);
  EXPECT_EQ(formats[0].pixel_format, kMjpg);
  EXPECT_TRUE(formats[0].compressed);
  EXPECT_FALSE(formats[1].compressed);
  std::vector<FrameSize> sizes;
  ASSERT_EQ(device.EnumerateFrameSizes(kMjpg, &sizes), 0);
  ASSERT_EQ(sizes.size(), 3u);
  EXPECT_EQ(sizes[2], (FrameSize{1920, 1080}));
  std::vector<Fraction> intervals;
  ASSERT_EQ(device.EnumerateFrameIntervals(kMjpg, sizes[2], &intervals), 0);
  ASSERT_EQ(intervals.size(), 3u);
  EXPECT_EQ(intervals[0], (Fraction{1, 30}));
  // A size the camera does not have has no intervals.
  ASSERT_EQ(device.EnumerateFrameIntervals(kMjpg, {123, 45}, &intervals), 0);
  EXPECT_TRUE(intervals.empty());
}

TEST_F(V4l2DeviceTest, SetFormatAndIntervalReadBackTheDriversChoice) {
  V4l2Device device(io_);
  ASSERT_EQ(device.Open("/dev/video0"), 0);
  Format f{kYuyv, 1900, 1000};
  ASSERT_EQ(device.SetFormat(&f), 0);
  EXPECT_EQ(f.pixel_format, kYuyv);
  EXPECT_EQ(f.width, 1920u);
  EXPECT_EQ(f.height, 1080u);
  EXPECT_EQ(f.bytes_per_line, 3840u);
  Format unknown{MakeFourCc('H', '2', '6', '4'), 640, 480};
  ASSERT_EQ(device.SetFormat(&unknown), 0);
  EXPECT_EQ(unknown.pixel_format, kMjpg);  // the driver's default, not an error
  Fraction interval{1, 14};
  ASSERT_EQ(device.SetFrameInterval(&interval), 0);
  EXPECT_EQ(interval, (Fraction{1, 15}));
  Fraction read{};
  ASSERT_EQ(device.GetFrameInterval(&read), 0);
  EXPECT_EQ(read, interval);
}

TEST_F(V4l2DeviceTest, ControlsAreClampedAndReadBack) {
  V4l2Device device(io_);
  ASSERT_EQ(device.Open("/dev/video0"), 0);
  ControlInfo exposure;
  ASSERT_EQ(device.QueryControl(V4L2_CID_EXPOSURE_ABSOLUTE, &exposure), 0);
  EXPECT_TRUE(exposure.flags & V4L2_CTRL_FLAG_INACTIVE);  // auto exposure is on
  int32_t mode = V4L2_EXPOSURE_MANUAL;
  ASSERT_EQ(device.SetControl(V4L2_CID_EXPOSURE_AUTO, &mode), 0);
  ASSERT_EQ(device.QueryControl(V4L2_CID_EXPOSURE_ABSOLUTE, &exposure), 0);
  EXPECT_FALSE(exposure.flags & V4L2_CTRL_FLAG_INACTIVE);
  int32_t value = 100000;
  ASSERT_EQ(device.SetControl(V4L2_CID_EXPOSURE_ABSOLUTE, &value), 0);
  EXPECT_EQ(value, 2047);
  int32_t focus = 12;
  ASSERT_EQ(device.SetControl(V4L2_CID_FOCUS_ABSOLUTE, &focus), 0);
  EXPECT_EQ(focus, 10);  // step 5
  int32_t bad_menu = 2;  // a hole in the exposure menu
  EXPECT_EQ(device.SetControl(V4L2_CID_EXPOSURE_AUTO, &bad_menu), -EINVAL);
  int32_t out_of_menu = 7;
  EXPECT_EQ(device.SetControl(V4L2_CID_POWER_LINE_FREQUENCY, &out_of_menu), -ERANGE);
  ControlInfo power;
  ASSERT_EQ(device.QueryControl(V4L2_CID_POWER_LINE_FREQUENCY, &power), 0);
  ASSERT_EQ(power.menu.size(), 3u);
  EXPECT_EQ(power.menu[1].second, "50 Hz");
  ControlInfo none;
  EXPECT_EQ(device.QueryControl(V4L2_CID_ZOOM_ABSOLUTE, &none), -EINVAL);
  std::vector<ControlInfo> all;
  ASSERT_EQ(device.EnumerateControls(&all), 0);
  EXPECT_EQ(all.size(), 10u);
}

TEST_F(V4l2DeviceTest, StreamsWithSequenceNumbersAndMonotonicTimestamps) {
  V4l2Device device(io_);
  ASSERT_EQ(device.Open("/dev/video0"), 0);
  Format f{kGrey, 640, 480};
  ASSERT_EQ(device.SetFormat(&f), 0);
  ASSERT_EQ(device.StartStreaming(4), 0);
  EXPECT_EQ(device.buffer_count(), 4u);
  EXPECT_EQ(io_.mapping_count(), 4);
  Frame frame;
  EXPECT_EQ(device.DequeueFrame(&frame), -EAGAIN);  // no frame is due yet
  int64_t last_ts = 0;
  LumaDecoder decoder;
  LumaImage luma;
  for (uint32_t i = 0; i < 20; ++i) {
    pollfd p{device.fd(), POLLIN, 0};
    ASSERT_EQ(io_.Poll(&p, 1, 1000), 1);
    ASSERT_EQ(device.DequeueFrame(&frame), 0);
    EXPECT_EQ(frame.sequence, i);
    EXPECT_TRUE(frame.monotonic);
    EXPECT_FALSE(frame.error);
    if (i > 0) {
      EXPECT_NEAR(static_cast<double>(frame.timestamp_ns - last_ts), 1e9 / 30, 1e3);
    }
    last_ts = frame.timestamp_ns;
    ASSERT_TRUE(decoder.Decode(f, frame.data, &luma).ok());
    EXPECT_EQ(luma.at(5, 9), TestPatternLuma(0, i, 5, 9));
    EXPECT_EQ(device.RequeueFrame(frame.index), 0);
  }
  device.StopStreaming();
  EXPECT_EQ(io_.mapping_count(), 0);
  device.Close();
  EXPECT_EQ(io_.open_fd_count(), 0);
}

TEST_F(V4l2DeviceTest, ConfigurationIsRefusedWhileBuffersExist) {
  V4l2Device device(io_);
  ASSERT_EQ(device.Open("/dev/video0"), 0);
  ASSERT_EQ(device.StartStreaming(4), 0);
  Format f{kYuyv, 640, 480};
  EXPECT_EQ(device.SetFormat(&f), -EBUSY);
  Fraction interval{1, 5};
  EXPECT_EQ(device.SetFrameInterval(&interval), -EBUSY);
  EXPECT_EQ(device.StartStreaming(4), -EBUSY);
  // A second file handle cannot take the queue.
  V4l2Device other(io_);
  ASSERT_EQ(other.Open("/dev/video0"), 0);
  EXPECT_EQ(other.StartStreaming(4), -EBUSY);
}

TEST_F(V4l2DeviceTest, StreamOnFailureUndoesEverything) {
  V4l2Device device(io_);
  ASSERT_EQ(device.Open("/dev/video0"), 0);
  io_.FailIoctl(camera_, VIDIOC_STREAMON, ENOSPC);
  EXPECT_EQ(device.StartStreaming(4), -ENOSPC);
  EXPECT_FALSE(device.is_streaming());
  EXPECT_EQ(io_.mapping_count(), 0);
  EXPECT_EQ(device.StartStreaming(4), 0);  // the fault was for one call
}

}  // namespace
}  // namespace rigcal::capture
