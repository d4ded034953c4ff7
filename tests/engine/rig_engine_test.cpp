// SPDX-License-Identifier: Apache-2.0
// rigcald's loop on the virtual rig: epochs captured, decoded on the device,
// stored whole; the control socket; faults; on-board calibration; the loop
// servicing the cameras while epochs decode, the bound on epochs in flight,
// and stopping with epochs in flight.

#include "engine/rig_engine.h"

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <spdlog/sinks/ringbuffer_sink.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <thread>

#include "calib/epoch/epoch.h"
#include "calib/export/export.h"
#include "calib/result/result.h"
#include "engine/control_socket.h"
#include "engine/onboard_calibrator.h"
#include "engine/virtual_rig/virtual_rig.h"
#include "tests/calib/export/consumer_readers.h"
#include "tests/engine/gate.h"
#include "tests/testing/test_directory.h"
#include "util/atomic_file.h"
#include "util/base64.h"
#include "util/log.h"

namespace rigcal::engine {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

// Three ring cameras at full resolution (the code dots must be 5 px across
// to be read), a few poses, virtual time.
engine::VirtualRigOptions TestRig(int poses) {
  auto options = engine::ScaledVirtualRig(3, 1920, 1080, poses, 5);
  options.clock = capture::MockV4l2Io::Clock::kVirtual;
  return options;
}

// Three small cameras and one pose, for what does not need markers to be read.
engine::VirtualRigOptions SmallRig() {
  auto options = engine::ScaledVirtualRig(3, 640, 360, 1, 5);
  options.clock = capture::MockV4l2Io::Clock::kVirtual;
  return options;
}

// Blocks until `done` holds, polling; false when the deadlock guard passes.
template <typename Done>
bool WaitFor(Done done, std::chrono::seconds guard = std::chrono::seconds(600)) {
  const auto deadline = std::chrono::steady_clock::now() + guard;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return true;
}

struct DaemonSetup {
  engine::VirtualRigOptions rig;
  TriggerMode trigger = TriggerMode::kManual;
  double interval_s = 5.0;
  int max_pending_epochs = 2;
  uint32_t buffers = 4;
  bool onboard_calibrator = false;  // the daemon's, over the config below
  Calibrator calibrator;            // else this one
  FrameDecoder decoder;             // empty: the daemon's
  fs::path config_path;             // what a reload reads
  int epoch_limit = 0;
  bool control_socket = true;
  fs::path socket;                        // empty: control.sock in the test's folder
  bool start_refused = false;             // Start is expected to fail
  RigEngineObserver* observer = nullptr;  // besides callbacks_
};

class RigEngineTest : public ::testing::Test {
 protected:
  testing::TestDirectory tmp_{"daemon"};
  const fs::path dir_ = tmp_.path();

  // Builds the rig and a daemon over it; the field file is written.
  std::unique_ptr<RigEngine> MakeDaemon(DaemonSetup setup) {
    auto rig = engine::MakeVirtualRig(setup.rig);
    EXPECT_TRUE(rig.ok()) << rig.error();
    rig_ = std::move(*rig);
    EXPECT_TRUE(rig_.generator->WaitUntilReady().ok());
    for (capture::CameraConfig& camera : rig_.cameras) camera.buffers = setup.buffers;
    config_.field = dir_ / "field.csv";
    config_.output = dir_ / "sessions";
    config_.calibration = dir_ / "calibration";
    config_.socket = setup.socket.empty() ? dir_ / "control.sock" : setup.socket;
    config_.trigger = setup.trigger;
    config_.interval_s = setup.interval_s;
    config_.still_s = 0.2;
    config_.pixel_size_mm = 0.0025;
    config_.workers = 2;
    config_.max_pending_epochs = setup.max_pending_epochs;
    EXPECT_TRUE(WriteFieldFile(config_.field, rig_.field).ok());
    if (setup.onboard_calibrator) setup.calibrator = MakeOnBoardCalibrator(config_);
    RigEngineOptions options;
    options.config_path = setup.config_path;
    options.decoder = setup.decoder;
    options.epoch_limit = setup.epoch_limit;
    options.control_socket = setup.control_socket;
    auto daemon = std::make_unique<RigEngine>(config_, rig_.field, engine::MakeVirtualGrabber(rig_),
                                              setup.calibrator, options);
    daemon->AddObserver(&callbacks_);
    if (setup.observer) daemon->AddObserver(setup.observer);
    const Status st = daemon->Start();
    if (setup.start_refused) {
      EXPECT_FALSE(st.ok());
      if (!st.ok()) start_error_ = st.error();
    } else {
      EXPECT_TRUE(st.ok()) << st.error();
    }
    return daemon;
  }
  std::unique_ptr<RigEngine> MakeDaemon(int poses, TriggerMode trigger, bool calibrator = true,
                                        int epoch_limit = 0) {
    DaemonSetup setup;
    setup.rig = TestRig(poses);
    setup.trigger = trigger;
    setup.onboard_calibrator = calibrator;
    setup.epoch_limit = epoch_limit;
    return MakeDaemon(setup);
  }

