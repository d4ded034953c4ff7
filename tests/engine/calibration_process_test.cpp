// SPDX-License-Identifier: Apache-2.0
#include "engine/calibration_process.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <thread>

namespace rigcal::engine {
namespace {

// A child made of /bin/sh: `script` runs with the appended
// "--result R -- SESSION..." as its positional parameters.
CalibrationProcess ShellChild(const std::string& script) {
  return CalibrationProcess("/bin/sh", "sh", {"-c", script, "rigcald"});
}

TEST(CalibrationProcess, AnAnswerRoundTripsThroughThePipe) {
  CalibrationOutcome outcome;
  outcome.result = "/var/lib/rigcal/calibration/result.json";
  outcome.report = "/var/lib/rigcal/calibration/report.html";
  outcome.sigma0_px = 0.0712;
  outcome.summary = "Method B (rig)\ncam 0 ...\n";
  outcome.exports = {"/var/lib/rigcal/calibration/opencv.yaml"};
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  EXPECT_EQ(WriteCalibrationAnswer(outcome, fds[1]), 0);
  ::close(fds[1]);
  std::string text(1 << 16, '\0');
  const ssize_t n = ::read(fds[0], text.data(), text.size());
  ::close(fds[0]);
  ASSERT_GT(n, 0);
  text.resize(static_cast<size_t>(n));
  EXPECT_EQ(text.back(), '\n');
  EXPECT_EQ(text.find('\n'), text.size() - 1) << "one line";
  auto parsed = ParseCalibrationAnswer(text);
  ASSERT_TRUE(parsed.ok()) << parsed.error();
  EXPECT_EQ(parsed->result, outcome.result);
  EXPECT_EQ(parsed->report, outcome.report);
  EXPECT_EQ(parsed->sigma0_px, outcome.sigma0_px);
  EXPECT_EQ(parsed->summary, outcome.summary);
  EXPECT_EQ(parsed->exports, outcome.exports);
}

TEST(CalibrationProcess, AnErrorRoundTripsWithItsCode) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  EXPECT_EQ(WriteCalibrationAnswer(MakeError("camera 3 never sees the field", 7), fds[1]), 1);
  ::close(fds[1]);
  char buffer[4096];
  const ssize_t n = ::read(fds[0], buffer, sizeof buffer);
  ::close(fds[0]);
  ASSERT_GT(n, 0);
  auto parsed = ParseCalibrationAnswer(std::string(buffer, static_cast<size_t>(n)));
  ASSERT_FALSE(parsed.ok());
  EXPECT_EQ(parsed.error(), "camera 3 never sees the field");
  EXPECT_EQ(parsed.error_code(), 7);
}

TEST(CalibrationProcess, RunsTheChildWithTheResultAndSessionsAndReadsItsAnswer) {
  // The child answers with what it was given, so the arguments are checked.
  CalibrationProcess child = ShellChild(
      R"(test "$1" = --result && test "$3" = -- || exit 9
printf '{"result":"%s","report":"%s","sigma0_px":0.5,"summary":"","exports":[]}\n' "$2" "$4")");
  auto outcome = child.Run({"/data/s1", "/data/s2"}, "/data/cal/result.json");
  ASSERT_TRUE(outcome.ok()) << outcome.error();
  EXPECT_EQ(outcome->result, "/data/cal/result.json");
  EXPECT_EQ(outcome->report, "/data/s1");
  EXPECT_EQ(outcome->sigma0_px, 0.5);
  EXPECT_GT(child.last_peak_rss_mb(), 0.0);
  EXPECT_EQ(outcome->peak_memory_mb, child.last_peak_rss_mb());
}

TEST(CalibrationProcess, TheChildsOwnErrorIsPassedOn) {
  CalibrationProcess child = ShellChild(R"(echo '{"error":"no epochs","code":0}'; exit 1)");
  auto outcome = child.Run({"/data/s1"}, "/data/result.json");
  ASSERT_FALSE(outcome.ok());
  EXPECT_EQ(outcome.error(), "no epochs");
}

TEST(CalibrationProcess, AChildThatDiesIsNamedBySignal) {
  CalibrationProcess child = ShellChild("kill -KILL $$");
  auto outcome = child.Run({"/data/s1"}, "/data/result.json");
  ASSERT_FALSE(outcome.ok());
  EXPECT_NE(outcome.error().find("killed by signal 9"), std::string::npos) << outcome.error();
}

TEST(CalibrationProcess, AChildThatExitsWithoutAnswerSaysSo) {
  CalibrationProcess child = ShellChild("exit 3");
  auto outcome = child.Run({"/data/s1"}, "/data/result.json");
  ASSERT_FALSE(outcome.ok());
  EXPECT_NE(outcome.error().find("exited with status 3 without an answer"), std::string::npos)
      << outcome.error();
}

TEST(CalibrationProcess, AGarbledAnswerIsAnError) {
  CalibrationProcess child = ShellChild("echo 'Segmentation fault'; exit 0");
  auto outcome = child.Run({"/data/s1"}, "/data/result.json");
  ASSERT_FALSE(outcome.ok());
  EXPECT_NE(outcome.error().find("not JSON"), std::string::npos) << outcome.error();
}

TEST(CalibrationProcess, CancelEndsARunningChildAndEveryLaterRun) {
  // The child would run for ten minutes; Cancel must end it, whenever it
  // comes (before the child started or while it runs).
  CalibrationProcess child = ShellChild("exec sleep 600");
  std::thread cancel([&child] {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    child.Cancel();
  });
  const auto start = std::chrono::steady_clock::now();
  auto outcome = child.Run({"/data/s1"}, "/data/result.json");
  cancel.join();
  ASSERT_FALSE(outcome.ok());
  EXPECT_NE(outcome.error().find("cancelled"), std::string::npos) << outcome.error();
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(300));
  auto again = child.Run({"/data/s1"}, "/data/result.json");
  ASSERT_FALSE(again.ok());
  EXPECT_NE(again.error().find("cancelled"), std::string::npos) << again.error();
}

TEST(CalibrationProcess, AMissingExecutableIsAnError) {
  CalibrationProcess child("/nonexistent/rigcald", "rigcald", {});
  auto outcome = child.Run({"/data/s1"}, "/data/result.json");
  ASSERT_FALSE(outcome.ok());
  EXPECT_NE(outcome.error().find("/nonexistent/rigcald"), std::string::npos) << outcome.error();
}

}  // namespace
}  // namespace rigcal::engine
