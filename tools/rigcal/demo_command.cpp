// SPDX-License-Identifier: Apache-2.0
// `rigcal demo`: the embedded default, rigcald end to end on the virtual rig
// (engine/demo/demo.h).

#include <signal.h>
#include <stdlib.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <ostream>

#include "engine/demo/demo.h"
#include "tools/rigcal/command.h"
#include "tools/rigcal/web_command.h"
#include "web/command_source.h"

namespace rigcal::cli {

int RunDemoCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Runs rigcald end to end on a virtual rig: mock V4L2 webcams serving MJPEG renders of a "
      "simulated multi-plane field. The rig is carried through its stations and headings, the "
      "still trigger takes an epoch at each, markers are decoded on the device, epochs stored, "
      "and the on-board calibration (method B) runs at the end.",
      "demo");
  std::string out;
  int cameras = 8, width = 1920, height = 1080, poses = 12;
  unsigned seed = 1;
  app.add_option("--out", out, "working directory (default: a new temporary directory)");
  app.add_option("--cameras", cameras, "cameras in the ring")
      ->capture_default_str()
      ->check(CLI::Range(2, 64));
  app.add_option("--width", width, "image width, px (the field of view stays ~60°)")
      ->capture_default_str()
      ->check(CLI::Range(320, 8192));
  app.add_option("--height", height, "image height, px")
      ->capture_default_str()
      ->check(CLI::Range(240, 8192));
  app.add_option("--poses", poses, "poses of the rig (stations x 4 headings)")
      ->capture_default_str()
      ->check(CLI::Range(2, 1000));
  app.add_option("--seed", seed, "seed of the simulation")->capture_default_str();
  std::string web_address, web_token;
  app.add_option("--web", web_address,
                 "serve the field page on HOST:PORT while the demo runs, and after it until "
                 "Ctrl-C (e.g. 127.0.0.1:8080; loopback unless --web-token; default: no page)");
  app.add_option("--web-token", web_token,
                 "a secret every request to the page must carry (default: none)");
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;

  engine::DemoOptions options;
  if (out.empty()) {
    std::string pattern = (std::filesystem::temp_directory_path() / "rigcal-demo-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) {
      io.err << "rigcal demo: cannot create a directory in "
             << std::filesystem::temp_directory_path().string() << '\n';
      return kExitFailed;
    }
    out = pattern;
  }
  options.dir = out;
  options.rig = engine::ScaledVirtualRig(cameras, width, height, poses, seed);
  std::unique_ptr<web::CommandFieldSource> source;
  std::unique_ptr<web::FieldWebServer> page;
  sigset_t stop_signals;
  sigemptyset(&stop_signals);
  sigaddset(&stop_signals, SIGINT);
  sigaddset(&stop_signals, SIGTERM);
  std::string web_error;
  if (!web_address.empty()) {
    // Taken by sigwait below: blocked before the demo's threads start.
    pthread_sigmask(SIG_BLOCK, &stop_signals, nullptr);
    options.attach = [&](engine::RigEngine& rigcald, bool finished) {
      if (!finished) {
        source = std::make_unique<web::CommandFieldSource>(
            [&rigcald](const std::string& command) -> Expected<std::string> {
              return rigcald.HandleCommand(command);
            });
        auto served = ServeFieldPage(web_address, web_token, source.get());
        if (!served.ok()) {
          web_error = served.error();
          return;
        }
        page = std::move(*served);
        io.out << "field page: " << page->url() << std::endl;
      } else if (page) {
        io.out << "the calibration is written; the page stays up until Ctrl-C" << std::endl;
        int signal = 0;
        sigwait(&stop_signals, &signal);
        page.reset();
      }
    };
  }
  const auto report = engine::RunDemo(options, io.out);
  if (!web_error.empty()) io.err << "rigcal demo: " << web_error << '\n';
  if (!report.ok()) {
    io.err << "rigcal demo: " << report.error() << '\n';
    return kExitFailed;
  }
  io.out << '\n' << report->summary << '\n';
  // What the numbers mean: the result against the virtual rig's truth.
  const auto comparison = CompareResultWithTruthFile(report->result, report->truth, 0.0, nullptr);
  if (!comparison.ok()) {
    io.err << "rigcal demo: " << comparison.error() << '\n';
    return kExitFailed;
  }
  io.out << *comparison << '\n'
         << "epochs:      " << report->session.string() << " (" << report->epochs << ")\n"
         << "calibration: " << report->result.string() << '\n'
         << "truth:       " << report->truth.string() << " (rigcal compare "
         << report->result.string() << ' ' << report->truth.string() << ")\n";
  return kExitOk;
}

}  // namespace rigcal::cli
