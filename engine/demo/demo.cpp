// SPDX-License-Identifier: Apache-2.0
#include "engine/demo/demo.h"

#include <fmt/format.h>

#include <atomic>
#include <chrono>
#include <nlohmann/json.hpp>
#include <ostream>
#include <thread>

#include "calib/field/field.h"
#include "calib/sim/dataset.h"
#include "engine/onboard_calibrator.h"
#include "engine/rig_engine.h"
#include "util/atomic_file.h"

namespace rigcal::engine {

Expected<DemoReport> RunDemo(const DemoOptions& options, std::ostream& out) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(options.dir, ec);
  if (ec) return MakeError(options.dir.string() + ": cannot create: " + ec.message());

  out << "virtual rig: rendering the simulated field for " << options.rig.scene.rig.num_cameras
      << " cameras...\n"
      << std::flush;
  auto rig = engine::MakeVirtualRig(options.rig);
  if (!rig.ok()) return rig.failure();
  if (Status st = rig->generator->WaitUntilReady(); !st.ok()) return st.failure();

  engine::DaemonConfig config;
  config.field = options.dir / "field.csv";
  config.output = options.dir / "sessions";
  config.calibration = options.dir / "calibration";
  config.socket = options.dir / "control.sock";
  config.trigger = engine::TriggerMode::kStill;
  config.still_s = options.still_s;
  config.calibrate_after = 0;  // started below once every pose is taken
  config.pixel_size_mm = rig->scene->rig.cameras.front().geometry.pixel_size_mm;
  for (size_t i = 0; i < rig->cameras.size(); ++i) {
    engine::CameraSettings cam;
    cam.index = static_cast<int>(i);
    cam.id = rig->cameras[i].id;
    cam.width = static_cast<int>(rig->cameras[i].width);
    cam.height = static_cast<int>(rig->cameras[i].height);
    config.cameras.push_back(cam);
  }
  if (Status st = WriteFieldFileOnce(config.field, rig->field); !st.ok()) return st.failure();
  // The virtual rig's truth, for `rigcal compare RESULT truth.json`.
  const fs::path truth = options.dir / "truth.json";
  const nlohmann::json truth_doc = {{"format", kTruthFormat},
                                    {"seed", options.rig.scene.seed},
                                    {"master", rig->scene->rig.master},
                                    {"cameras", TruthCameras(rig->scene->rig)}};
  if (Status st = WriteFileAtomically(truth, truth_doc.dump(1) + "\n"); !st.ok()) {
    return st.failure();
  }

  const size_t poses = rig->generator->pose_count();
  out << fmt::format(
             "rigcald: {} virtual webcams, {} poses ({} stations x headings), trigger "
             "still after {:.1f} s\n",
             rig->cameras.size(), poses, poses, options.still_s)
      << std::flush;

  engine::RigEngineOptions engine_options;
  engine_options.name = "rigcal demo";
  engine_options.epoch_limit = static_cast<int>(poses);  // the status's target
  engine::RigEngine rigcald(config, rig->field, engine::MakeVirtualGrabber(*rig),
                            engine::MakeOnBoardCalibrator(config), engine_options);
  engine::RigEngineCallbacks callbacks;
  rigcald.AddObserver(&callbacks);
  if (Status st = rigcald.Start(); !st.ok()) return st.failure();
  if (options.attach) options.attach(rigcald, /*finished=*/false);

  std::atomic<bool> stop{false};
  std::atomic<int> taken{0};
  callbacks.epoch_stored = [&](const std::string& id) {
    const int n = ++taken;
    if (options.live) {
      const nlohmann::json status = nlohmann::json::parse(rigcald.StatusJson());
      int markers = 0, coded = 0, cameras = 0;
      for (const auto& cam : status["cameras"]) {
        if (cam.value("last_epoch", "") != id) continue;
        ++cameras;
        markers += cam.value("markers", 0);
        coded += cam.value("stored_coded", 0);
      }
      out << fmt::format(
                 "  epoch {} [{:>2}/{}]: {} cameras, {} markers ({} coded) decoded on device\n", id,
                 n, poses, cameras, markers, coded)
          << std::flush;
    }
    // The operator carries the rig on to the next pose.
    if (!rig->generator->MoveToNextPose()) stop = true;
  };
  std::thread loop([&] { rigcald.Run(stop); });

  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int64_t>(options.timeout_s * 1000));
  while (!stop && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const bool timed_out = !stop;
  stop = true;
  loop.join();
  if (timed_out) {
    rigcald.Shutdown();
    return MakeError(fmt::format("demo: only {} of {} epochs within {:.0f} s", taken.load(), poses,
                                 options.timeout_s));
  }

  out << fmt::format("on-board calibration (method B) over {} epochs...\n", taken.load())
      << std::flush;
  rigcald.RequestCalibration();
  rigcald.WaitForCalibration();
  const engine::DaemonStatus status = rigcald.status();
  if (options.attach) options.attach(rigcald, /*finished=*/true);
  rigcald.Shutdown();
  if (!status.calibration) {
    return MakeError("demo: calibration failed: " + status.calibration_message);
  }
  DemoReport report;
  report.epochs = taken.load();
  report.session = rigcald.store()->session_dir();
  report.result = status.calibration->result;
  report.truth = truth;
  report.sigma0_px = status.calibration->sigma0_px;
  report.summary = status.calibration->summary;
  return report;
}

}  // namespace rigcal::engine
