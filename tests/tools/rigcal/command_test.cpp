// SPDX-License-Identifier: Apache-2.0
#include "tools/rigcal/command.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <unistd.h>

#include "tests/tools/rigcal/run_rigcal.h"

namespace rigcal::cli {
namespace {

TEST(Rigcal, VersionPrintsTheProjectVersion) {
  const CliRun r = Rigcal({"--version"});
  EXPECT_EQ(r.status, 0);
  EXPECT_EQ(r.out.rfind("rigcal ", 0), 0u);
  EXPECT_NE(r.out.find('.'), std::string::npos);
}

TEST(Rigcal, HelpListsEveryCommand) {
  const CliRun r = Rigcal({"--help"});
  EXPECT_EQ(r.status, 0);
  for (const Command& c : Commands()) EXPECT_NE(r.out.find(c.name), std::string::npos) << c.name;
}

TEST(Rigcal, EveryCommandHasHelp) {
  for (const Command& c : Commands()) {
    const CliRun r = Rigcal({std::string(c.name), "--help"});
    EXPECT_EQ(r.status, 0) << c.name;
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << c.name << ": " << r.out;
    EXPECT_TRUE(r.err.empty()) << c.name;
  }
}

// A variant is a table entry of its own, chosen by its flag: listed in the
// usage, its own --help, and the plain command without the flag.
TEST(Rigcal, AVariantIsChosenByItsFlag) {
  const CliRun usage = Rigcal({"--help"});
  EXPECT_NE(usage.out.find("  calibrate --daemon"), std::string::npos) << usage.out;
  const CliRun daemon = Rigcal({"calibrate", "--daemon", "--help"});
  EXPECT_EQ(daemon.status, 0);
  EXPECT_NE(daemon.out.find("calibrate --daemon"), std::string::npos) << daemon.out;
  EXPECT_EQ(daemon.out.find("--field"), std::string::npos) << daemon.out;
  const CliRun plain = Rigcal({"calibrate", "--help"});
  EXPECT_NE(plain.out.find("--field"), std::string::npos) << plain.out;
}

TEST(Rigcal, UnknownCommandIsAUsageError) {
  const CliRun r = Rigcal({"frobnicate"});
  EXPECT_EQ(r.status, kExitUsage);
  EXPECT_NE(r.err.find("frobnicate"), std::string::npos);
}

TEST(Rigcal, BadOptionIsOneLineOnStderr) {
  const CliRun r = Rigcal({"field", "--no-such-option", "x.csv"});
  EXPECT_EQ(r.status, kExitUsage);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
}

TEST(FieldCommand, SummarisesAGoodFileAndRejectsABadOne) {
  const auto dir = std::filesystem::temp_directory_path() / "rigcal_field_command_test";
  std::filesystem::create_directories(dir);
  {
    std::ofstream(dir / "good.csv") << "code,kind,internal,x_mm,y_mm,z_mm\n"
                                       "0101,coded,5,,,\n"
                                       "0102,common,,0,100,0\n";
    std::ofstream(dir / "bad.csv") << "code,kind,x_mm,y_mm,z_mm\n0102,common,0,abc,0\n";
  }
  CliRun r = Rigcal({"field", (dir / "good.csv").string()});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("2 markers, 1 coded, 1 common"), std::string::npos) << r.out;

  r = Rigcal({"field", (dir / "bad.csv").string()});
  EXPECT_EQ(r.status, kExitFailed);
  EXPECT_NE(r.err.find("bad.csv:2:"), std::string::npos) << r.err;
  std::filesystem::remove_all(dir);
}

// Issue 29, 8-10: counts and sizes are bounded before anything is allocated,
// values out of range are refused rather than turned into defaults, and the
// message is one short line (CLI11's own printed DBL_MAX in 309 digits).
TEST(Rigcal, OptionsOutOfRangeAreOneShortLine) {
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / ("rigcal_ranges_" + std::to_string(getpid()));
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"calibrate", "--field", "f.csv", "--sessions", "s", "--out", "r.json", "--threads", "0"},
       "--threads: 0 is not 1 to 256"},
      {{"calibrate", "--field", "f.csv", "--sessions", "s", "--out", "r.json", "--max-image-pixels",
        "0"},
       "--max-image-pixels: 0 is not 1 to 1e+12"},
      {{"calibrate", "--field", "f.csv", "--sessions", "s", "--out", "r.json", "--pixel-size-mm",
        "-1"},
       "--pixel-size-mm: -1 is not above 0 and up to 1"},
      {{"report", "r.json", "--out", "r.html", "--uncertainty-distance-mm", "0"},
       "--uncertainty-distance-mm: 0 is not above 0"},
      {{"target", "common", "--count", "100000000", "--pdf", (out / "c.pdf").string()},
       "--count: 100000000 is not 0 to 10000"},
      {{"simulate", "--out", out.string(), "--cameras", "5000"}, "--cameras: 5000 is not 1 to 64"},
      {{"simulate", "--out", out.string(), "--width", "100000"},
       "--width: 100000 is not 16 to 16384"},
      {{"simulate", "--out", out.string(), "--width", "16000", "--height", "16000"},
       "256 megapixels an image, more than the 100"},
      {{"capture", "--virtual", "--out", out.string(), "--interval", "-1"},
       "--interval: -1 is not above 0"},
      {{"capture", "--virtual", "--out", out.string(), "--interval", "0"},
       "--interval: 0 is not above 0"},
      {{"capture", "--virtual", "--out", out.string(), "--still", "-1"},
       "--still: -1 is not above 0"},
      {{"capture", "--virtual", "--out", out.string(), "--interval", "nan"},
       "--interval: nan is not a number"},
  };
  for (const auto& [args, expected] : cases) {
    const CliRun r = Rigcal(args);
    EXPECT_NE(r.status, 0) << expected;
    EXPECT_NE(r.err.find(expected), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_LT(r.err.size(), 200u) << r.err;
  }
  EXPECT_FALSE(std::filesystem::exists(out));
}

}  // namespace
}  // namespace rigcal::cli

