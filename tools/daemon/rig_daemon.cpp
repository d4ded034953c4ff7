#include "tools/daemon/rig_daemon.h"

#include <fmt/format.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "calib/decode/detections.h"
#include "calib/epoch/epoch.h"
#include "capture/luma.h"
#include "util/log.h"

namespace rigcal::daemon {
namespace {

using json = nlohmann::json;

// A trigger over the socket waits at most this long for its epoch.
constexpr auto kTriggerReplyTimeout = std::chrono::seconds(15);
// Epochs are grabbed within this; a camera that misses it is left out.
constexpr int64_t kGrabTimeoutNs = 3'000'000'000;
// How often the still trigger looks at the scene.
constexpr int64_t kPreviewIntervalNs = 250'000'000;

int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Luma as binary PGM: how raw (YUYV, GREY) frames are stored, losslessly.
std::vector<uint8_t> EncodePgm(const capture::LumaImage& luma) {
  const std::string header = fmt::format("P5\n{} {}\n255\n", luma.width, luma.height);
  std::vector<uint8_t> out(header.begin(), header.end());
  out.insert(out.end(), luma.pixels.begin(), luma.pixels.end());
  return out;
}

// The detections of one image in the shape of formats.md's Detections JSON
// image entry (without "image", which the epoch's camera entry already has).
json DetectionsJson(const ImageDetections& detections) {
  Detections one;
  one.images.push_back(detections);
  json doc = json::parse(FormatDetections(one));
  json image = doc["images"].at(0);
  image.erase("image");
  return image;
}

json ControlsJson(const capture::CameraControls& c) {
  json j = json::object();
  if (c.exposure_100us) j["exposure_100us"] = *c.exposure_100us;
  j["exposure_auto_priority"] = c.exposure_auto_priority_off ? 0 : 1;
  if (c.focus) j["focus"] = *c.focus;
  if (c.white_balance_kelvin) j["white_balance_kelvin"] = *c.white_balance_kelvin;
  if (c.power_line_frequency) j["power_line_frequency"] = *c.power_line_frequency;
  if (c.gain) j["gain"] = *c.gain;
  return j;
}

std::string ErrorReply(const std::string& what) {
  return json{{"ok", false}, {"error", what}}.dump();
}

}  // namespace

void Coverage::Add(double col, double row, int width, int height) {
  if (width <= 0 || height <= 0) return;
  const int c = static_cast<int>(col / width * kCols);
  const int r = static_cast<int>(row / height * kRows);
  if (c < 0 || c >= kCols || r < 0 || r >= kRows) return;
  cells[static_cast<size_t>(r * kCols + c)] = true;
}

double Coverage::Fraction() const {
  size_t n = 0;
  for (const bool b : cells) n += b;
  return static_cast<double>(n) / static_cast<double>(cells.size());
}

RigDaemon::RigDaemon(DaemonConfig config, Field field,
                     std::unique_ptr<capture::MultiCamera> cameras, Calibrator calibrator,
                     std::filesystem::path config_path, DecodeOptions decode_options)
    : config_(std::move(config)),
      field_(std::move(field)),
      cameras_(std::move(cameras)),
      calibrator_(std::move(calibrator)),
      decode_options_(decode_options),
      still_(cameras_->camera_count(), StillOptions{config_.still_s, 1.5}),
      runtime_(static_cast<size_t>(cameras_->camera_count())),
      config_path_(std::move(config_path)) {
  status_.state = "starting";
  field_.Reindex();  // lookups by code and internal code, whoever built the field
}

RigDaemon::~RigDaemon() { Shutdown(); }

Status RigDaemon::Start() {
  auto store = EpochStore::Create(config_.output, SessionNameNow());
  if (!store.ok()) return MakeError(store.error());
  store_ = std::move(*store);
  if (Status st = cameras_->Start(); !st.ok()) return st;
  pool_ = std::make_unique<WorkerPool>(static_cast<size_t>(std::max(0, config_.workers)));
  auto control = ControlServer::Listen(
      config_.socket, [this](const std::string& command) { return HandleCommand(command); });
  if (!control.ok()) {
    cameras_->Stop();
    return MakeError(control.error());
  }
  control_ = std::move(*control);
  running_ = true;  // socket calls queue for the loop from now on
  {
    std::lock_guard lock(mutex_);
    status_.state = "capturing";
    status_.session = store_->session_dir().string();
  }
  Log()->info("session {}: {} cameras, trigger {}, {} decoding threads, control socket {}",
              store_->session_dir().string(), cameras_->camera_count(),
              TriggerModeName(config_.trigger), pool_->size(), config_.socket.string());
  notifier_.Ready(fmt::format("capturing into {}", store_->session_name()));
  return OkStatus();
}

void RigDaemon::Shutdown() {
  control_.reset();
  running_ = false;
  RunLoopTasks();
  WaitForCalibration();
  if (calibration_thread_.joinable()) calibration_thread_.join();
  if (cameras_) cameras_->Stop();
  std::lock_guard lock(mutex_);
  status_.state = "stopped";
}

bool RigDaemon::DeliversFrames() const {
  for (const capture::CameraStats& s : cameras_->Stats()) {
    if (s.streaming) return true;
  }
  return false;
}

int RigDaemon::Run(const std::atomic<bool>& stop) {
  int64_t last_tick = 0, last_watchdog = 0, last_status_line = 0;
  last_interval_trigger_ns_ = SteadyNowNs();
  while (!stop.load()) {
    cameras_->Service(20);
    const int64_t now = SteadyNowNs();

    RunLoopTasks();
    if (reload_requested_.exchange(false)) Log()->info("reload: {}", Reload());
    if (config_.trigger == TriggerMode::kInterval &&
               now - last_interval_trigger_ns_ >= static_cast<int64_t>(config_.interval_s * 1e9)) {
      last_interval_trigger_ns_ = now;
      if (auto id = CaptureEpoch("interval"); !id.ok()) Log()->warn("{}", id.error());
    } else if (config_.trigger == TriggerMode::kStill && now - last_preview_ns_ >= kPreviewIntervalNs) {
      last_preview_ns_ = now;
      PreviewForStillness(now);
    }

    if (config_.calibrate_after > 0 && store_->stored() - last_calibrated_epochs_ >=
                                           config_.calibrate_after) {
      RequestCalibration();
    }

    const bool delivering = DeliversFrames();
    const auto watchdog = notifier_.watchdog_interval().count() * 1000;
    if (delivering && watchdog > 0 && now - last_watchdog >= watchdog) {
      notifier_.WatchdogPing();  // only while cameras deliver: a stuck rig gets restarted
      last_watchdog = now;
    }
    if (now - last_status_line >= 5'000'000'000) {
      last_status_line = now;
      notifier_.Status(fmt::format("{} epochs in {}; calibration {}", store_->stored(),
                                   store_->session_name(), status().calibration_state));
    }
    if (now - last_tick >= 500'000'000) {
      last_tick = now;
      if (on_tick) on_tick();
    }
  }
  running_ = false;
  RunLoopTasks();  // answer what is queued rather than leave it hanging
  notifier_.Stopping();
  return store_ ? store_->stored() : 0;
}

void RigDaemon::PreviewForStillness(int64_t /*now*/) {
  capture::Epoch preview;
  if (cameras_->GrabEpoch(&preview, kGrabTimeoutNs) != 0) return;
  thread_local capture::LumaDecoder decoder;
  capture::LumaImage luma;
  bool any_moving = false;
  for (const capture::EpochFrame& frame : preview.frames) {
    if (!decoder.Decode(frame.format, frame.data, &luma).ok()) continue;
    still_.AddFrame(frame.camera, frame.timestamp_ns, luma.pixels.data(),
                    static_cast<int>(luma.width), static_cast<int>(luma.height),
                    static_cast<int>(luma.width));
    any_moving = any_moving || still_.Moving(frame.camera);
  }
  if (any_moving) still_armed_ = true;
  if (still_armed_ && still_.AllStill(preview.reference_ns)) {
    still_armed_ = false;  // the next still epoch waits for the rig to move
    if (auto id = CaptureEpoch("still"); !id.ok()) Log()->warn("{}", id.error());
  }
}

Expected<std::string> RigDaemon::CaptureEpoch(const char* why) {
  capture::Epoch epoch;
  const int rc = cameras_->GrabEpoch(&epoch, kGrabTimeoutNs);
  if (rc != 0) return MakeError(fmt::format("no epoch: {}", std::strerror(-rc)));

  struct Decoded {
    bool ok = false;
    std::string error;
    capture::LumaImage luma;
    ImageDetections detections;
  };
  std::vector<Decoded> decoded(epoch.frames.size());
  for (size_t i = 0; i < epoch.frames.size(); ++i) {
    pool_->Submit([this, &epoch, &decoded, i] {
      thread_local capture::LumaDecoder decoder;
      const capture::EpochFrame& frame = epoch.frames[i];
      Decoded& out = decoded[i];
      if (Status st = decoder.Decode(frame.format, frame.data, &out.luma); !st.ok()) {
        out.error = st.error();
        return;
      }
      const cv::Mat gray(static_cast<int>(out.luma.height), static_cast<int>(out.luma.width),
                         CV_8UC1, out.luma.pixels.data());
      auto detections = DetectMarkers(gray, field_, decode_options_);
      if (!detections.ok()) {
        out.error = detections.error();
        return;
      }
      out.detections = std::move(*detections);
      out.ok = true;
    });
  }
  pool_->Wait();

  const std::string id = store_->NextEpochId();
  std::vector<EpochImageData> images;  // metadata only: formats.md's keys
  std::vector<std::vector<uint8_t>> pgm_storage;
  std::vector<NamedBytes> files;
  json extra_cameras = json::array();
  json left_out = json::array();
  for (int cam : epoch.missing) left_out.push_back({{"index", cam}, {"why", "not streaming"}});
  const auto stats = cameras_->Stats();
  pgm_storage.reserve(epoch.frames.size());
  for (size_t i = 0; i < epoch.frames.size(); ++i) {
    const capture::EpochFrame& frame = epoch.frames[i];
    const Decoded& d = decoded[i];
    const size_t cam = static_cast<size_t>(frame.camera);
    if (!d.ok) {
      PrefixedLog(stats[cam].id)->warn("epoch {}: frame {} left out: {}", id, frame.sequence, d.error);
      std::lock_guard lock(mutex_);
      ++runtime_[cam].decode_failures;
      runtime_[cam].last_error = d.error;
      left_out.push_back({{"index", frame.camera}, {"why", d.error}});
      continue;
    }
    const bool mjpeg = frame.format.pixel_format == capture::MakeFourCc('M', 'J', 'P', 'G');
    EpochImageData meta;
    meta.index = frame.camera;
    meta.extension = mjpeg ? "jpg" : "pgm";
    meta.width = static_cast<int>(d.luma.width);
    meta.height = static_cast<int>(d.luma.height);
    if (config_.pixel_size_mm > 0) meta.pixel_size_mm = config_.pixel_size_mm;
    if (cam < config_.cameras.size() && config_.cameras[cam].pixel_size_mm) {
      meta.pixel_size_mm = config_.cameras[cam].pixel_size_mm;
    }
    meta.timestamp_ns = frame.timestamp_ns;
    images.push_back(meta);
    std::span<const uint8_t> bytes = frame.data;  // the camera's JPEG, as sent
    if (!mjpeg) {
      pgm_storage.push_back(EncodePgm(d.luma));
      bytes = pgm_storage.back();
    }
    files.push_back({fmt::format("cam{}.{}", frame.camera, meta.extension),
                     {reinterpret_cast<const std::byte*>(bytes.data()), bytes.size()}});
    int coded = 0;
    for (const MarkerDetection& m : d.detections.markers) coded += m.kind == MarkerKind::kCoded;
    json extra = {{"sequence", frame.sequence},
                  {"device", stats[cam].id},
                  {"pixel_format", capture::FourCcToString(frame.format.pixel_format)},
                  {"markers", static_cast<int>(d.detections.markers.size())},
                  {"coded", coded},
                  {"detections", DetectionsJson(d.detections)}};
    if (cam < config_.cameras.size()) {
      const CameraConfig& cc = config_.cameras[cam];
      capture::CameraControls controls;
      if (cc.exposure_us) controls.exposure_100us = (*cc.exposure_us + 50) / 100;
      controls.focus = cc.focus;
      controls.white_balance_kelvin = cc.white_balance_k;
      controls.gain = cc.gain;
      if (cc.power_line_hz) controls.power_line_frequency = *cc.power_line_hz == 50 ? 1 : *cc.power_line_hz == 60 ? 2 : 0;
      extra["controls"] = ControlsJson(controls);
    }
    extra_cameras.push_back(extra);
  }
  if (files.empty()) return MakeError(fmt::format("epoch {}: no camera delivered a usable frame", id));

  json doc = json::parse(FormatEpochJson(id, images));
  for (size_t i = 0; i < doc["cameras"].size(); ++i) doc["cameras"][i].update(extra_cameras[i]);
  doc["session"] = store_->session_name();
  doc["trigger"] = why;
  doc["trigger_ns"] = epoch.trigger_ns;
  doc["reference_ns"] = epoch.reference_ns;
  doc["spread_ns"] = epoch.spread_ns;
  doc["attempts"] = epoch.attempts;
  doc["left_out"] = left_out;
  const std::string metadata = doc.dump(2) + "\n";
  files.push_back({std::string(kEpochMetadataFile),
                   {reinterpret_cast<const std::byte*>(metadata.data()), metadata.size()}});

  auto stored = store_->Store(files);
  {
    std::lock_guard lock(mutex_);
    status_.state = store_->disk_full() ? "disk full" : "capturing";
    status_.epochs = store_->stored();
    if (stored.ok()) {
      for (size_t i = 0; i < epoch.frames.size(); ++i) {
        if (!decoded[i].ok) continue;
        CameraRuntime& r = runtime_[static_cast<size_t>(epoch.frames[i].camera)];
        r.markers = static_cast<int>(decoded[i].detections.markers.size());
        r.unlabelled = static_cast<int>(decoded[i].detections.unlabelled.size());
        r.coded = 0;
        for (const MarkerDetection& m : decoded[i].detections.markers) {
          r.coded += m.kind == MarkerKind::kCoded;
          r.coverage.Add(m.pixel.x(), m.pixel.y(), static_cast<int>(decoded[i].luma.width),
                         static_cast<int>(decoded[i].luma.height));
        }
        r.last_epoch = id;
      }
    }
  }
  if (!stored.ok()) return MakeError(stored.error());
  Log()->info("epoch {} ({}): {} cameras, spread {:.2f} ms", id, why, images.size(),
              static_cast<double>(epoch.spread_ns) * 1e-6);
  if (on_epoch) on_epoch(id);
  return id;
}

std::string RigDaemon::RunOnLoop(std::function<std::string()> task) {
  if (!running_) return ErrorReply("the capture loop is not running");
  std::packaged_task<std::string()> packaged(std::move(task));
  std::future<std::string> reply = packaged.get_future();
  {
    std::lock_guard lock(mutex_);
    loop_tasks_.push_back(std::move(packaged));
  }
  if (reply.wait_for(kTriggerReplyTimeout) != std::future_status::ready) {
    return ErrorReply("the capture loop did not answer within 15 s");
  }
  return reply.get();
}

void RigDaemon::RunLoopTasks() {
  while (true) {
    std::packaged_task<std::string()> task;
    {
      std::lock_guard lock(mutex_);
      if (loop_tasks_.empty()) return;
      task = std::move(loop_tasks_.front());
      loop_tasks_.pop_front();
    }
    task();
  }
}

std::string RigDaemon::Reload() {
  if (config_path_.empty()) return ErrorReply("reload: the daemon was not started from a file");
  auto config = ReadDaemonConfig(config_path_);
  if (!config.ok()) return ErrorReply("reload: " + config.error() + "; keeping the old settings");
  auto field = ReadFieldFile(config->field);
  if (!field.ok()) return ErrorReply("reload: " + field.error() + "; keeping the old settings");
  const bool cameras_changed = config->cameras.size() != config_.cameras.size() ||
                               config->output != config_.output || config->socket != config_.socket;
  config_.trigger = config->trigger;
  config_.interval_s = config->interval_s;
  config_.still_s = config->still_s;
  config_.calibrate_after = config->calibrate_after;
  config_.pixel_size_mm = config->pixel_size_mm;
  config_.field = config->field;
  field_ = std::move(*field);
  still_ = StillDetector(cameras_->camera_count(), StillOptions{config_.still_s, 1.5});
  json reply = {{"ok", true}, {"trigger", TriggerModeName(config_.trigger)}};
  if (cameras_changed) reply["note"] = "camera, output and socket changes take effect on restart";
  return reply.dump();
}

bool RigDaemon::RequestCalibration() {
  if (!store_ || store_->stored() == 0 || !calibrator_) return false;
  bool expected = false;
  if (!calibrating_.compare_exchange_strong(expected, true)) return false;
  if (calibration_thread_.joinable()) calibration_thread_.join();
  last_calibrated_epochs_ = store_->stored();
  {
    std::lock_guard lock(mutex_);
    status_.calibration_state = "running";
    status_.calibration_message = fmt::format("over {} epochs", store_->stored());
  }
  calibration_thread_ = std::thread(&RigDaemon::RunCalibration, this,
                                    std::vector<std::filesystem::path>{store_->session_dir()});
  return true;
}

void RigDaemon::RunCalibration(std::vector<std::filesystem::path> sessions) {
  // The capture loop keeps its priority; calibration gets what is left.
  ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), 19);
  Expected<CalibrationOutcome> outcome = MakeError("calibrator did not run");
  try {
    std::error_code ec;
    std::filesystem::create_directories(config_.calibration, ec);
    outcome = calibrator_(sessions, config_.calibration / "result.json");
  } catch (const std::exception& e) {
    outcome = MakeError(std::string("calibration failed: ") + e.what());
  }
  {
    std::lock_guard lock(mutex_);
    if (outcome.ok()) {
      status_.calibration_state = "done";
      status_.calibration = *outcome;
      status_.calibration_message.clear();
      Log()->info("calibration written to {} (sigma0 {:.3f} px)", outcome->result.string(),
                  outcome->sigma0_px);
    } else {
      status_.calibration_state = "failed";
      status_.calibration_message = outcome.error();
      Log()->warn("calibration failed: {}", outcome.error());
    }
  }
  calibrating_ = false;
}

