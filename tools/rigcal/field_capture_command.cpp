// SPDX-License-Identifier: Apache-2.0
// `rigcal capture`: rigcald's pipeline without the daemon, for a laptop in
// the field: the same cameras, trigger, on-device decoding and crash-safe
// epoch store, with a live line per camera and a progress bar.

#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include <fmt/format.h>

#include "calib/export/export.h"
#include "capture/v4l2_io.h"
#include "engine/camera_setup.h"
#include "engine/onboard_calibrator.h"
#include "engine/rig_engine.h"
#include "engine/virtual_rig/virtual_rig.h"
#include "tools/rigcal/command.h"
#include "tools/rigcal/live_view.h"
#include "tools/rigcal/option_checks.h"
#include "tools/rigcal/web_command.h"
#include "util/log.h"
#include "util/wrap.h"
#include "web/command_source.h"

namespace rigcal::cli {
namespace {

// The interval of the plain lines when stdout is not a terminal.
constexpr int64_t kPlainIntervalNs = 5'000'000'000;

int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// The flags of `rigcal capture`.
struct FieldCaptureFlags {
  std::string config_path, out_dir, trigger;
  bool use_virtual = false, calibrate = false, until_enough = false;
  int epochs = 40;
  int virtual_cameras = 8, virtual_width = 1920, virtual_height = 1080;
  double interval_s = 0.0, still_s = 0.0;
  std::string export_list;
  engine::LiveOptions live;
  std::string web_address, web_token;

  void AddOptions(CLI::App& app) {
    app.add_option("--config", config_path,
                   "rigcald config file: cameras, field, trigger (default: none; needed without "
                   "--virtual)");
    app.add_flag("--virtual", use_virtual, "the embedded virtual 8-camera rig instead of cameras");
    app.add_option("--cameras", virtual_cameras, "cameras of the virtual rig")
        ->capture_default_str()
        ->check(CLI::Range(2, 64));
    app.add_option("--width", virtual_width, "image width of the virtual rig (px)")
        ->capture_default_str()
        ->check(CLI::Range(64, 8192));
    app.add_option("--height", virtual_height, "image height of the virtual rig (px)")
        ->capture_default_str()
        ->check(CLI::Range(64, 8192));
    app.add_option("--epochs", epochs,
                   "stop after this many epochs (a count; the sessions' folder is --out)")
        ->capture_default_str()
        ->check(CLI::Range(1, 100000));
    app.add_option("--out", out_dir, "where sessions go (default: the config's output)");
    app.add_option("--trigger", trigger,
                   "manual (Enter key), interval or still (default: the config's, else manual)")
        ->check(CLI::IsMember({"manual", "interval", "still"}));
    app.add_option("--interval", interval_s,
                   "seconds between epochs, trigger interval (default: the config's)")
        ->check(Above(0, 86400));
    app.add_option("--still", still_s,
                   "seconds the rig must stand still, trigger still (default: the config's)")
        ->check(Above(0, 3600));
    app.add_flag("--until-enough", until_enough,
                 "stop as soon as every camera is 'enough' (--epochs is then the most taken)");
    app.add_flag("--calibrate", calibrate, "calibrate (method B) over the epochs at the end");
    app.add_option("--export", export_list,
                   "with --calibrate: FORMAT[,FORMAT] written beside result.json (opencv, ros, "
                   "kalibr, colmap, mrcal; docs/formats.md, Exports; default: the config's "
                   "[calibration] exports, else none)");
    app.add_option("--preview-hz", live.preview_hz, "previews decoded per second (0: none)")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 30.0));
    app.add_option("--enough-epochs", live.enough_epochs,
                   "a camera is 'enough' after this many epochs with 6 labelled points...")
        ->capture_default_str()
        ->check(CLI::Range(1, 100000));
    app.add_option("--enough-coverage", live.enough_coverage,
                   "...whose points cover this share of the image's 16 x 9 cells (the "
                   "calibration's coverage)")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 1.0));
    app.add_flag("!--no-judge-precision", live.judge_precision,
                 "'enough' by the counts alone, without the calibration that judges each "
                 "camera's precision once every camera's counts are enough");
    app.add_option("--max-projection-sigma-px", live.max_projection_sigma_px,
                   "...and whose projection sigma at 2 m, median over its image, is at most this "
                   "(the calibration verdict's criterion)")
        ->capture_default_str()
        ->check(CLI::Range(0.001, 100.0));
    app.add_option("--web", web_address,
                   "serve the field page on HOST:PORT (e.g. 127.0.0.1:8080; loopback unless "
                   "--web-token; default: no page)");
    app.add_option("--web-token", web_token,
                   "a secret every request to the page must carry (default: none)");
  }
};

