// rigcald: the rig computer's daemon (see engine/rig_engine.h).
//
//   rigcald --config /etc/rigcal/rigcald.conf    # the service (systemd/rigcald.service)
//
// SIGTERM and SIGINT stop it (the epoch being written is finished or not
// visible at all); SIGHUP reloads the config file.

#include <signal.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <iostream>

#include "calib/field/field.h"
#include "capture/v4l2_io.h"
#include "engine/camera_setup.h"
#include "engine/config.h"
#include "engine/onboard_calibrator.h"
#include "engine/rig_engine.h"
#include "engine/virtual_rig/virtual_rig.h"
#include "tools/rigcald/systemd_notify.h"
#include "util/log.h"

namespace {

std::atomic<bool> g_stop{false};
std::atomic<bool> g_reload{false};

extern "C" void OnSignal(int signal) {
  if (signal == SIGHUP) {
    g_reload = true;
  } else {
    g_stop = true;
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app(
      "rigcald: synchronised capture, on-device marker decoding, crash-safe epoch "
      "storage and on-board calibration of a multi-camera rig.",
      "rigcald");
  std::string config_path = "/etc/rigcal/rigcald.conf";
  std::string log_level = "info";
  app.add_option("--config", config_path, "configuration file")->capture_default_str();
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error")
      ->capture_default_str();
  app.set_version_flag("--version", std::string("rigcald ") + RIGCAL_VERSION);
  CLI11_PARSE(app, argc, argv);
  if (!rigcal::SetLogLevel(log_level)) {
    std::cerr << "rigcald: unknown log level '" << log_level << "'\n";
    return 2;
  }

  try {
    auto config = rigcal::engine::ReadDaemonConfig(config_path);
    if (!config.ok()) {
      std::cerr << "rigcald: " << config.error() << '\n';
      return 1;
    }
    std::unique_ptr<rigcal::capture::MultiCamera> grabber;
    std::shared_ptr<rigcal::engine::SimulatedRigGenerator> virtual_rig;
    rigcal::Field field;
    if (config->virtual_rig) {
      // The embedded virtual rig: its generated field is the one to use.
      const rigcal::engine::VirtualRigConfig& v = *config->virtual_rig;
      auto options =
          rigcal::engine::ScaledVirtualRig(v.cameras, v.width, v.height, v.poses, v.seed);
      auto rig = rigcal::engine::MakeVirtualRig(options);
      if (!rig.ok()) {
        std::cerr << "rigcald: " << rig.error() << '\n';
        return 1;
      }
      if (auto st = rig->generator->WaitUntilReady(); !st.ok()) {
        std::cerr << "rigcald: " << st.error() << '\n';
        return 1;
      }
      if (auto st = rigcal::WriteFieldFile(config->field, rig->field); !st.ok()) {
        std::cerr << "rigcald: " << st.error() << '\n';
        return 1;
      }
      if (config->pixel_size_mm <= 0) {
        config->pixel_size_mm = rig->scene->rig.cameras.front().geometry.pixel_size_mm;
      }
      field = rig->field;
      virtual_rig = rig->generator;
      grabber = rigcal::engine::MakeVirtualGrabber(*rig);
    } else {
      auto read = rigcal::ReadFieldFile(config->field);
      if (!read.ok()) {
        std::cerr << "rigcald: " << read.error() << '\n';
        return 1;
      }
      field = std::move(*read);
      grabber = rigcal::engine::MakeGrabber(*config, rigcal::capture::KernelIo());
    }
    rigcal::engine::RigEngineOptions options;
    options.config_path = config_path;
    rigcal::engine::RigEngine daemon(*config, std::move(field), std::move(grabber),
                                     rigcal::engine::MakeOnBoardCalibrator(*config), options);
    rigcal::rigcald::SystemdObserver systemd;
    daemon.AddObserver(&systemd);
    rigcal::engine::RigEngineCallbacks carry_on;
    if (virtual_rig) {
      // The operator carries the virtual rig on after every epoch.
      carry_on.epoch_stored = [virtual_rig](const std::string&) { virtual_rig->MoveToNextPose(); };
      daemon.AddObserver(&carry_on);
    }
    if (auto st = daemon.Start(); !st.ok()) {
      std::cerr << "rigcald: " << st.error() << '\n';
      return 1;
    }
    struct sigaction sa {};
    sa.sa_handler = OnSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, nullptr);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGHUP, &sa, nullptr);

    std::thread reload_watch([&daemon] {
      while (!g_stop) {
        if (g_reload.exchange(false)) daemon.RequestReload();
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    });
    const int stored = daemon.Run(g_stop);
    reload_watch.join();
    daemon.Shutdown();
    rigcal::Log()->info("stopped after {} epochs", stored);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "rigcald: internal error: " << e.what() << '\n';
    return 1;
  }
}
