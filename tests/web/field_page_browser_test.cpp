// SPDX-License-Identifier: Apache-2.0
// The field page in a real browser (Debian's headless Chromium) against the
// virtual rig: rigcald's engine in this process, the page served as
// `rigcal capture --web` serves it. The thumbnails load, the counts are
// there before any epoch, "Take epoch" stores one, and after a full capture
// the rig's verdict is "enough". A screenshot is left in the build tree
// (field_page.png; the README's is one of these).
//
// Waits are generous (a loaded 2-core machine); each is a bound, never a
// pause: the test goes on as soon as the page shows what it waits for.

#include <gtest/gtest.h>

#include <chrono>

#include <atomic>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "engine/rig_engine.h"
#include "engine/virtual_rig/virtual_rig.h"
#include "tests/testing/headless_chromium.h"
#include "tests/testing/test_directory.h"
#include "web/command_source.h"
#include "web/field_web_server.h"

namespace rigcal::web {
namespace {

using testing::HeadlessChromium;

constexpr int kCameras = 3;
constexpr int kEpochs = 6;
constexpr int kWaitMs = 120000;

TEST(FieldPageBrowserTest, ThumbnailsCountsTriggerAndVerdictInChromium) {
  if (!HeadlessChromium::Available()) GTEST_SKIP() << "/usr/bin/chromium is not installed";
  testing::TestDirectory dir("fpb");
  auto rig = engine::MakeVirtualRig(engine::ScaledVirtualRig(kCameras, 1280, 720, kEpochs, 1));
  ASSERT_TRUE(rig.ok()) << rig.error();
  ASSERT_TRUE(rig->generator->WaitUntilReady().ok());

  engine::DaemonConfig config;
  config.field = dir.path() / "field.csv";
  config.output = dir.path() / "sessions";
  config.calibration = dir.path() / "calibration";
  config.trigger = engine::TriggerMode::kManual;
  config.pixel_size_mm = rig->scene->rig.cameras.front().geometry.pixel_size_mm;
  // Six poses of three cameras: each camera sees 6 points in at least 4.
  config.live.enough_epochs = 3;
  engine::RigEngineOptions engine_options;
  engine_options.name = "rigcal capture";
  engine_options.epoch_limit = kEpochs;
  engine_options.control_socket = false;  // the page talks to the engine in-process
  engine::RigEngine daemon(config, rig->field, engine::MakeVirtualGrabber(*rig), nullptr,
                           engine_options);
  engine::RigEngineCallbacks callbacks;
  callbacks.epoch_stored = [&](const std::string&) { rig->generator->MoveToNextPose(); };
  daemon.AddObserver(&callbacks);
  ASSERT_TRUE(daemon.Start().ok());
  std::atomic<bool> stop{false};
  std::thread loop([&] { daemon.Run(stop); });
  struct Join {
    std::atomic<bool>& stop;
    std::thread& loop;
    ~Join() {
      stop = true;
      loop.join();
    }
  } join{stop, loop};

  CommandFieldSource source([&](const std::string& command) -> Expected<std::string> {
    return daemon.HandleCommand(command);
  });
  WebOptions options;
  options.port = 0;
  auto server = FieldWebServer::Start(options, &source);
  ASSERT_TRUE(server.ok()) << server.error();
  auto browser = HeadlessChromium::Launch(dir.path() / "profile", 1200, 820);
  ASSERT_TRUE(browser.ok()) << browser.error();
  HeadlessChromium& page = **browser;
  ASSERT_TRUE(page.Navigate((*server)->url()).ok());

  // Every camera's thumbnail loads, and its counts are there before any epoch.
  const std::string cards = "document.querySelectorAll('.camera')";
  ASSERT_TRUE(page.WaitFor(cards + ".length === " + std::to_string(kCameras), kWaitMs));
  ASSERT_TRUE(page.WaitFor(
      "[..." + cards + "].every(c => c.querySelector('.thumb').naturalWidth > 0)", kWaitMs));
  // Counts from the previews (every camera has one: its thumbnail loaded).
  ASSERT_TRUE(page.WaitFor(
      "[..." + cards +
          "].every(c => /^\\d+ \\/ 6$/.test(c.querySelector('.labelled')"
          ".textContent)) && [..." +
          cards + "].some(c => parseInt(c.querySelector('.labelled').textContent) > 0)",
      kWaitMs))
      << page.Evaluate("document.body.innerText")->dump();
  EXPECT_EQ(daemon.store()->stored(), 0);
  EXPECT_EQ(page.Evaluate("document.getElementById('epochs').textContent")->get<std::string>(),
            "epochs 0 of " + std::to_string(kEpochs));
  EXPECT_EQ(
      page.Evaluate("document.querySelector('.camera .verdict').textContent")->get<std::string>(),
      "ok");

  // "Take epoch" stores one; then the rest of the capture. A trigger the
  // daemon refuses for a documented, passing reason (decoders still full, or
  // no frames within the grab window: the sanitized build on a loaded
  // machine) says so in #action, and the operator clicks again; any other
  // reply fails the test.
  const std::string stored_n = "document.getElementById('epochs').textContent.startsWith('epochs ";
  const std::string refused = "document.getElementById('action').dataset.state === 'refused'";
  for (int n = 1; n <= kEpochs; ++n) {
    // The rig has reached its next pose: until the pose's renders are ready
    // the virtual cameras go on showing the last one (a loaded machine
    // renders slowly), and a second epoch of one pose leaves a camera short
    // of the views it needs to be enough. Frames queued before then are
    // let go by.
    ASSERT_TRUE(rig->generator->WaitUntilReady().ok());
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    for (int attempt = 1;; ++attempt) {
      ASSERT_TRUE(page.WaitFor("!document.getElementById('trigger').disabled", kWaitMs));
      ASSERT_TRUE(page.Evaluate("document.getElementById('trigger').click(), true").ok());
      const std::string stored = stored_n + std::to_string(n) + " ')";
      ASSERT_TRUE(page.WaitFor(stored + " || " + refused, kWaitMs))
          << page.Evaluate("document.body.innerText")->dump();
      if (page.Evaluate(stored)->get<bool>()) break;
      const std::string why =
          page.Evaluate("document.getElementById('action').textContent")->get<std::string>();
      std::printf("epoch %d, attempt %d: %s\n", n, attempt, why.c_str());
      ASSERT_TRUE(why.find("skipped") != std::string::npos ||
                  why.find("no epoch") != std::string::npos)
          << why;
      ASSERT_LT(attempt, 3) << why;
    }
    EXPECT_EQ(daemon.store()->stored(), n);
  }
  ASSERT_TRUE(
      page.WaitFor("document.getElementById('rig-verdict').textContent === 'enough'", kWaitMs))
      << page.Evaluate("document.body.innerText")->dump() << daemon.StatusJson();
  // The heat map shows stored observations.
  EXPECT_TRUE(page.Evaluate("parseInt(document.querySelector('.camera .coverage').textContent) > 0")
                  ->get<bool>());

  auto png = page.Screenshot();
  ASSERT_TRUE(png.ok()) << png.error();
  ASSERT_GT(png->size(), 1000u);
  EXPECT_EQ(png->substr(1, 3), "PNG");
  std::ofstream(std::string(RIGCAL_BINARY_DIR) + "/field_page.png", std::ios::binary) << *png;
}

}  // namespace
}  // namespace rigcal::web