// The flags that go together checked, and --export's formats read:
// kExitOk, or kExitUsage with the message written.
int CheckFieldCaptureFlags(const CLI::App& app, const FieldCaptureFlags& flags, Io io,
                           std::optional<std::vector<ExportFormat>>* export_formats) {
  if (flags.use_virtual == !flags.config_path.empty()) {
    io.err << "rigcal capture: give either --config FILE or --virtual\n";
    return kExitUsage;
  }
  const bool sized = app.count("--cameras") + app.count("--width") + app.count("--height") > 0;
  if (sized && !flags.use_virtual) {
    io.err << "rigcal capture: --cameras, --width and --height are for --virtual; the config "
              "file sets the cameras\n";
    return kExitUsage;
  }
  if (app.count("--export")) {
    if (!flags.calibrate) {
      io.err << "rigcal capture: --export is for --calibrate\n";
      return kExitUsage;
    }
    auto formats = ParseExportFormatList(flags.export_list);
    if (!formats.ok()) {
      io.err << "rigcal capture: --export '" << flags.export_list << "': " << formats.error()
             << '\n';
      return kExitUsage;
    }
    *export_formats = std::move(*formats);
  }
  if (!flags.web_token.empty() && flags.web_address.empty()) {
    io.err << "rigcal capture: --web-token is for --web\n";
    return kExitUsage;
  }
  // Said before the rig is opened: a refused page leaves no session or
  // field.csv behind.
  if (!flags.web_address.empty()) {
    auto web = web::ParseWebAddress(flags.web_address);
    if (web.ok()) {
      web->token = flags.web_token;
      if (const Status s = web->Validate(); !s.ok()) web = s.failure();
    }
    if (!web.ok()) {
      io.err << "rigcal capture: --web " << flags.web_address << ": " << web.error() << '\n';
      return kExitUsage;
    }
  }
  return kExitOk;
}

// Where the epochs come from: the config, the cameras and the field.
struct CaptureSource {
  engine::DaemonConfig config;
  std::unique_ptr<capture::MultiCamera> cameras;
  std::shared_ptr<engine::SimulatedRigGenerator> generator;  // the virtual rig's
  Field field;
};

// The virtual rig, its field written to --out (default rigcal-capture):
// kExitOk, or kExitFailed with the message written.
int OpenVirtualRig(FieldCaptureFlags* flags, Io io, CaptureSource* source) {
  engine::DaemonConfig& config = source->config;
  if (flags->out_dir.empty()) flags->out_dir = "rigcal-capture";
  auto rig = engine::MakeVirtualRig(engine::ScaledVirtualRig(
      flags->virtual_cameras, flags->virtual_width, flags->virtual_height, flags->epochs, 1));
  if (!rig.ok()) {
    io.err << "rigcal capture: " << rig.error() << '\n';
    return kExitFailed;
  }
  if (Status st = rig->generator->WaitUntilReady(); !st.ok()) {
    io.err << "rigcal capture: " << st.error() << '\n';
    return kExitFailed;
  }
  config.field = std::filesystem::path(flags->out_dir) / "field.csv";
  std::error_code ec;
  std::filesystem::create_directories(flags->out_dir, ec);
  if (Status st = WriteFieldFileOnce(config.field, rig->field); !st.ok()) {
    io.err << "rigcal capture: " << st.error() << '\n';
    return kExitFailed;
  }
  config.trigger = engine::TriggerMode::kStill;
  config.still_s = 0.4;
  config.pixel_size_mm = rig->scene->rig.cameras.front().geometry.pixel_size_mm;
  source->field = rig->field;
  source->generator = rig->generator;
  source->cameras = engine::MakeVirtualGrabber(*rig);
  return kExitOk;
}