  json EpochJson(const RigEngine& daemon, const std::string& id) {
    const auto text = ReadFile(daemon.store()->session_dir() / id / "epoch.json");
    EXPECT_TRUE(text.ok());
    return json::parse(*text);
  }

  DaemonConfig config_;
  std::string start_error_;
  engine::VirtualRig rig_;
  RigEngineCallbacks callbacks_;  // every daemon's observer; set before Run
};

// What the loop tells an observer, in order, on the loop thread; without the
// control socket asked for, none is opened and the engine still answers
// HandleCommand.
TEST_F(RigEngineTest, AnObserverHearsStartEpochsTicksAndStopAndTheSocketIsOptional) {
  struct Recorder : RigEngineObserver {
    std::vector<std::string> events;
    std::atomic<int> ticks{0};
    std::thread::id loop_thread;
    void OnStarted(const std::string& status) override { events.push_back("started " + status); }
    void OnEpochStored(const std::string& id) override {
      events.push_back("stored " + id);
      loop_thread = std::this_thread::get_id();
    }
    void OnTick(bool) override { ++ticks; }
    void OnStopping() override { events.push_back("stopping"); }
  } recorder;
  DaemonSetup setup;
  setup.rig = SmallRig();
  setup.control_socket = false;
  setup.observer = &recorder;
  auto daemon = MakeDaemon(setup);
  EXPECT_FALSE(fs::exists(config_.socket));
  ASSERT_EQ(recorder.events.size(), 1u);
  EXPECT_EQ(recorder.events[0].rfind("started capturing into ", 0), 0u) << recorder.events[0];
  std::atomic<bool> stop{false};
  std::thread::id run_thread;
  std::thread loop([&] {
    run_thread = std::this_thread::get_id();
    daemon->Run(stop);
  });
  const json reply = json::parse(daemon->HandleCommand("trigger"));
  EXPECT_TRUE(reply.value("ok", false)) << reply.dump();
  EXPECT_TRUE(WaitFor([&] { return daemon->store()->stored() == 1 && recorder.ticks >= 2; }));
  stop = true;
  loop.join();
  ASSERT_EQ(recorder.events.size(), 3u);
  EXPECT_EQ(recorder.events[1], "stored e0000");
  EXPECT_EQ(recorder.events[2], "stopping");
  EXPECT_EQ(recorder.loop_thread, run_thread);
}

// Issue 29, 7: a refused start (here the control socket's folder is not
// there) left an empty session folder behind, one per attempt of a service
// manager's restarts.
TEST_F(RigEngineTest, ARefusedStartLeavesNoSessionBehind) {
  DaemonSetup setup;
  setup.rig = SmallRig();
  setup.socket = dir_ / "no" / "such" / "control.sock";
  setup.start_refused = true;
  auto daemon = MakeDaemon(setup);
  EXPECT_NE(start_error_.find("control.sock"), std::string::npos) << start_error_;
  ASSERT_TRUE(fs::is_directory(config_.output));
  EXPECT_TRUE(fs::is_empty(config_.output));
  EXPECT_EQ(daemon->store(), nullptr);
}

// Issue 29, 9: an unwritable calibration folder was accepted at start, and
// every on-board calibration failed later.
TEST_F(RigEngineTest, AnUnwritableCalibrationFolderIsRefusedAtStart) {
  {
    std::ofstream(dir_ / "calibration") << "a file where the folder should be";
    DaemonSetup setup;
    setup.rig = SmallRig();
    setup.onboard_calibrator = true;
    setup.start_refused = true;
    auto daemon = MakeDaemon(setup);
    EXPECT_NE(start_error_.find("[calibration] folder " + (dir_ / "calibration").string() +
                                ": cannot create"),
              std::string::npos)
        << start_error_;
    EXPECT_FALSE(fs::exists(config_.output));
    fs::remove(dir_ / "calibration");
  }
  if (::geteuid() == 0) GTEST_SKIP() << "root writes into read-only folders";
  fs::create_directories(dir_ / "calibration");
  fs::permissions(dir_ / "calibration", fs::perms::owner_read | fs::perms::owner_exec);
  DaemonSetup setup;
  setup.rig = SmallRig();
  setup.onboard_calibrator = true;
  setup.start_refused = true;
  auto daemon = MakeDaemon(setup);
  fs::permissions(dir_ / "calibration", fs::perms::owner_all);
  EXPECT_NE(start_error_.find("[calibration] folder: "), std::string::npos) << start_error_;
  EXPECT_NE(start_error_.find("cannot write into folder"), std::string::npos) << start_error_;
  EXPECT_FALSE(fs::exists(config_.output));
}

// A missing one is created.
TEST_F(RigEngineTest, AMissingCalibrationFolderIsCreatedAtStart) {
  DaemonSetup setup;
  setup.rig = SmallRig();
  setup.onboard_calibrator = true;
  auto daemon = MakeDaemon(setup);
  EXPECT_TRUE(fs::is_directory(config_.calibration));
}

// Issue 16, item 8: a reload that failed was logged at info level only.
TEST_F(RigEngineTest, AFailedReloadIsLoggedAsAnError) {
  auto sink = std::make_shared<spdlog::sinks::ringbuffer_sink_mt>(200);
  sink->set_pattern("%l %v");
  Log()->sinks().push_back(sink);
  DaemonSetup setup;
  setup.rig = SmallRig();
  setup.config_path = dir_ / "rigcald.conf";
  std::ofstream(setup.config_path) << "[daemon]\nfield = x\ntrigger = sometimes\n";
  auto daemon = MakeDaemon(setup);
  std::atomic<bool> stop{false};
  std::thread loop([&] { daemon->Run(stop); });
  daemon->RequestReload();
  auto logged = [&] {
    for (const std::string& line : sink->last_formatted()) {
      if (line.find("reload failed") != std::string::npos) return line;
    }
    return std::string();
  };
  EXPECT_TRUE(WaitFor([&] { return !logged().empty(); }));
  stop = true;
  loop.join();
  Log()->sinks().pop_back();
  EXPECT_EQ(logged().rfind("error reload failed: ", 0), 0u) << logged();
  EXPECT_NE(logged().find("trigger 'sometimes'"), std::string::npos) << logged();
}

// A decoder that waits at `gate` before decoding as the daemon does.
FrameDecoder GatedDecoder(Gate& gate) {
  return [&gate, decode = MarkerFrameDecoder()](const capture::EpochFrame& frame,
                                                const Field& field) -> Expected<DecodedFrame> {
    if (!gate.Wait()) return MakeError("deadlock guard: the gate never opened");
    return decode(frame, field);
  };
}

// The exports the config names are written beside result.json, converted
// from it: the files are those an export of the result.json beside them
// gives, and the consumers' readers (cv::FileStorage, yaml-cpp) read models
// that project as rigcal's within the fit's error and map master-frame points
// as rigcal does.
void ExpectExportsBeside(const fs::path& dir, const CalibrationOutcome& outcome) {
  const fs::path opencv = dir / "opencv.yaml", kalibr = dir / "camchain.yaml";
  EXPECT_EQ(outcome.exports, (std::vector<fs::path>{opencv, kalibr}));
  EXPECT_NE(outcome.summary.find("export opencv: " + opencv.string() + ", fit RMS"),
            std::string::npos)
      << outcome.summary;
  EXPECT_NE(outcome.summary.find("export kalibr: " + kalibr.string()), std::string::npos);
  const auto result = ReadCalibrationResult(dir / "result.json");
  ASSERT_TRUE(result.ok()) << result.error();
  const auto expected = PrepareExports(*result, {ExportFormat::kOpenCv, ExportFormat::kKalibr});
  ASSERT_TRUE(expected.ok()) << expected.error();
  for (const PreparedExport& e : *expected) {
    const auto written = ReadFile(dir / std::string(DefaultExportName(e.format)));
    ASSERT_TRUE(written.ok()) << written.error();
    ASSERT_EQ(e.files.size(), 1u);
    EXPECT_EQ(*written, e.files[0].text) << ExportFormatName(e.format);
  }
  for (const PreparedExport& e : *expected) {
    const auto consumer = e.format == ExportFormat::kOpenCv
                              ? testing::ReadOpenCv(opencv)
                              : testing::ReadKalibr(kalibr, result->master);
    ASSERT_EQ(consumer.size(), result->cameras.size());
    const auto errors = testing::Measure(*result, consumer);
    for (size_t i = 0; i < consumer.size(); ++i) {
      const PinholeFit& fit = e.rig.cameras[i].fit;
      if (consumer[i].stated_max_px >= 0) {
        EXPECT_DOUBLE_EQ(consumer[i].stated_max_px, fit.max_px);
      }
      // The probes lie between the check grid's nodes.
      EXPECT_LE(errors[i].max_px, fit.max_px + 1e-4) << ExportFormatName(e.format) << " cam" << i;
      EXPECT_LE(errors[i].max_mm, 1e-6) << ExportFormatName(e.format) << " cam" << i;
    }
  }
  // Nothing half-written is left beside them.
  for (const auto& entry : fs::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
  }
}

TEST_F(RigEngineTest, CapturesDecodesStoresAndCalibratesOnBoard) {
  config_.exports = {ExportFormat::kOpenCv, ExportFormat::kKalibr};  // [calibration] exports
  auto daemon = MakeDaemon(4, TriggerMode::kManual);
  for (int pose = 0; pose < 4; ++pose) {
    const auto id = daemon->CaptureEpoch("test");
    ASSERT_TRUE(id.ok()) << id.error();
    EXPECT_EQ(*id, "e000" + std::to_string(pose));
    rig_.generator->MoveToNextPose();
    ASSERT_TRUE(rig_.generator->WaitUntilReady().ok());
  }
  // The stored epoch: the camera's JPEG as sent, and epoch.json per docs/formats.md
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
  // The reader of docs/formats.md accepts what the daemon wrote.
  const auto session = ReadSession(daemon->store()->session_dir());
  ASSERT_TRUE(session.ok()) << session.error();
  EXPECT_EQ(session->epochs.size(), 4u);

  ASSERT_TRUE(daemon->RequestCalibration());
  daemon->WaitForCalibration();
  const DaemonStatus status = daemon->status();
  ASSERT_EQ(status.calibration_state, "done") << status.calibration_message;
  EXPECT_TRUE(fs::is_regular_file(dir_ / "calibration" / "result.json"));
  // report.html beside it, drawn from the residuals beside it too.
  EXPECT_EQ(status.calibration->report, dir_ / "calibration" / "report.html");
  EXPECT_TRUE(fs::is_regular_file(dir_ / "calibration" / "result.residuals.json"));
  std::ifstream report(dir_ / "calibration" / "report.html");
  const std::string page((std::istreambuf_iterator<char>(report)), {});
  EXPECT_NE(page.find("id=\"cam0-residuals\""), std::string::npos);
  EXPECT_LT(status.calibration->sigma0_px, 0.3);
  EXPECT_NE(status.calibration->summary.find("sigma0"), std::string::npos);
  ExpectExportsBeside(dir_ / "calibration", *status.calibration);
  const json cal = json::parse(daemon->StatusJson())["calibration"];
  EXPECT_EQ(cal["done"], 1) << cal.dump();
  EXPECT_EQ(cal["failed"], 0) << cal.dump();
  EXPECT_FALSE(cal.contains("peak_memory_mb")) << "an in-process calibrator has no peak of its own";
}

// One verdict everywhere (calib/quality/coverage.h): on one capture, the
// coverage that the live figures, the control socket's status (what
// `rigcal status` and the field page show), the calibration's summary and
// its report give each camera is the same number, and "enough" in the field
// agrees with the summary's criteria: coverage, and the precision that the
// calibration found (the field's status after it carries the same figure).
TEST_F(RigEngineTest, LiveStatusSummaryAndReportAgreeOnEachCamerasCoverage) {
  auto daemon = MakeDaemon(6, TriggerMode::kManual);
  for (int pose = 0; pose < 6; ++pose) {
    ASSERT_TRUE(daemon->CaptureEpoch("test").ok());
    rig_.generator->MoveToNextPose();
    ASSERT_TRUE(rig_.generator->WaitUntilReady().ok());
  }
  const json live = json::parse(daemon->StatusJson());
  const json status = json::parse(daemon->HandleCommand("status"));
  ASSERT_TRUE(daemon->RequestCalibration());
  daemon->WaitForCalibration();
  const DaemonStatus done = daemon->status();
  ASSERT_EQ(done.calibration_state, "done") << done.calibration_message;
  const json judged = json::parse(daemon->StatusJson());
  // The verdict lines, unwrapped.
  const std::string summary =
      std::regex_replace(done.calibration->summary, std::regex("\n +"), " ");
  const auto page = ReadFile(done.calibration->report);
  ASSERT_TRUE(page.ok()) << page.error();
  ASSERT_EQ(live["cameras"].size(), 3u);
  int enough_after = 0;
  for (size_t i = 0; i < 3; ++i) {
    const json& cam = live["cameras"][i];
    const double coverage = cam["coverage"].get<double>();
    EXPECT_EQ(status["cameras"][i]["coverage"], cam["coverage"]);
    EXPECT_EQ(status["cameras"][i]["verdict"], cam["verdict"]);
    const int percent = static_cast<int>(std::lround(100.0 * coverage));
    // The summary: "PASS camera 1: RMS xy ...; coverage 62 % of cells (≥ 50 %); ...".
    const std::regex line("(PASS|FAIL) camera " + std::to_string(i) +
                          ":[^\\n]*?coverage (\\d+) % of cells \\(≥ 50 %\\)( ✗)?");
    std::smatch m;
    ASSERT_TRUE(std::regex_search(summary, m, line)) << summary;
    EXPECT_EQ(std::stoi(m[2]), percent) << "camera " << i << "\n" << summary;
    EXPECT_EQ(m[3].matched, coverage < kEnoughCoverage) << summary;
    // Before the calibration the precision is not judged: at most "ok".
    EXPECT_NE(cam["verdict"], "enough") << cam.dump();
    // After it, the precision figure of the summary's verdict, and "enough"
    // exactly where the summary passes coverage and precision.
    const json& after = judged["cameras"][i];
    const std::regex precision("(PASS|FAIL) camera " + std::to_string(i) +
                               ":[^\\n]*?projection σ at 2 m ([0-9.]+) px \\(≤ 0.4;[^)]*\\)( ✗)?");
    std::smatch p;
    ASSERT_TRUE(std::regex_search(summary, p, precision)) << summary;
    ASSERT_EQ(after["precision"]["state"], "judged") << after.dump();
    EXPECT_NEAR(after["precision"]["median_px"].get<double>(), std::stod(p[2]), 0.0006);
    const bool counts = cam["usable_epochs"].get<int>() >= kEnoughEpochs && !m[3].matched;
    EXPECT_EQ(after["verdict"] == "enough", counts && !p[3].matched) << after.dump();
    enough_after += after["verdict"] == "enough";
    // The report: the coverage figure's caption of that camera.
    const std::string id = "id=\"cam" + std::to_string(i) + "-coverage\"";
    const size_t at = page->find(id);
    ASSERT_NE(at, std::string::npos) << id;
    const std::regex caption("Coverage (\\d+) %\\.");
    std::smatch c;
    const std::string rest = page->substr(at);
    ASSERT_TRUE(std::regex_search(rest, c, caption));
    EXPECT_EQ(std::stoi(c[1]), percent) << "camera " << i;
  }
  EXPECT_GT(enough_after, 0) << judged.dump();
}

// "enough" in the field judges precision: once every camera's epochs and
// coverage are enough, the loop calibrates over the stored epochs by itself
// (no calibrate_after), and a camera is "enough" exactly where that
// calibration's projection σ passes.
TEST_F(RigEngineTest, TheLoopJudgesPrecisionOnceTheCountsAreEnough) {
  DaemonSetup setup;
  setup.rig = TestRig(12);
  setup.trigger = TriggerMode::kManual;
  setup.onboard_calibrator = true;
  setup.control_socket = false;
  auto daemon = MakeDaemon(setup);
  std::atomic<bool> stop{false};
  std::thread loop([&] { daemon->Run(stop); });
  // Each of the 12 poses once, triggered as the socket would, each when its
  // frames are rendered (the loop, not this thread, starts the judging).
  for (int pose = 0; pose < 12; ++pose) {
    ASSERT_TRUE(rig_.generator->WaitUntilReady().ok());
    for (int attempt = 0;; ++attempt) {
      const json reply = json::parse(daemon->HandleCommand("trigger"));
      if (reply.value("ok", false)) break;
      ASSERT_LT(attempt, 100) << reply.dump();  // decoders full: try again
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ASSERT_TRUE(WaitFor([&] { return daemon->store()->stored() == pose + 1; }));
    rig_.generator->MoveToNextPose();
  }
  json s;
  // Done when the rig is enough, or when the last judging is over.
  const bool settled = WaitFor([&] {
    s = json::parse(daemon->StatusJson());
    if (s["verdict"] == "enough") return true;
    return daemon->status().calibration_state != "running" && !daemon->PrecisionToJudge();
  });
  stop = true;
  loop.join();
  ASSERT_TRUE(settled) << s.dump();
  daemon->WaitForCalibration();
  s = json::parse(daemon->StatusJson());
  const DaemonStatus st = daemon->status();
  EXPECT_GE(st.calibrations_done, 1) << st.calibration_message;
  EXPECT_TRUE(fs::exists(config_.calibration / "result.json"));
  EXPECT_EQ(s["thresholds"]["judge_precision"], true);
  for (const json& cam : s["cameras"]) {
    const json& p = cam["precision"];
    ASSERT_TRUE(p.contains("median_px")) << cam.dump();
    EXPECT_GE(p["epochs"].get<int>(), kEnoughEpochs);
    const bool counts =
        cam["usable_epochs"].get<int>() >= kEnoughEpochs && cam["coverage"].get<double>() >= 0.5;
    EXPECT_TRUE(counts) << cam.dump();
    EXPECT_EQ(cam["verdict"] == "enough", counts && p["median_px"].get<double>() <= 0.4)
        << cam.dump();
    if (cam["verdict"] != "enough") {
      EXPECT_NE(cam["advice"].get<std::string>().find("projection σ at 2 m"), std::string::npos)
          << cam.dump();
    }
  }
  EXPECT_EQ(s["verdict"], "enough") << s.dump();  // this rig gets there in 12 poses
}

TEST_F(RigEngineTest, ControlSocketTriggersAndReports) {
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

// Previews give the live figures before any epoch is taken: labelled points,
// coded markers, clipping, a verdict per camera and for the rig, and a JPEG
// per camera over the socket ("preview N").
TEST_F(RigEngineTest, PreviewsGiveLiveFiguresBeforeAnyEpoch) {
  auto daemon = MakeDaemon(2, TriggerMode::kManual, /*calibrator=*/false, /*epoch_limit=*/7);
  std::atomic<bool> stop{false};
  std::thread loop([&] { daemon->Run(stop); });
  json s;
  const bool seen = WaitFor([&] {
    s = json::parse(*SendControlCommand(config_.socket, "status"));
    for (const json& cam : s["cameras"]) {
      if (!cam.contains("preview")) return false;
    }
    return true;
  });
  ASSERT_TRUE(seen) << s.dump();
  EXPECT_EQ(s["epochs"], 0);
  EXPECT_EQ(s["source"], "rigcald");
  EXPECT_EQ(s["target_epochs"], 7);
  EXPECT_EQ(s["thresholds"]["points"], 6);
  int labelled = 0;
  for (const json& cam : s["cameras"]) {
    labelled += cam["labelled"].get<int>();
    // Every marker is drawn; `labelled` counts the control points among the
    // labelled ones (a coded marker of a surveyed field is read, not one).
    std::map<std::string, int> marks;
    for (const json& m : cam["preview"]["markers"]) ++marks[m[2].get<std::string>()];
    EXPECT_GE(marks["l"], cam["labelled"].get<int>());
    EXPECT_LE(marks["l"], cam["labelled"].get<int>() + cam["coded"].get<int>());
    EXPECT_EQ(marks["u"], cam["unlabelled"].get<int>());
    EXPECT_EQ(marks["r"], cam["rejected"].get<int>());
    EXPECT_EQ(cam["verdict"], cam["labelled"].get<int>() >= 6 ? "ok" : "aim") << cam.dump();
    EXPECT_EQ(cam["coverage"], 0.0);  // nothing stored yet
    EXPECT_EQ(cam["coverage_grid"]["counts"].size(), 144u);
    EXPECT_GE(cam["clipped_over"].get<double>(), 0.0);
  }
  EXPECT_GT(labelled, 20);
  EXPECT_NE(s["verdict"], "enough");
  const json preview = json::parse(*SendControlCommand(config_.socket, "preview 0"));
  ASSERT_TRUE(preview["ok"].get<bool>()) << preview.dump().substr(0, 200);
  const auto jpeg = Base64Decode(preview["jpeg"].get<std::string>());
  ASSERT_TRUE(jpeg.ok());
  EXPECT_EQ(jpeg->substr(0, 2), "\xff\xd8");
  EXPECT_FALSE(json::parse(*SendControlCommand(config_.socket, "preview 9"))["ok"].get<bool>());
  EXPECT_FALSE(json::parse(*SendControlCommand(config_.socket, "preview x"))["ok"].get<bool>());
  stop = true;
  loop.join();
}

TEST_F(RigEngineTest, AnUnpluggedCameraShowsInStatusAndTheEpochSaysWhoTookPart) {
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

TEST_F(RigEngineTest, StillTriggerTakesOneEpochPerPose) {
  auto daemon = MakeDaemon(3, TriggerMode::kStill, /*calibrator=*/false);
  std::atomic<bool> stop{false};
  std::vector<std::string> ids;
  callbacks_.epoch_stored = [&](const std::string& id) {
    ids.push_back(id);
    if (!rig_.generator->MoveToNextPose()) stop = true;
  };
  std::thread watchdog([&] {
    for (int i = 0; i < 6000 && !stop; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    stop = true;
  });
  daemon->Run(stop);
  watchdog.join();
  EXPECT_EQ(ids, (std::vector<std::string>{"e0000", "e0001", "e0002"}));
}

// The small rig triggered every 20 ms, at most 2 epochs in flight, every
// frame's decoding held at `gate`.
DaemonSetup EveryFrameHeldAt(Gate& gate) {
  DaemonSetup setup;
  setup.rig = SmallRig();
  setup.trigger = TriggerMode::kInterval;
  setup.interval_s = 0.02;
  setup.max_pending_epochs = 2;
  setup.decoder = GatedDecoder(gate);
  return setup;
}

TEST_F(RigEngineTest, TheLoopKeepsServicingTheCamerasWhileAnEpochDecodes) {
  // Real-time mock cameras with 8 buffers each: a camera nobody dequeues from
  // drops every frame after its 8th. The decoder returns only once every
  // camera has delivered 3 x 8 more frames, which only a loop that goes on
  // servicing them while the epoch decodes can make happen.
  constexpr uint64_t kBuffers = 8, kMoreFrames = 3 * kBuffers;
  std::atomic<RigEngine*> daemon_seen{nullptr};
  std::atomic<bool> kept_servicing{false};
  std::atomic<int> calls{0};
  DaemonSetup setup;
  setup.rig = SmallRig();
  setup.rig.clock = capture::MockV4l2Io::Clock::kRealTime;
  setup.buffers = kBuffers;
  setup.decoder = [&, decode = MarkerFrameDecoder()](const capture::EpochFrame& frame,
                                                     const Field& field) {
    if (calls++ == 0) {
      RigEngine* daemon = daemon_seen.load();
      std::vector<uint64_t> start;
      for (const capture::CameraStats& s : daemon->camera_stats()) start.push_back(s.frames);
      kept_servicing = WaitFor(
          [&] {
            const auto now = daemon->camera_stats();
            for (size_t c = 0; c < start.size(); ++c) {
              if (now[c].frames < start[c] + kMoreFrames) return false;
            }
            return true;
          },
          std::chrono::seconds(300));
    }
    return decode(frame, field);
  };
  auto daemon = MakeDaemon(setup);
  daemon_seen = daemon.get();
  std::atomic<bool> stop{false};
  std::thread loop([&] { daemon->Run(stop); });
  const auto reply = SendControlCommand(config_.socket, "trigger", 60000);
  stop = true;
  loop.join();
  EXPECT_TRUE(kept_servicing) << "the cameras were not serviced while the epoch decoded";
  ASSERT_TRUE(reply.ok()) << reply.error();
  const json r = json::parse(*reply);
  EXPECT_EQ(r["epoch"], "e0000") << *reply;  // the reply still names the stored epoch
  EXPECT_EQ(r["cameras"], 3);
  const json s = json::parse(daemon->StatusJson());
  EXPECT_EQ(s["epochs"], 1);
  for (const json& cam : s["cameras"]) {
    EXPECT_EQ(cam["drops"], 0) << cam.dump();
    EXPECT_GE(cam["frames"].get<uint64_t>(), kMoreFrames) << cam.dump();
  }
}

TEST_F(RigEngineTest, IntervalTriggersBeyondTheBoundAreSkippedCountedAndNothingIsLost) {
  Gate gate;
  std::vector<std::string> ids;
  auto daemon = MakeDaemon(EveryFrameHeldAt(gate));
  callbacks_.epoch_stored = [&](const std::string& id) { ids.push_back(id); };
  std::atomic<bool> stop{false};
  std::thread loop([&] { daemon->Run(stop); });
  // While both epochs in flight are held, further triggers are skipped.
  const bool skipping = WaitFor(
      [&] { return json::parse(daemon->StatusJson())["epochs_skipped_busy"].get<int>() >= 3; });
  const json busy = json::parse(daemon->StatusJson());
  gate.Open();
  const bool storing = WaitFor([&] { return daemon->store()->stored() >= 4; });
  stop = true;
  loop.join();
  ASSERT_TRUE(skipping) << busy.dump();
  ASSERT_TRUE(storing);
  EXPECT_EQ(busy["epochs_in_flight"], 2) << busy.dump();
  EXPECT_LE(busy["epochs_captured"].get<int>(), 2) << busy.dump();
  EXPECT_EQ(busy["max_pending_epochs"], 2);

  // Every epoch taken was stored, in order, and the observer saw each once.
  const json s = json::parse(daemon->StatusJson());
  EXPECT_EQ(s["epochs"], s["epochs_captured"]) << s.dump();
  EXPECT_EQ(s["epochs_in_flight"], 0);
  EXPECT_GE(s["epochs_skipped_busy"].get<int>(), 3);
  const int stored = s["epochs"].get<int>();
  ASSERT_EQ(ids.size(), static_cast<size_t>(stored));
  for (int i = 0; i < stored; ++i) {
    EXPECT_EQ(ids[static_cast<size_t>(i)], fmt::format("e{:04d}", i));
  }
  const auto session = ReadSession(daemon->store()->session_dir());
  ASSERT_TRUE(session.ok()) << session.error();
  EXPECT_EQ(session->epochs.size(), static_cast<size_t>(stored));
}

TEST_F(RigEngineTest, StoppingWhileEpochsDecodeFinishesThemWhole) {
  Gate gate;
  std::vector<std::string> ids;
  auto daemon = MakeDaemon(EveryFrameHeldAt(gate));
  callbacks_.epoch_stored = [&](const std::string& id) { ids.push_back(id); };
  std::atomic<bool> stop{false};
  int returned = -1;
  std::thread loop([&] { returned = daemon->Run(stop); });
  const bool held = WaitFor(
      [&] { return json::parse(daemon->StatusJson())["epochs_in_flight"].get<int>() == 2; });
  stop = true;  // SIGTERM
  const bool stopping = WaitFor([&] { return daemon->status().state == "stopping"; });
  EXPECT_EQ(daemon->store()->stored(), 0);
  gate.Open();
  loop.join();
  daemon->Shutdown();
  ASSERT_TRUE(held);
  ASSERT_TRUE(stopping);
  EXPECT_EQ(returned, 2);
  EXPECT_EQ(ids, (std::vector<std::string>{"e0000", "e0001"}));
  EXPECT_EQ(daemon->status().state, "stopped");
  // On disk: the two epochs, whole, and nothing else (no temporaries).
  std::set<std::string> entries;
  for (const auto& entry : fs::directory_iterator(daemon->store()->session_dir())) {
    entries.insert(entry.path().filename().string());
  }
  EXPECT_EQ(entries, (std::set<std::string>{"e0000", "e0001"}));
  const auto session = ReadSession(daemon->store()->session_dir());
  ASSERT_TRUE(session.ok()) << session.error();
  ASSERT_EQ(session->epochs.size(), 2u);
  for (const Epoch& epoch : session->epochs) {
    EXPECT_TRUE(epoch.has_metadata);
    EXPECT_EQ(epoch.images.size(), 3u) << epoch.id;
    for (const EpochImage& image : epoch.images) EXPECT_TRUE(LoadEpochImage(image).ok());
  }
}

TEST_F(RigEngineTest, ACalibrationRequestCoversTheEpochsStillDecoding) {
  Gate gate;
  std::atomic<int> seen{-1};
  DaemonSetup setup;
  setup.rig = SmallRig();
  setup.decoder = GatedDecoder(gate);
  setup.calibrator = [&](const std::vector<fs::path>& sessions,
                         const fs::path& result) -> Expected<CalibrationOutcome> {
    const auto session = ReadSession(sessions.at(0));
    seen = session.ok() ? static_cast<int>(session->epochs.size()) : 0;
    return CalibrationOutcome{result, 0.1, "counted"};
  };
  auto daemon = MakeDaemon(setup);
  ASSERT_TRUE(daemon->TriggerEpoch("request").ok());
  ASSERT_TRUE(daemon->TriggerEpoch("request").ok());
  const auto refused = daemon->TriggerEpoch("request");
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error_code(), EBUSY);
  EXPECT_EQ(refused.error(),
            "request trigger skipped: 2 epochs are still being decoded (max_pending_epochs 2); "
            "1 skipped so far");
  EXPECT_EQ(json::parse(daemon->StatusJson())["epochs_skipped_busy"], 1);

  ASSERT_TRUE(daemon->RequestCalibration());
  EXPECT_EQ(daemon->status().calibration_message, "waiting for 2 epochs still being decoded");
  gate.Open();
  daemon->WaitForCalibration();
  EXPECT_EQ(seen, 2);
  EXPECT_EQ(daemon->status().calibration_state, "done");
  EXPECT_EQ(daemon->store()->stored(), 2);
}

}  // namespace
}  // namespace rigcal::engine