#include "engine/control_socket.h"

namespace rigcal::cli {
namespace {

TEST(DaemonCommands, StatusAndTriggerTalkToTheSocket) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("rigcal_cli_status_" + std::to_string(::getpid()) + ".sock");
  std::atomic<bool> pending{false}, calibrated{false};
  const auto daemon_result = std::filesystem::temp_directory_path() /
                             ("rigcal_cli_daemon_result_" + std::to_string(::getpid()) + ".json");
  std::ofstream(daemon_result) << "{\"format\": \"rigcal.calibration/1\"}";
  auto server = engine::ControlServer::Listen(path, [&](const std::string& command) {
    if (command == "status" && calibrated) {
      return R"({"ok":true,"state":"capturing","calibration":{"state":"done","sigma0_px":0.1,)"
             R"("result":")" +
             daemon_result.string() + R"("},"cameras":[]})";
    }
    if (command == "trigger" && pending) {
      return std::string(R"({"ok":true,"pending":true,"capture":4})");
    }
    if (command == "trigger") return std::string(R"({"ok":true,"epoch":"e0003","cameras":8})");
    if (command == "calibrate") return std::string(R"({"ok":true,"state":"running"})");
    return std::string(
        R"({"ok":true,"state":"capturing","trigger":"still","session":"s1","epochs":3,)"
        R"("epochs_in_flight":1,"epochs_skipped_busy":2,)"
        R"("target_epochs":40,"cameras":[{"index":0,"state":"streaming","fps":29.97,)"
        R"("drops":1,"errors":0,"markers":93,"coded":5,"coverage":0.4236,"id":"usb-0:1.1"},)"
        R"({"index":1,"state":"lost","fps":0,"drops":0,"errors":2,"markers":0,"coded":0,"id":"usb-0:1.2"}]})");
  });
  ASSERT_TRUE(server.ok()) << server.error();
  CliRun r = Rigcal({"status", "--socket", path.string()});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("epochs 3 stored of 40, 1 decoding, 2 triggers skipped (busy)"),
            std::string::npos)
      << r.out;
  EXPECT_NE(r.out.find("streaming"), std::string::npos);
  EXPECT_NE(r.out.find("lost"), std::string::npos);
  EXPECT_NE(r.out.find("30.0"), std::string::npos);
  EXPECT_NE(r.out.find("cover"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  42% "), std::string::npos) << r.out;
  r = Rigcal({"trigger", "--socket", path.string()});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("epoch e0003 captured with 8 cameras"), std::string::npos) << r.out;
  pending = true;  // the epoch was taken and is still decoding when the daemon answers
  r = Rigcal({"trigger", "--socket", path.string()});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("epoch captured (capture 4), still being decoded; 'rigcal status' shows "
                       "when it is stored"),
            std::string::npos)
      << r.out;
  r = Rigcal({"calibrate", "--daemon", "--socket", path.string()});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("rigcald is calibrating"), std::string::npos) << r.out;
  // With --out: waits for the calibration and copies the result.
  calibrated = true;
  const auto copy = daemon_result.string() + ".copy";
  r = Rigcal({"calibrate", "--daemon", "--socket", path.string(), "--out", copy});
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_NE(r.out.find("result written to " + copy), std::string::npos) << r.out;
  std::ifstream in(copy);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}),
            "{\"format\": \"rigcal.calibration/1\"}");
  std::filesystem::remove(daemon_result);
  std::filesystem::remove(copy);
}

TEST(DaemonCommands, NoDaemonIsOneClearLine) {
  const CliRun r = Rigcal({"status", "--socket", "/nonexistent/rigcal.sock"});
  EXPECT_EQ(r.status, kExitFailed);
  EXPECT_NE(r.err.find("rigcald is not running"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
}

}  // namespace
}  // namespace rigcal::cli