// The cameras and field of the config file: kExitOk, or kExitFailed or
// kExitUsage with the message written.
int OpenConfiguredRig(const FieldCaptureFlags& flags, Io io, CaptureSource* source) {
  auto read = engine::ReadDaemonConfig(flags.config_path);
  if (!read.ok()) {
    io.err << "rigcal capture: " << read.error() << '\n';
    return kExitFailed;
  }
  source->config = std::move(*read);
  if (source->config.virtual_rig) {
    io.err << "rigcal capture: " << flags.config_path << ": use --virtual for the virtual rig\n";
    return kExitUsage;
  }
  auto f = ReadFieldFile(source->config.field);
  if (!f.ok()) {
    io.err << "rigcal capture: " << f.error() << '\n';
    return kExitFailed;
  }
  source->field = std::move(*f);
  source->cameras = engine::MakeGrabber(source->config, capture::KernelIo());
  return kExitOk;
}

// The flags over the config's values (checked before, CheckFieldCaptureFlags).
void ApplyFieldCaptureFlags(const CLI::App& app, const FieldCaptureFlags& flags,
                            const std::optional<std::vector<ExportFormat>>& export_formats,
                            engine::DaemonConfig* config) {
  if (!flags.out_dir.empty()) config->output = std::filesystem::path(flags.out_dir) / "sessions";
  config->calibration = config->output.parent_path() / "calibration";
  // No daemon owns the system socket here: ours lives beside the sessions.
  config->socket = config->output.parent_path() / ".rigcal-capture.sock";
  if (flags.trigger == "manual") config->trigger = engine::TriggerMode::kManual;
  if (flags.trigger == "interval") config->trigger = engine::TriggerMode::kInterval;
  if (flags.trigger == "still") config->trigger = engine::TriggerMode::kStill;
  if (flags.interval_s > 0) config->interval_s = flags.interval_s;
  if (flags.still_s > 0) config->still_s = flags.still_s;
  config->calibrate_after = 0;  // the command decides when to calibrate
  if (app.count("--preview-hz")) config->live.preview_hz = flags.live.preview_hz;
  if (app.count("--enough-epochs")) config->live.enough_epochs = flags.live.enough_epochs;
  if (app.count("--enough-coverage")) config->live.enough_coverage = flags.live.enough_coverage;
  if (app.count("--no-judge-precision")) config->live.judge_precision = false;
  if (app.count("--max-projection-sigma-px")) {
    config->live.max_projection_sigma_px = flags.live.max_projection_sigma_px;
  }
  if (export_formats) config->exports = *export_formats;  // over the config's [calibration]
}

void DrawStatus(engine::RigEngine& rig, LiveTerminal& view, int epochs) {
  view.Draw(nlohmann::json::parse(rig.StatusJson()), epochs);
}

// The callbacks that log each stored epoch, redraw the view (on a terminal
// at every tick, else every kPlainIntervalNs) and set *stop once the last
// epoch is stored or has failed. Everything pointed to outlives the run.
void WatchEpochs(engine::RigEngine* rig, LiveTerminal* view,
                 engine::SimulatedRigGenerator* generator, int epochs, bool until_enough, bool tty,
                 std::atomic<bool>* stop, int64_t* last_plain_ns,
                 engine::RigEngineCallbacks* callbacks) {
  // "enough" changes only when an epoch is stored: judged there, once each,
  // not on every tick of the loop.
  auto enough = std::make_shared<bool>(false);
  auto check_done = [rig, epochs, enough, stop] {
    if (rig->epochs_in_flight() != 0) return;
    if (*enough) {
      *stop = true;
      return;
    }
    if (rig->epochs_captured() < epochs) return;
    // After the last epoch, the precision is judged on every epoch taken
    // before the verdict is given: a judging calibration that runs, or that
    // the last epochs call for, is waited for.
    if (rig->PrecisionToJudge() || rig->status().calibration_state == "running") return;
    *stop = true;
  };
  callbacks->epoch_stored = [=](const std::string& id) {
    const auto status = nlohmann::json::parse(rig->StatusJson());
    int cams = 0, labelled = 0;
    for (const auto& cam : status["cameras"]) {
      if (cam.value("last_epoch", std::string()) != id) continue;
      ++cams;
      labelled += cam.value("stored_labelled", 0);
    }
    Log()->info("epoch {} stored: {} cameras, {} labelled points", id, cams, labelled);
    if (until_enough) *enough = status.value("verdict", "") == "enough";
    DrawStatus(*rig, *view, epochs);
    *last_plain_ns = SteadyNowNs();
    if (generator) generator->MoveToNextPose();
    check_done();
  };
  callbacks->tick = [=] {
    if (tty || SteadyNowNs() - *last_plain_ns >= kPlainIntervalNs) {
      DrawStatus(*rig, *view, epochs);
      *last_plain_ns = SteadyNowNs();
    }
    check_done();  // also when the last epoch failed to be stored
  };
}

