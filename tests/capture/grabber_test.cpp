// SPDX-License-Identifier: Apache-2.0
// Eight mock webcams grabbed together: the happy path, then each fault the
// issue lists, injected while the others stream.
#include "capture/grabber.h"

#include <gtest/gtest.h>

#include <map>

#include "capture/luma.h"
#include "capture/mock/mock_v4l2.h"

namespace rigcal::capture {
namespace {

constexpr FourCc kMjpg = MakeFourCc('M', 'J', 'P', 'G');
constexpr int64_t kPeriod = 1'000'000'000 / 30;
constexpr int64_t kSecond = 1'000'000'000;

class GrabberTest : public ::testing::Test {
 protected:
  void SetUp() override {
    for (int i = 0; i < 8; ++i) {
      MockCameraSpec spec;
      spec.phase_ns = kPeriod * i / 8;           // free-running, each with its own phase
      spec.period_scale = 1.0 + 1e-4 * (i - 4);  // and its own crystal
      spec.bus_info = "usb-0000:00:14.0-" + std::to_string(i + 1);
      const std::string path = "/dev/video" + std::to_string(2 * i);
      io_.AddCamera(path, spec);
      const std::string id = "usb-port-" + std::to_string(i + 1);
      paths_[id] = path;
      CameraConfig config;
      config.id = id;
      config.path = path;
      config.width = 640;
      config.height = 480;
      configs_.push_back(config);
    }
    options_.resolve_path = [this](const std::string& id) {
      const auto it = paths_.find(id);
      return it == paths_.end() ? std::string() : it->second;
    };
  }
  std::unique_ptr<V4l2Grabber> Started() {
    auto grabber = std::make_unique<V4l2Grabber>(io_, configs_, options_);
    const Status s = grabber->Start();
    EXPECT_TRUE(s.ok()) << s.error();
    return grabber;
  }
  // Grabs `n` epochs and checks each is well formed; returns how many frames each had.
  std::vector<size_t> Grab(V4l2Grabber& grabber, int n) {
    std::vector<size_t> sizes;
    for (int i = 0; i < n; ++i) {
      EXPECT_EQ(grabber.GrabEpoch(&epoch_, 2 * kSecond), 0) << "epoch " << i;
      for (const EpochFrame& f : epoch_.frames) {
        EXPECT_LE(std::abs(f.timestamp_ns - epoch_.reference_ns), grabber.tolerance_ns());
        EXPECT_GE(f.timestamp_ns, epoch_.trigger_ns);
      }
      EXPECT_LE(epoch_.spread_ns, 2 * grabber.tolerance_ns());
      sizes.push_back(epoch_.frames.size());
    }
    return sizes;
  }
  CameraStats StatsOf(V4l2Grabber& g, int camera) { return g.Stats()[static_cast<size_t>(camera)]; }

