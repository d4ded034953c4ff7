// SPDX-License-Identifier: Apache-2.0
// `rigcal capture --virtual`: the field capture runs rigcald's pipeline on
// the virtual rig and leaves a session of whole epochs, with a live line per
// camera and a progress bar on the way.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "calib/epoch/epoch.h"
#include "calib/result/result.h"
#include "tests/calib/export/consumer_readers.h"
#include "tests/testing/test_directory.h"
#include "tests/tools/rigcal/run_rigcal.h"
#include "util/atomic_file.h"

namespace rigcal::cli {
namespace {

namespace fs = std::filesystem;

class FieldCaptureCommand : public ::testing::Test {
 protected:
  // The command's control socket lives here (TestDirectory's names are short).
  testing::TestDirectory tmp_{"fc"};
  const fs::path dir_ = tmp_.path();
};

TEST_F(FieldCaptureCommand, VirtualRigGivesASessionOfWholeEpochsAndALiveLinePerCamera) {
  // A small rig: 3 cameras of 640x360, whose markers are mostly too small
  // to read (about 20 px across).
  const CliRun r = Rigcal({"capture", "--virtual", "--cameras", "3", "--width", "640", "--height",
                           "360", "--epochs", "2", "--out", dir_.string()});
  ASSERT_EQ(r.status, kExitOk) << r.err << r.out;

  // The session: exactly two epochs, whole, that the reader of docs/formats.md takes.
  const fs::path sessions = dir_ / "sessions";
  std::vector<fs::path> session_dirs;
  for (const auto& entry : fs::directory_iterator(sessions)) session_dirs.push_back(entry.path());
  ASSERT_EQ(session_dirs.size(), 1u);
  std::set<std::string> entries;
  for (const auto& entry : fs::directory_iterator(session_dirs[0])) {
    entries.insert(entry.path().filename().string());
  }
  EXPECT_EQ(entries, (std::set<std::string>{"e0000", "e0001"}));  // no temporaries left
  const auto session = ReadSession(session_dirs[0]);
  ASSERT_TRUE(session.ok()) << session.error();
  ASSERT_EQ(session->epochs.size(), 2u);
  for (const Epoch& epoch : session->epochs) {
    EXPECT_TRUE(epoch.has_metadata) << epoch.id;
    ASSERT_EQ(epoch.images.size(), 3u) << epoch.id;
    for (const EpochImage& image : epoch.images) {
      EXPECT_EQ(image.width, 640);
      EXPECT_EQ(image.height, 360);
      EXPECT_TRUE(image.timestamp_ns.has_value());
      const auto pixels = LoadEpochImage(image);
      EXPECT_TRUE(pixels.ok()) << pixels.error();
    }
  }

  // What it printed: where it captures, a line per camera after each epoch,
  // the progress bar up to the target, and where the epochs are.
  EXPECT_NE(r.out.find("capturing 2 epochs into " + session_dirs[0].string()), std::string::npos)
      << r.out;
  int markers = 0;
  for (int cam = 0; cam < 3; ++cam) {
    const std::regex line("cam" + std::to_string(cam) +
                          R"( +(aim|ok|enough) +labelled +(\d+)/6  coverage +\d+% )");
    std::smatch m;
    std::string::const_iterator from = r.out.cbegin();
    int lines = 0;
    while (std::regex_search(from, r.out.cend(), m, line)) {
      ++lines;
      markers += std::stoi(m[2]);
      from = m.suffix().first;
    }
    // After each epoch, and every 5 s (a slow machine).
    EXPECT_GE(lines, 2) << "cam" << cam << " after each epoch:\n" << r.out;
  }
  EXPECT_GT(markers, 0) << r.out;
  EXPECT_NE(r.out.find("[##########----------] 1/2 epochs"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("[####################] 2/2 epochs"), std::string::npos) << r.out;
  // Piped: no escape codes.
  EXPECT_EQ(r.out.find('\x1b'), std::string::npos);
  EXPECT_NE(r.out.find("2 epochs stored in " + session_dirs[0].string()), std::string::npos)
      << r.out;
  EXPECT_TRUE(fs::is_regular_file(dir_ / "field.csv"));
  // It says that the markers are too small, and from what size they are read.
  EXPECT_NE(r.err.find("rigcal capture: warning: camera "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("seen but too small to read"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("coded markers are read from"), std::string::npos) << r.err;
}

// --until-enough ends the capture at the first stored epoch after which
// every camera is "enough" (its counts, and the precision the capture's own
// calibration found: about 7 epochs here); --epochs stays the most it takes
// (40: room for a loaded machine, where the judging lags the capture). At
// the end it says so, and gives the next command with the capture's own
// paths.
TEST_F(FieldCaptureCommand, UntilEnoughStopsWhenEveryCameraIsEnough) {
  const CliRun r = Rigcal({"capture", "--virtual", "--cameras", "3", "--width", "1280", "--height",
                           "720", "--epochs", "40", "--until-enough", "--enough-epochs", "2",
                           "--enough-coverage", "0.2", "--out", dir_.string()});
  ASSERT_EQ(r.status, kExitOk) << r.err << r.out;
  const std::regex stored(R"((\d+) epochs stored in )");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.out, m, stored)) << r.out;
  const int epochs = std::stoi(m[1]);
  EXPECT_GE(epochs, 2);
  EXPECT_LT(epochs, 40) << r.out;
  EXPECT_NE(r.out.find("every camera is enough: points, coverage and the precision"),
            std::string::npos)
      << r.out;
  // The judging calibration left its result where the capture calibrates.
  EXPECT_TRUE(fs::exists(dir_ / "calibration" / "result.json")) << r.out;
  EXPECT_EQ(r.out.find("not enough yet"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("next: rigcal calibrate --field " + (dir_ / "field.csv").string() +
                       " --sessions " + (dir_ / "sessions").string()),
            std::string::npos)
      << r.out;
  // The capture's last live block: every camera enough.
  const size_t block = r.out.rfind("rig ");
  ASSERT_NE(block, std::string::npos);
  EXPECT_EQ(r.out.compare(block, 10, "rig enough"), 0) << r.out.substr(block, 200);

  // Without it, the count decides, and each short camera is named with
  // what it lacks.
  const CliRun fixed =
      Rigcal({"capture", "--virtual", "--cameras", "3", "--width", "1280", "--height", "720",
              "--epochs", "2", "--out", (dir_ / "short").string()});
  ASSERT_EQ(fixed.status, kExitOk) << fixed.err << fixed.out;
  EXPECT_NE(fixed.out.find("not enough yet: camera "), std::string::npos) << fixed.out;
  const std::string unwrapped = std::regex_replace(fixed.out, std::regex("\n    "), " ");
  EXPECT_NE(unwrapped.find("more epochs in which it sees at least 6 labelled points"),
            std::string::npos)
      << fixed.out;
}

// The README's quick example, as it gives it: a capture on a small virtual
// rig, then `rigcal calibrate` on its session, which must succeed.
TEST_F(FieldCaptureCommand, ReadmeQuickExampleCalibrates) {
  const CliRun r = Rigcal({"capture", "--virtual", "--cameras", "3", "--width", "1280", "--height",
                           "720", "--epochs", "4", "--out", dir_.string()});
  ASSERT_EQ(r.status, kExitOk) << r.err << r.out;
  EXPECT_EQ(r.err.find("too small to read"), std::string::npos) << r.err;
  std::vector<fs::path> sessions;
  for (const auto& entry : fs::directory_iterator(dir_ / "sessions")) {
    sessions.push_back(entry.path());
  }
  ASSERT_EQ(sessions.size(), 1u);
  // The folder of sessions, as the capture lays it out: each session one batch.
  const CliRun cal =
      Rigcal({"calibrate", "--field", (dir_ / "field.csv").string(), "--sessions",
              (dir_ / "sessions").string(), "--out", (dir_ / "result.json").string()});
  ASSERT_EQ(cal.status, kExitOk) << cal.err << cal.out;
  EXPECT_NE(
      cal.out.find("a folder of 1 session(s), each one batch: " + sessions[0].filename().string()),
      std::string::npos)
      << cal.out;
  EXPECT_TRUE(fs::is_regular_file(dir_ / "result.json"));
  EXPECT_NE(cal.out.find("result written to"), std::string::npos) << cal.out;
}

// An interval shorter than an epoch's decoding keeps max_pending_epochs in
// flight; the session still holds exactly the epochs asked for.
TEST_F(FieldCaptureCommand, FastIntervalTriggerStoresExactlyTheEpochsAskedFor) {
  const CliRun r = Rigcal({"capture", "--virtual", "--cameras", "2", "--width", "320", "--height",
                           "180", "--trigger", "interval", "--interval", "0.01", "--epochs", "3",
                           "--out", dir_.string()});
  ASSERT_EQ(r.status, kExitOk) << r.err << r.out;
  std::vector<fs::path> session_dirs;
  for (const auto& entry : fs::directory_iterator(dir_ / "sessions")) {
    session_dirs.push_back(entry.path());
  }
  ASSERT_EQ(session_dirs.size(), 1u);
  std::set<std::string> entries;
  for (const auto& entry : fs::directory_iterator(session_dirs[0])) {
    entries.insert(entry.path().filename().string());
  }
  EXPECT_EQ(entries, (std::set<std::string>{"e0000", "e0001", "e0002"}));
  EXPECT_NE(r.out.find("3 epochs stored in "), std::string::npos) << r.out;
}

// `rigcal status` against a capture's socket names the capture and the
// target it was given; `rigcal trigger` takes its epochs.
TEST_F(FieldCaptureCommand, StatusNamesTheCaptureAndItsTarget) {
  CliRun capture{-1, "", ""};
  std::thread run([&] {
    capture = Rigcal({"capture", "--virtual", "--cameras", "2", "--width", "320", "--height", "180",
                      "--trigger", "manual", "--epochs", "3", "--out", dir_.string()});
  });
  const std::string socket = (dir_ / ".rigcal-capture.sock").string();
  CliRun status{-1, "", ""};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (std::chrono::steady_clock::now() < deadline) {
    status = Rigcal({"status", "--socket", socket});
    if (status.status == kExitOk) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_EQ(status.status, kExitOk) << status.err;
  EXPECT_NE(status.out.find("rigcal capture (pid " + std::to_string(::getpid()) + ", " + socket),
            std::string::npos)
      << status.out;
  EXPECT_NE(status.out.find("epochs 0 stored of 3"), std::string::npos) << status.out;
  for (int i = 0; i < 3; ++i) {
    const CliRun trigger = Rigcal({"trigger", "--socket", socket});
    EXPECT_EQ(trigger.status, kExitOk) << trigger.err;
  }
  run.join();
  EXPECT_EQ(capture.status, kExitOk) << capture.err << capture.out;
  EXPECT_NE(capture.out.find("3 epochs stored in "), std::string::npos) << capture.out;
}

TEST_F(FieldCaptureCommand, RigSizeOptionsAreForTheVirtualRigOnly) {
  const CliRun r =
      Rigcal({"capture", "--config", (dir_ / "rigcald.conf").string(), "--cameras", "3"});
  EXPECT_EQ(r.status, kExitUsage);
  EXPECT_NE(r.err.find("--cameras, --width and --height are for --virtual"), std::string::npos)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

// --calibrate --export writes the exports beside result.json, as the
// daemon's [calibration] exports do; the consumers' readers take them.
TEST_F(FieldCaptureCommand, CalibrateWritesTheExportsBesideTheResult) {
  const CliRun r =
      Rigcal({"capture", "--virtual", "--cameras", "3", "--width", "960", "--height", "540",
              "--epochs", "4", "--out", dir_.string(), "--calibrate", "--export", "opencv,kalibr"});
  ASSERT_EQ(r.status, kExitOk) << r.err << r.out;
  const fs::path calibration = dir_ / "calibration";
  const auto result = ReadCalibrationResult(calibration / "result.json");
  ASSERT_TRUE(result.ok()) << result.error();
  EXPECT_NE(r.out.find("export opencv: " + (calibration / "opencv.yaml").string()),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("export kalibr: " + (calibration / "camchain.yaml").string()),
            std::string::npos)
      << r.out;
  const auto opencv = testing::ReadOpenCv(calibration / "opencv.yaml");
  const auto kalibr = testing::ReadKalibr(calibration / "camchain.yaml", result->master);
  for (const auto* consumer : {&opencv, &kalibr}) {
    ASSERT_EQ(consumer->size(), result->cameras.size());
    for (const testing::CameraErrors& e : testing::Measure(*result, *consumer)) {
      EXPECT_LT(e.max_px, 0.5);  // the fits' own bounds: tests/engine, tests/calib/export
      EXPECT_LE(e.max_mm, 1e-6);
    }
  }
  EXPECT_FALSE(fs::exists(calibration / "rig_config.json"));  // only what was asked for
}

TEST_F(FieldCaptureCommand, ExportIsCheckedBeforeCapturing) {
  const CliRun bad = Rigcal({"capture", "--virtual", "--epochs", "1", "--out", dir_.string(),
                             "--calibrate", "--export", "opencv,colmpa"});
  EXPECT_EQ(bad.status, kExitUsage);
  EXPECT_EQ(bad.err,
            "rigcal capture: --export 'opencv,colmpa': 'colmpa' is not an export format (opencv, "
            "ros, kalibr, colmap, mrcal)\n");
  const CliRun alone =
      Rigcal({"capture", "--virtual", "--epochs", "1", "--out", dir_.string(), "--export", "ros"});
  EXPECT_EQ(alone.status, kExitUsage);
  EXPECT_EQ(alone.err, "rigcal capture: --export is for --calibrate\n");
  EXPECT_FALSE(fs::exists(dir_ / "sessions"));
}

// Issue 29, 7: a --web the page would refuse was said only after the rig had
// started, leaving a session and field.csv.
TEST_F(FieldCaptureCommand, WebIsCheckedBeforeTheRigIsOpened) {
  for (const auto& [web, expected] : std::vector<std::pair<std::string, std::string>>{
           {"0.0.0.0:8080", "is not a loopback address"}, {"nonsense", "want HOST:PORT"}}) {
    const CliRun r =
        Rigcal({"capture", "--virtual", "--epochs", "1", "--out", dir_.string(), "--web", web});
    EXPECT_EQ(r.status, kExitUsage);
    EXPECT_NE(r.err.find("rigcal capture: --web " + web + ": "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(expected), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "sessions"));
    EXPECT_FALSE(fs::exists(dir_ / "field.csv"));
  }
}

// Issue 29, item 2: the virtual rig writes its field.csv into --out only
// where no other field is: one there already is left as it was.
TEST_F(FieldCaptureCommand, AnotherFieldFileInOutIsNotReplaced) {
  std::ofstream(dir_ / "field.csv") << "code,kind,internal,x_mm,y_mm,z_mm\n0000,common,,0,0,0\n";
  const auto before = ReadFile(dir_ / "field.csv");
  ASSERT_TRUE(before.ok());
  const CliRun r = Rigcal({"capture", "--virtual", "--cameras", "2", "--width", "640", "--height",
                           "360", "--epochs", "1", "--out", dir_.string()});
  EXPECT_EQ(r.status, kExitFailed) << r.out;
  EXPECT_NE(r.err.find("field.csv: exists and holds another field"), std::string::npos) << r.err;
  EXPECT_EQ(*ReadFile(dir_ / "field.csv"), *before);
}

}  // namespace
}  // namespace rigcal::cli
