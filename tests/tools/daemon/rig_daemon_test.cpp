// rigcald's loop on the virtual rig: epochs captured, decoded on the device,
// stored whole; the control socket; faults; on-board calibration.

#include "tools/daemon/rig_daemon.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "calib/epoch/epoch.h"
#include "tools/daemon/control_socket.h"
#include "tools/daemon/onboard_calibrator.h"
#include "tools/virtual_rig/virtual_rig.h"
#include "util/atomic_file.h"

namespace rigcal::daemon {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

// Three ring cameras at full resolution (the code dots must be 5 px across
// to be read), a few poses, virtual time.
virtual_rig::VirtualRigOptions TestRig(int poses) {
  auto options = virtual_rig::ScaledVirtualRig(3, 1920, 1080, poses, 5);
  options.clock = capture::MockV4l2Io::Clock::kVirtual;
  return options;
}

class RigDaemonTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("rigcal_daemon_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Builds the rig and a daemon over it; the field file is written.
  std::unique_ptr<RigDaemon> MakeDaemon(int poses, TriggerMode trigger, bool calibrator = true) {
    auto rig = virtual_rig::MakeVirtualRig(TestRig(poses));
    EXPECT_TRUE(rig.ok()) << rig.error();
    rig_ = std::move(*rig);
    EXPECT_TRUE(rig_.generator->WaitUntilReady().ok());
    config_.field = dir_ / "field.csv";
    config_.output = dir_ / "sessions";
    config_.calibration = dir_ / "calibration";
    config_.socket = dir_ / "control.sock";
    config_.trigger = trigger;
    config_.still_s = 0.2;
    config_.pixel_size_mm = 0.0025;
    config_.workers = 2;
    EXPECT_TRUE(WriteFieldFile(config_.field, rig_.field).ok());
    auto daemon = std::make_unique<RigDaemon>(config_, rig_.field, virtual_rig::MakeVirtualGrabber(rig_),
                                              calibrator ? MakeOnBoardCalibrator(config_) : nullptr);
    const Status st = daemon->Start();
    EXPECT_TRUE(st.ok()) << st.error();
    return daemon;
  }

  json EpochJson(const RigDaemon& daemon, const std::string& id) {
    const auto text = ReadFile(daemon.store()->session_dir() / id / "epoch.json");
    EXPECT_TRUE(text.ok());
    return json::parse(*text);
  }

  fs::path dir_;
  DaemonConfig config_;
  virtual_rig::VirtualRig rig_;
};

TEST_F(RigDaemonTest, CapturesDecodesStoresAndCalibratesOnBoard) {
  auto daemon = MakeDaemon(4, TriggerMode::kManual);
  for (int pose = 0; pose < 4; ++pose) {
    const auto id = daemon->CaptureEpoch("test");
    ASSERT_TRUE(id.ok()) << id.error();
    EXPECT_EQ(*id, "e000" + std::to_string(pose));
    rig_.generator->MoveToNextPose();
    ASSERT_TRUE(rig_.generator->WaitUntilReady().ok());
  }
  // The stored epoch: the camera's JPEG as sent, and epoch.json per formats.md
  // with the daemon's additions.
  const json e = EpochJson(*daemon, "e0002");
  EXPECT_EQ(e["format"], "rigcal.epoch/1");
  EXPECT_EQ(e["id"], "e0002");
  EXPECT_EQ(e["trigger"], "test");
  EXPECT_LE(e["spread_ns"].get<int64_t>(), 1'000'000'000 / 30);  // within one frame period
  ASSERT_EQ(e["cameras"].size(), 3u);
  int seeing = 0;  // a ring camera may face away from the field
  for (const json& cam : e["cameras"]) {
    EXPECT_EQ(cam["width"], 1920);
    EXPECT_DOUBLE_EQ(cam["pixel_size_mm"].get<double>(), 0.0025);
    EXPECT_TRUE(cam.contains("timestamp_ns"));
    EXPECT_TRUE(cam.contains("sequence"));
    EXPECT_NE(cam["device"].get<std::string>().find("usb"), std::string::npos);
    EXPECT_EQ(cam["detections"]["markers"].size(), cam["markers"].get<size_t>());
    if (cam["markers"].get<int>() > 20) {
      ++seeing;
      EXPECT_GT(cam["coded"].get<int>(), 0) << cam.dump();
    }
  }
  EXPECT_GE(seeing, 1);
  // The reader of formats.md accepts what the daemon wrote.
  const auto session = ReadSession(daemon->store()->session_dir());
  ASSERT_TRUE(session.ok()) << session.error();
  EXPECT_EQ(session->epochs.size(), 4u);

  ASSERT_TRUE(daemon->RequestCalibration());
  daemon->WaitForCalibration();
  const DaemonStatus status = daemon->status();
  ASSERT_EQ(status.calibration_state, "done") << status.calibration_message;
  EXPECT_TRUE(fs::is_regular_file(dir_ / "calibration" / "result.json"));
  EXPECT_LT(status.calibration->sigma0_px, 0.3);
  EXPECT_NE(status.calibration->summary.find("sigma0"), std::string::npos);
}

TEST_F(RigDaemonTest, ControlSocketTriggersAndReports) {
  auto daemon = MakeDaemon(2, TriggerMode::kManual, /*calibrator=*/false);
  std::atomic<bool> stop{false};
  std::thread loop([&] { daemon->Run(stop); });
  const auto reply = SendControlCommand(config_.socket, "trigger", 20000);
  ASSERT_TRUE(reply.ok()) << reply.error();
  const json r = json::parse(*reply);
  EXPECT_TRUE(r["ok"].get<bool>()) << *reply;
  EXPECT_EQ(r["epoch"], "e0000");
  EXPECT_EQ(r["cameras"], 3);

  const json s = json::parse(*SendControlCommand(config_.socket, "status"));
  EXPECT_EQ(s["epochs"], 1);
  ASSERT_EQ(s["cameras"].size(), 3u);
  int markers = 0;
  for (const json& cam : s["cameras"]) {
    EXPECT_EQ(cam["state"], "streaming");
    EXPECT_EQ(cam["last_epoch"], "e0000");
    EXPECT_EQ(cam["coverage"].get<double>() > 0.0, cam["markers"].get<int>() > 0) << cam.dump();
    markers += cam["markers"].get<int>();
  }
  EXPECT_GT(markers, 20);
  const json unknown = json::parse(*SendControlCommand(config_.socket, "dance"));
  EXPECT_FALSE(unknown["ok"].get<bool>());
  stop = true;
  loop.join();
}

TEST_F(RigDaemonTest, AnUnpluggedCameraShowsInStatusAndTheEpochSaysWhoTookPart) {
  auto daemon = MakeDaemon(2, TriggerMode::kManual, /*calibrator=*/false);
  ASSERT_TRUE(daemon->CaptureEpoch("test").ok());
  rig_.io->Unplug(1);
  for (int i = 0; i < 5; ++i) (void)daemon->CaptureEpoch("test");  // the loss is noticed
  const auto id = daemon->CaptureEpoch("test");
  ASSERT_TRUE(id.ok()) << id.error();
  const json e = EpochJson(*daemon, *id);
  std::vector<int> took_part;
  for (const json& cam : e["cameras"]) took_part.push_back(cam["index"].get<int>());
  EXPECT_EQ(took_part, (std::vector<int>{0, 2}));
  bool said = false;
  for (const json& l : e["left_out"]) said = said || l["index"] == 1;
  EXPECT_TRUE(said) << e["left_out"].dump();
  const json s = json::parse(daemon->StatusJson());
  EXPECT_EQ(s["cameras"][1]["state"], "lost");
  EXPECT_EQ(s["cameras"][0]["state"], "streaming");
}

TEST_F(RigDaemonTest, StillTriggerTakesOneEpochPerPose) {
  auto daemon = MakeDaemon(3, TriggerMode::kStill, /*calibrator=*/false);
  std::atomic<bool> stop{false};
  std::vector<std::string> ids;
  daemon->on_epoch = [&](const std::string& id) {
    ids.push_back(id);
    if (!rig_.generator->MoveToNextPose()) stop = true;
  };
  std::thread watchdog([&] {
    for (int i = 0; i < 600 && !stop; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    stop = true;
  });
  daemon->Run(stop);
  watchdog.join();
  EXPECT_EQ(ids, (std::vector<std::string>{"e0000", "e0001", "e0002"}));
}

}  // namespace
}  // namespace rigcal::daemon