  MockV4l2Io io_{std::make_shared<TestPatternGenerator>()};
  std::vector<CameraConfig> configs_;
  std::map<std::string, std::string> paths_;
  GrabberOptions options_;
  GrabbedEpoch epoch_;
};

TEST_F(GrabberTest, EightCamerasGiveEpochsOfEightFramesWithinTolerance) {
  auto grabber = Started();
  EXPECT_EQ(grabber->tolerance_ns(), kPeriod / 2);
  LumaDecoder decoder;
  LumaImage luma;
  int64_t last_reference = 0;
  for (int i = 0; i < 60; ++i) {
    ASSERT_EQ(grabber->GrabEpoch(&epoch_, 2 * kSecond), 0);
    ASSERT_EQ(epoch_.frames.size(), 8u);
    EXPECT_TRUE(epoch_.missing.empty());
    EXPECT_EQ(epoch_.index, static_cast<uint64_t>(i));
    // A camera whose crystal runs slow now and then has no frame in a
    // one-period window; the next window has one.
    EXPECT_LE(epoch_.attempts, 2);
    EXPECT_GT(epoch_.reference_ns, last_reference);
    last_reference = epoch_.reference_ns;
    // The phases spread the cameras over 7/8 of a period.
    EXPECT_LE(epoch_.spread_ns, kPeriod);
    for (size_t c = 0; c < 8; ++c) {
      const EpochFrame& f = epoch_.frames[c];
      EXPECT_EQ(f.camera, static_cast<int>(c));
      EXPECT_LE(std::abs(f.timestamp_ns - epoch_.reference_ns), kPeriod / 2);
      ASSERT_TRUE(decoder.Decode(f.format, f.data, &luma).ok());
      EXPECT_NEAR(luma.at(100, 60), TestPatternLuma(static_cast<int>(c), 0, 100, 60), 4);
    }
  }
  for (const CameraStats& s : grabber->Stats()) {
    EXPECT_TRUE(s.streaming);
    EXPECT_EQ(s.dropped, 0u) << s.id;
    EXPECT_EQ(s.error_frames + s.io_errors + s.timestamp_jumps + s.lost + s.stalls, 0u) << s.id;
    EXPECT_NEAR(s.MeasuredFps(), 30.0, 0.05) << s.id;
    EXPECT_EQ(s.format.pixel_format, kMjpg);
  }
}

TEST_F(GrabberTest, ControlsAreAppliedAndReadBack) {
  configs_[0].controls.exposure_100us = 100;
  configs_[0].controls.focus = 42;  // rounded to the step of 5
  configs_[0].controls.white_balance_kelvin = 5000;
  configs_[0].controls.power_line_frequency = 1;
  configs_[0].controls.gain = 7;
  auto grabber = Started();
  EXPECT_EQ(io_.control_value(0, V4L2_CID_EXPOSURE_AUTO), V4L2_EXPOSURE_MANUAL);
  EXPECT_EQ(io_.control_value(0, V4L2_CID_EXPOSURE_ABSOLUTE), 100);
  EXPECT_EQ(io_.control_value(0, V4L2_CID_EXPOSURE_AUTO_PRIORITY), 0);
  EXPECT_EQ(io_.control_value(0, V4L2_CID_FOCUS_AUTO), 0);
  EXPECT_EQ(io_.control_value(0, V4L2_CID_FOCUS_ABSOLUTE), 40);
  EXPECT_EQ(io_.control_value(0, V4L2_CID_AUTO_WHITE_BALANCE), 0);
  EXPECT_EQ(io_.control_value(0, V4L2_CID_WHITE_BALANCE_TEMPERATURE), 5000);
  EXPECT_EQ(io_.control_value(0, V4L2_CID_GAIN), 7);
  EXPECT_EQ(io_.control_value(1, V4L2_CID_EXPOSURE_AUTO), 3);  // untouched
}

TEST_F(GrabberTest, AFormatTheCameraLacksIsRefusedByName) {
  configs_[2].width = 1000;
  configs_[2].height = 1000;
  V4l2Grabber grabber(io_, configs_, options_);
  const Status s = grabber.Start();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("usb-port-3: camera does not offer 1000x1000 MJPG"), std::string::npos)
      << s.error();
  EXPECT_EQ(io_.open_fd_count(), 0);  // nothing left open
}

TEST_F(GrabberTest, TooFewBuffersAndBadOptionsAreRefused) {
  configs_[0].buffers = 3;
  V4l2Grabber few(io_, configs_, options_);
  EXPECT_FALSE(few.Start().ok());
  configs_[0].buffers = 4;
  options_.poll_timeout_ms = 0;
  V4l2Grabber bad(io_, configs_, options_);
  const Status s = bad.Start();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("poll timeout"), std::string::npos);
}

