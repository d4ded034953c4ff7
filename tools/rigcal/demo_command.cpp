// `rigcal demo`: the embedded default, rigcald end to end on the virtual rig
// (tools/demo/demo.h).

#include <stdlib.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <ostream>

#include "tools/demo/demo.h"
#include "tools/rigcal/command.h"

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
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;

  demo::DemoOptions options;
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
  options.rig = virtual_rig::ScaledVirtualRig(cameras, width, height, poses, seed);
  const auto report = demo::RunDemo(options, io.out);
  if (!report.ok()) {
    io.err << "rigcal demo: " << report.error() << '\n';
    return kExitFailed;
  }
  io.out << '\n'
         << report->summary << '\n'
         << "epochs:      " << report->session.string() << " (" << report->epochs << ")\n"
         << "calibration: " << report->result.string() << '\n';
  return kExitOk;
}

}  // namespace rigcal::cli