// The field page on --web, if asked for: kExitOk, or kExitFailed with the
// message written.
int ServePageIfAsked(const FieldCaptureFlags& flags, web::CommandFieldSource* source,
                     LiveTerminal& view, Io io, std::unique_ptr<web::FieldWebServer>* page) {
  if (flags.web_address.empty()) return kExitOk;
  auto served = ServeFieldPage(flags.web_address, flags.web_token, source);
  if (!served.ok()) {
    io.err << "rigcal capture: " << served.error() << '\n';
    return kExitFailed;
  }
  *page = std::move(*served);
  view.Print("field page: " + (*page)->url());
  return kExitOk;
}

// After the last epoch: which cameras are enough, what the others lack, and
// the command to run next (docs: README, "Capture").
std::string EndOfCapture(const nlohmann::json& status, const engine::DaemonConfig& config,
                         bool calibrate_next) {
  std::string out;
  std::vector<std::string> short_of;
  for (const auto& cam : status.value("cameras", nlohmann::json::array())) {
    const std::string verdict = cam.value("verdict", std::string("-"));
    if (verdict == "enough") continue;
    const std::string name = "camera " + std::to_string(cam.value("index", 0));
    short_of.push_back(name);
    out += "  " + WrapText(fmt::format("{} ({}): {}: {}", name, cam.value("id", std::string("-")),
                                       verdict, cam.value("advice", std::string())),
                           4, 98);
  }
  if (short_of.empty()) {
    out = config.live.judge_precision
              ? "every camera is enough: points, coverage and the precision its calibration "
                "found\n"
              : "every camera is enough by its points and coverage (its precision not judged: "
                "--no-judge-precision)\n";
  } else {
    std::string names;
    for (size_t k = 0; k < short_of.size(); ++k) {
      names += (k == 0 ? "" : k + 1 == short_of.size() ? " and " : ", ") + short_of[k];
    }
    out = fmt::format("not enough yet: {}\n", names) + out + "  " +
          WrapText(fmt::format("to add epochs, run rigcal capture again with the same --out (a "
                               "new session beside this one); rigcal calibrate takes every "
                               "session of {}",
                               config.output.string()),
                   4, 98);
  }
  if (!calibrate_next) {
    const std::filesystem::path calibration = config.calibration;
    out +=
        fmt::format("next: rigcal calibrate --field {} --sessions {} --out {} --report {}\n",
                    config.field.string(), config.output.string(),
                    (calibration / "result.json").string(), (calibration / "report.html").string());
  }
  return out;
}

// --calibrate: method B over the stored epochs, and where its files went.
int CalibrateCaptured(engine::RigEngine& rig, Io io) {
  rig.RequestCalibration();
  rig.WaitForCalibration();
  const auto status = rig.status();
  if (!status.calibration) {
    io.err << "rigcal capture: calibration failed: " << status.calibration_message << '\n';
    return kExitFailed;
  }
  io.out << status.calibration->summary << "result: " << status.calibration->result.string() << '\n'
         << "report: " << status.calibration->report.string() << '\n';
  return kExitOk;
}