void RigDaemon::WaitForCalibration() {
  if (calibration_thread_.joinable()) calibration_thread_.join();
}

DaemonStatus RigDaemon::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

std::string RigDaemon::StatusJson() const {
  const auto stats = cameras_->Stats();
  std::lock_guard lock(mutex_);
  json s = {{"ok", true},
            {"state", status_.state},
            {"trigger", TriggerModeName(config_.trigger)},
            {"session", status_.session},
            {"epochs", status_.epochs},
            {"target_epochs", config_.calibrate_after}};
  json cal = {{"state", status_.calibration_state}};
  if (!status_.calibration_message.empty()) cal["message"] = status_.calibration_message;
  if (status_.calibration) {
    cal["result"] = status_.calibration->result.string();
    cal["sigma0_px"] = status_.calibration->sigma0_px;
  }
  s["calibration"] = cal;
  json cams = json::array();
  for (size_t i = 0; i < stats.size(); ++i) {
    const capture::CameraStats& st = stats[i];
    const CameraRuntime& r = runtime_[i];
    json c = {{"index", i},
              {"id", st.id},
              {"state", st.streaming ? "streaming" : "lost"},
              {"fps", st.MeasuredFps()},
              {"frames", st.frames},
              {"drops", st.dropped},
              {"errors", st.error_frames + st.io_errors + static_cast<uint64_t>(r.decode_failures)},
              {"lost", st.lost},
              {"markers", r.markers},
              {"coded", r.coded},
              {"coverage", r.coverage.Fraction()},
              {"last_epoch", r.last_epoch}};
    if (!r.last_error.empty()) c["last_error"] = r.last_error;
    cams.push_back(c);
  }
  s["cameras"] = cams;
  return s.dump();
}

std::string RigDaemon::HandleCommand(const std::string& command) {
  if (command == "status") return StatusJson();
  if (command == "trigger") {
    return RunOnLoop([this] {
      const auto id = CaptureEpoch("request");
      if (!id.ok()) return ErrorReply(id.error());
      int cameras = 0;
      {
        std::lock_guard lock(mutex_);
        for (const CameraRuntime& r : runtime_) cameras += r.last_epoch == *id;
      }
      return json{{"ok", true}, {"epoch", *id}, {"cameras", cameras}}.dump();
    });
  }
  if (command == "calibrate") {
    if (!RequestCalibration()) {
      return ErrorReply(calibrating_ ? "a calibration is running already"
                                     : "no stored epochs to calibrate from");
    }
    return json{{"ok", true}, {"state", "running"}}.dump();
  }
  if (command == "reload") return RunOnLoop([this] { return Reload(); });
  return ErrorReply(fmt::format("unknown command '{}' (status, trigger, calibrate, reload)", command));
}

}  // namespace rigcal::daemon