TEST_F(GrabberTest, EnospcAtStreamonIsReportedAsUsbBandwidth) {
  io_.FailIoctl(5, VIDIOC_STREAMON, ENOSPC);
  configs_[5].pixel_format = MakeFourCc('Y', 'U', 'Y', 'V');
  V4l2Grabber grabber(io_, configs_, options_);
  const Status s = grabber.Start();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.error().find("usb-port-6: USB bandwidth limit"), std::string::npos) << s.error();
  EXPECT_NE(s.error().find("use MJPG"), std::string::npos) << s.error();
  EXPECT_NE(s.error().find("fewer cameras on each USB controller"), std::string::npos);
  EXPECT_NE(s.error().find("640x480 YUYV at 30 fps"), std::string::npos) << s.error();
  EXPECT_EQ(s.error().find("No space left"), std::string::npos) << s.error();
  EXPECT_EQ(io_.open_fd_count(), 0);
  EXPECT_EQ(io_.mapping_count(), 0);
}

TEST_F(GrabberTest, UnpluggedCameraIsLostAndReopenedUnderItsNewNodeWhileOthersStream) {
  auto grabber = Started();
  Grab(*grabber, 5);
  io_.Unplug(3);
  for (size_t n : Grab(*grabber, 10)) EXPECT_EQ(n, 7u);
  EXPECT_EQ(epoch_.missing, std::vector<int>{3});
  EXPECT_FALSE(StatsOf(*grabber, 3).streaming);
  EXPECT_EQ(StatsOf(*grabber, 3).lost, 1u);
  // It comes back under another node; its id finds it.
  io_.Replug(3, "/dev/video42");
  paths_["usb-port-4"] = "/dev/video42";
  Grab(*grabber, 40);  // 1.3 s: past the reopen interval
  const std::vector<size_t> after = Grab(*grabber, 5);
  EXPECT_EQ(after.back(), 8u);
  const CameraStats s = StatsOf(*grabber, 3);
  EXPECT_TRUE(s.streaming);
  EXPECT_EQ(s.reopened, 1u);
  for (int c = 0; c < 8; ++c) {
    if (c == 3) continue;
    EXPECT_EQ(StatsOf(*grabber, c).lost + StatsOf(*grabber, c).dropped, 0u) << c;
  }
}

TEST_F(GrabberTest, ReopenRetriesUntilTheBandwidthIsThere) {
  auto grabber = Started();
  io_.Unplug(1);
  Grab(*grabber, 2);
  io_.Replug(1);
  io_.FailIoctl(1, VIDIOC_STREAMON, ENOSPC, 2);
  Grab(*grabber, 4 * 32);  // four reopen intervals
  EXPECT_TRUE(StatsOf(*grabber, 1).streaming);
  EXPECT_EQ(StatsOf(*grabber, 1).reopened, 1u);
  EXPECT_EQ(Grab(*grabber, 1).back(), 8u);
}

TEST_F(GrabberTest, StreamErrorEioRestartsTheStream) {
  auto grabber = Started();
  Grab(*grabber, 3);
  io_.InjectQueueError(2);
  for (size_t n : Grab(*grabber, 10)) EXPECT_GE(n, 7u);
  const CameraStats s = StatsOf(*grabber, 2);
  EXPECT_EQ(s.io_errors, 1u);
  EXPECT_EQ(s.stream_restarts, 1u);
  EXPECT_TRUE(s.streaming);
  EXPECT_EQ(Grab(*grabber, 1).back(), 8u);
}

TEST_F(GrabberTest, ErrorFlaggedFramesAreCountedAndNeverInAnEpoch) {
  auto grabber = Started();
  Grab(*grabber, 2);
  io_.FlagErrorFrames(1, 3);
  for (size_t n : Grab(*grabber, 10)) EXPECT_EQ(n, 8u);
  const CameraStats s = StatsOf(*grabber, 1);
  EXPECT_EQ(s.error_frames, 3u);
  EXPECT_EQ(s.dropped, 0u);
}