// The capture itself: the engine run until --epochs are stored or failed,
// with the live view, the page and the trigger keys.
int CaptureWithEngine(const FieldCaptureFlags& flags, CaptureSource source, Io io) {
  const engine::DaemonConfig& config = source.config;
  const int epochs = flags.epochs;
  const bool tty = &io.out == &std::cout && ::isatty(STDOUT_FILENO);
  LiveTerminal view(io.out, tty, [] { return TerminalWidth(STDOUT_FILENO); });
  // Log lines go through the view when both share the terminal; otherwise
  // stderr keeps them.
  std::optional<RouteLogsTo> route;
  if (tty && ::isatty(STDERR_FILENO)) route.emplace(&view);

  engine::RigEngineOptions engine_options;
  engine_options.name = "rigcal capture";
  // Exactly `epochs` are taken; the command ends when the last of them is
  // stored or has failed.
  engine_options.epoch_limit = epochs;
  engine::RigEngine rig(config, std::move(source.field), std::move(source.cameras),
                        engine::MakeOnBoardCalibrator(config), engine_options);
  engine::RigEngineCallbacks callbacks;
  rig.AddObserver(&callbacks);
  if (Status st = rig.Start(); !st.ok()) {
    io.err << "rigcal capture: " << st.error() << '\n';
    return kExitFailed;
  }
  view.Print(fmt::format("capturing {} epochs into {} (trigger {}{})", epochs,
                         rig.store()->session_dir().string(), TriggerModeName(config.trigger),
                         config.trigger == engine::TriggerMode::kManual ? ": press Enter" : ""));
  web::CommandFieldSource page_source([&rig](const std::string& command) -> Expected<std::string> {
    return rig.HandleCommand(command);
  });
  std::unique_ptr<web::FieldWebServer> page;
  if (const int r = ServePageIfAsked(flags, &page_source, view, io, &page); r != kExitOk) return r;

  std::atomic<bool> stop{false};
  int64_t last_plain_ns = SteadyNowNs();
  WatchEpochs(&rig, &view, source.generator.get(), epochs, flags.until_enough, tty, &stop,
              &last_plain_ns, &callbacks);
  if (config.trigger == engine::TriggerMode::kManual) {
    std::thread([&] {
      std::string line;
      while (!stop && std::getline(std::cin, line)) rig.HandleCommand("trigger");
    }).detach();  // blocked on stdin; ends with the process
  }
  rig.Run(stop);
  if (tty) DrawStatus(rig, view, epochs);
  view.Finish();
  route.reset();
  io.out << fmt::format("{} epochs stored in {}\n", rig.store()->stored(),
                        rig.store()->session_dir().string());
  for (const std::string& line : rig.TooSmallSummary()) {
    io.err << "rigcal capture: warning: " << line << '\n';
  }
  io.out << EndOfCapture(nlohmann::json::parse(rig.StatusJson()), config, flags.calibrate);
  return flags.calibrate ? CalibrateCaptured(rig, io) : kExitOk;
}

}  // namespace

int RunFieldCaptureCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Captures epochs with rigcald's pipeline, without the daemon: synchronised frames from every "
      "camera, markers decoded as they come, epochs stored crash-safely. A live line per camera "
      "shows, from previews decoded while the rig streams, the labelled control points against "
      "the 6 needed, coded markers, markers too small to read, clipped pixels, the coverage of "
      "the stored observations and a verdict (aim, ok, enough); --web serves the same as a page.",
      "capture");
  FieldCaptureFlags flags;
  flags.AddOptions(app);
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;
  std::optional<std::vector<ExportFormat>> export_formats;
  if (const int r = CheckFieldCaptureFlags(app, flags, io, &export_formats); r != kExitOk) return r;

  CaptureSource source;
  const int opened = flags.use_virtual ? OpenVirtualRig(&flags, io, &source)
                                       : OpenConfiguredRig(flags, io, &source);
  if (opened != kExitOk) return opened;
  ApplyFieldCaptureFlags(app, flags, export_formats, &source.config);
  return CaptureWithEngine(flags, std::move(source), io);
}

}  // namespace rigcal::cli
