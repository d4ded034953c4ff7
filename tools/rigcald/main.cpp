// SPDX-License-Identifier: Apache-2.0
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
#include <sstream>

#include "calib/export/export.h"
#include "calib/field/field.h"
#include "capture/v4l2_io.h"
#include "engine/calibration_process.h"
#include "engine/camera_setup.h"
#include "engine/config.h"
#include "engine/onboard_calibrator.h"
#include "engine/rig_engine.h"
#include "engine/virtual_rig/virtual_rig.h"
#include "tools/help/help_formatter.h"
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

// The on-board calibration's child process (engine/calibration_process.h):
// the daemon's effective settings, as run by RunCalibrationChild.
std::vector<std::string> CalibrationChildArgs(const rigcal::engine::DaemonConfig& config,
                                              const std::string& log_level) {
  std::string exports;
  for (const rigcal::ExportFormat f : config.exports) {
    if (!exports.empty()) exports += ',';
    exports += rigcal::ExportFormatName(f);
  }
  std::string models;
  for (const std::string& m : config.lens_models) models += (models.empty() ? "" : ",") + m;
  std::vector<std::string> args = {"--calibration-child",
                                   "--log-level",
                                   log_level,
                                   "--field",
                                   config.field.string(),
                                   "--master",
                                   std::to_string(config.master),
                                   "--pixel-size-mm",
                                   fmt::format("{}", config.pixel_size_mm),
                                   "--exports",
                                   exports,
                                   "--models",
                                   models};
  if (!config.survey_out.empty()) {
    args.push_back("--survey-out");
    args.push_back(config.survey_out.string());
  }
  return args;
}

int RunCalibrationChild(const std::string& field, int master, double pixel_size_mm,
                        const std::string& exports, const std::string& models,
                        const std::string& result, const std::string& survey_out,
                        const std::vector<std::string>& sessions) {
  rigcal::engine::DaemonConfig config;
  config.survey_out = survey_out;
  std::stringstream model_list(models);
  for (std::string m; std::getline(model_list, m, ',');) config.lens_models.push_back(m);
  config.field = field;
  config.master = master;
  config.pixel_size_mm = pixel_size_mm;
  auto formats = rigcal::ParseExportFormatList(exports);
  if (!formats.ok()) return rigcal::engine::WriteCalibrationAnswer(formats.failure(), 1);
  config.exports = std::move(*formats);
  const std::vector<std::filesystem::path> paths(sessions.begin(), sessions.end());
  rigcal::Expected<rigcal::engine::CalibrationOutcome> outcome = rigcal::MakeError("not run");
  try {
    outcome = rigcal::engine::MakeOnBoardCalibrator(config)(paths, result);
  } catch (const std::exception& e) {
    outcome = rigcal::MakeError(std::string("calibration failed: ") + e.what());
  }
  return rigcal::engine::WriteCalibrationAnswer(outcome, 1);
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
  // The on-board calibration's child (not for people: rigcald starts it).
  bool calibration_child = false;
  std::string child_field, child_exports, child_models, child_result, child_survey_out;
  int child_master = 0;
  double child_pixel_size_mm = 0.0;
  std::vector<std::string> child_sessions;
  CLI::Option* child = app.add_flag("--calibration-child", calibration_child)->group("");
  app.add_option("--field", child_field)->group("")->needs(child);
  app.add_option("--master", child_master)->group("")->needs(child);
  app.add_option("--pixel-size-mm", child_pixel_size_mm)->group("")->needs(child);
  app.add_option("--exports", child_exports)->group("")->needs(child);
  app.add_option("--models", child_models)->group("")->needs(child);
  app.add_option("--result", child_result)->group("")->needs(child);
  app.add_option("--survey-out", child_survey_out)->group("")->needs(child);
  app.add_option("sessions", child_sessions)->group("")->needs(child);
  app.set_version_flag("--version", std::string("rigcald ") + RIGCAL_VERSION);
  app.formatter(rigcal::MakeHelpFormatter("rigcald"));
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return 0;
  } catch (const CLI::CallForVersion&) {
    std::cout << app.version() << '\n';
    return 0;
  } catch (const CLI::ParseError& e) {
    // The child's options are hidden: CLI11 names them with empty strings.
    std::cerr << "rigcald: "
              << (calibration_child || !child_sessions.empty() || app.count("--field") ||
                          app.count("--result")
                      ? std::string("arguments for --calibration-child only, which rigcald "
                                    "gives its own calibration process")
                      : std::string(e.what()))
              << "; rigcald --help lists the options\n";
    return 2;
  }
  if (!rigcal::SetLogLevel(log_level)) {
    std::cerr << "rigcald: unknown log level '" << log_level << "'\n";
    return 2;
  }
  if (!calibration_child) {
    // From the start, not once the rig runs: a SIGTERM while it starts (the
    // virtual rig's first renders take seconds) is a clean stop with its log
    // line, not a death by the signal.
    struct sigaction sa {};
    sa.sa_handler = OnSignal;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGTERM, &sa, nullptr);
    sigaction(SIGINT, &sa, nullptr);
    sigaction(SIGHUP, &sa, nullptr);
    rigcal::Log()->info("rigcald {} starting, config {}", RIGCAL_VERSION, config_path);
  }
  if (calibration_child) {
    return RunCalibrationChild(child_field, child_master, child_pixel_size_mm, child_exports,
                               child_models, child_result, child_survey_out, child_sessions);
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
      if (auto st = rigcal::WriteFieldFileOnce(config->field, rig->field); !st.ok()) {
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
    // The calibration runs in a child process of this executable: its memory
    // goes back when it ends, and a crash or an exhausted heap in it leaves
    // the cameras running.
    rigcal::engine::CalibrationProcess calibration("/proc/self/exe", "rigcald",
                                                   CalibrationChildArgs(*config, log_level));
    rigcal::engine::RigEngine daemon(*config, std::move(field), std::move(grabber),
                                     calibration.AsCalibrator(), options);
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
    if (g_stop) rigcal::Log()->info("asked to stop while starting");
    std::thread reload_watch([&daemon] {
      while (!g_stop) {
        if (g_reload.exchange(false)) daemon.RequestReload();
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
      }
    });
    const int stored = daemon.Run(g_stop);
    reload_watch.join();
    // A calibration in progress is abandoned, not waited for: the previous
    // result stays in force, and the next start calibrates again.
    calibration.Cancel();
    daemon.Shutdown();
    rigcal::Log()->info("stopped after {} epochs", stored);
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "rigcald: internal error: " << e.what() << '\n';
    return 1;
  }
}