TEST_F(GrabberTest, SequenceGapsAreDropsAndTheEpochMovesOn) {
  auto grabber = Started();
  Grab(*grabber, 2);
  io_.DropFrames(4, 5);
  for (size_t n : Grab(*grabber, 10)) EXPECT_EQ(n, 8u);
  EXPECT_EQ(StatsOf(*grabber, 4).dropped, 5u);
  EXPECT_EQ(StatsOf(*grabber, 4).timestamp_jumps, 0u);  // a gap with matching time is no jump
}

TEST_F(GrabberTest, TimestampJumpsAreFlagged) {
  auto grabber = Started();
  Grab(*grabber, 2);
  io_.JumpTimestamps(6, 200'000'000);
  Grab(*grabber, 10);
  EXPECT_EQ(StatsOf(*grabber, 6).timestamp_jumps, 1u);
  EXPECT_EQ(StatsOf(*grabber, 0).timestamp_jumps, 0u);
}

TEST_F(GrabberTest, ASilentCameraIsRestarted) {
  auto grabber = Started();
  Grab(*grabber, 2);
  io_.DropFrames(7, 90);  // three seconds of nothing
  for (int i = 0; i < 120; ++i) {
    (void)grabber->GrabEpoch(&epoch_, 2 * kSecond);
  }
  EXPECT_GE(StatsOf(*grabber, 7).stalls, 1u);
  EXPECT_TRUE(StatsOf(*grabber, 7).streaming);
  EXPECT_EQ(Grab(*grabber, 1).back(), 8u);
}

TEST_F(GrabberTest, AllCamerasGoneIsEnodev) {
  auto grabber = Started();
  for (int c = 0; c < 8; ++c) io_.Unplug(c);
  EXPECT_EQ(grabber->GrabEpoch(&epoch_, kSecond / 2), -ENODEV);
}

TEST(EpochAssembler, ACameraThatMissesTheWindowMovesItOnePeriod) {
  EpochAssembler a(2);
  const Format f{kMjpg, 4, 4, 0, 16};
  const std::vector<uint8_t> data = {1, 2, 3};
  a.Trigger(1000, 50, 100);                   // window [1000, 1100]
  EXPECT_FALSE(a.Offer(0, 0, 990, f, data));  // too early
  EXPECT_TRUE(a.Offer(0, 1, 1020, f, data));
  EXPECT_FALSE(a.Offer(0, 2, 1090, f, data));  // camera 0 already has one
  EXPECT_TRUE(a.Offer(1, 7, 1150, f, data));   // camera 1 missed [1000, 1100]
  EXPECT_EQ(a.reference_ns(), 1150);
  GrabbedEpoch e;
  EXPECT_FALSE(a.TryComplete({true, true}, &e));  // camera 0's frame was in the old window
  EXPECT_TRUE(a.Offer(0, 2, 1120, f, data));
  ASSERT_TRUE(a.TryComplete({true, true}, &e));
  EXPECT_EQ(e.attempts, 2);
  EXPECT_EQ(e.spread_ns, 30);
  ASSERT_EQ(e.frames.size(), 2u);
  EXPECT_EQ(e.frames[1].sequence, 7u);
  EXPECT_EQ(e.frames[0].data, data);
  EXPECT_FALSE(a.pending());
}

TEST(EpochAssembler, CamerasNotStreamingAreListedAsMissing) {
  EpochAssembler a(3);
  a.Trigger(0, 50, 100);
  EXPECT_TRUE(a.Offer(2, 0, 40, {}, {}));
  GrabbedEpoch e;
  ASSERT_TRUE(a.TryComplete({false, false, true}, &e));
  EXPECT_EQ(e.missing, (std::vector<int>{0, 1}));
  EXPECT_EQ(e.frames.size(), 1u);
  a.Trigger(0, 50, 100);
  EXPECT_FALSE(a.TryComplete({false, false, false}, &e));
}

}  // namespace
}  // namespace rigcal::capture
