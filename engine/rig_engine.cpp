// SPDX-License-Identifier: Apache-2.0
#include "engine/rig_engine.h"

#include <fmt/format.h>
#include <malloc.h>
#include <sys/resource.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <exception>
#include <nlohmann/json.hpp>

#include "calib/decode/too_small.h"
#include "capture/luma.h"
#include "util/base64.h"
#include "util/checked_file.h"
#include "util/log.h"

namespace rigcal::engine {
namespace {

using json = nlohmann::json;

// A socket trigger waits at most this long for the loop to take it, and for
// the epoch to be stored; then it answers that the epoch is pending. Below
// the 10 s a client (SendControlCommand) waits by default.
// The state while the session folder is gone and cannot be made again.
constexpr const char* kFolderMissing = "session folder missing";
constexpr auto kTriggerReplyTimeout = std::chrono::seconds(8);
// Other commands run on the loop thread wait at most this long for it.
constexpr auto kLoopReplyTimeout = std::chrono::seconds(15);
// Epochs are grabbed within this; a camera that misses it is left out.
constexpr int64_t kGrabTimeoutNs = 3'000'000'000;
// How often the still trigger looks at the scene.
constexpr int64_t kPreviewIntervalNs = 250'000'000;
// How often the loop copies the camera statistics for the other threads.
constexpr int64_t kStatsIntervalNs = 20'000'000;

int64_t SteadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string ErrorReply(const std::string& what) {
  return json{{"ok", false}, {"error", what}}.dump();
}

// Precision is judged by a calibration: without a calibrator the counts
// alone decide "enough" (the status's thresholds say so).
DaemonConfig WithoutJudgingIfNoCalibrator(DaemonConfig config, bool has_calibrator) {
  if (!has_calibrator) config.live.judge_precision = false;
  return config;
}

}  // namespace

RigEngine::RigEngine(DaemonConfig config, Field field,
                     std::unique_ptr<capture::MultiCamera> cameras, Calibrator calibrator,
                     RigEngineOptions options)
    : config_(WithoutJudgingIfNoCalibrator(std::move(config), calibrator != nullptr)),
      cameras_(std::move(cameras)),
      calibrator_(std::move(calibrator)),
      options_(std::move(options)),
      still_(cameras_->camera_count(), StillOptions{config_.still_s, 1.5}),
      runtime_(static_cast<size_t>(cameras_->camera_count())),
      live_(static_cast<size_t>(cameras_->camera_count()), CameraLive(config_.live)) {
  field.Reindex();  // lookups by code and internal code, whoever built the field
  field_ = std::make_shared<const Field>(std::move(field));
  status_.state = "starting";
}

RigEngine::~RigEngine() { Shutdown(); }

void RigEngine::AddObserver(RigEngineObserver* observer) { observers_.push_back(observer); }

Status RigEngine::Start() {
  // The calibration folder is checked now, not at the first calibration
  // (minutes in, each one then failing): created when missing, writable.
  if (calibrator_) {
    std::error_code ec;
    std::filesystem::create_directories(config_.calibration, ec);
    if (ec)
      return MakeError("[calibration] folder " + config_.calibration.string() +
                       ": cannot create: " + ec.message());
    if (const Status s = CheckWritable(config_.calibration / "result.json"); !s.ok())
      return MakeError("[calibration] folder: " + s.error());
  }
  auto store = EpochStore::Create(config_.output, SessionNameNow());
  if (!store.ok()) return store.failure();
  store_ = std::move(*store);
  // A start that is refused leaves no session behind (the folder is empty
  // yet: remove() takes nothing else).
  const auto refused = [this](const Error& error) -> Status {
    std::error_code ec;
    std::filesystem::remove(store_->session_dir(), ec);
    store_.reset();
    return error;
  };
  if (Status st = cameras_->Start(); !st.ok()) return refused(st.failure());
  EpochPipelineOptions pipeline;
  pipeline.threads = static_cast<size_t>(std::max(0, config_.workers));
  pipeline.max_in_flight = config_.max_pending_epochs;
  pipeline.decoder = options_.decoder;
  pipeline_ = std::make_unique<EpochPipeline>(
      store_.get(), pipeline, [this](const EpochOutcome& outcome) { OnEpochFinished(outcome); });
  preview_pool_ = std::make_unique<WorkerPool>(1);
  // Previews are for people: they take what the capture and the epochs'
  // decoding leave.
  preview_pool_->Submit([] { ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), 10); });
  RefreshCameraStats(/*force=*/true);
  if (options_.control_socket) {
    auto control = ControlServer::Listen(
        config_.socket, [this](const std::string& command) { return HandleCommand(command); });
    if (!control.ok()) {
      cameras_->Stop();
      return refused(control.failure());
    }
    control_ = std::move(*control);
  }
  {
    std::lock_guard lock(mutex_);
    running_ = true;  // socket calls queue for the loop from now on
    status_.state = "capturing";
    status_.session = store_->session_dir().string();
  }
  Log()->info(
      "session {}: {} cameras, trigger {}, {} decoding threads, at most {} epochs in flight, "
      "control socket {}",
      store_->session_dir().string(), cameras_->camera_count(), TriggerModeName(config_.trigger),
      pipeline_->threads(), config_.max_pending_epochs,
      control_ ? config_.socket.string() : std::string("none"));
  const std::string started = fmt::format("capturing into {}", store_->session_name());
  for (RigEngineObserver* o : observers_) o->OnStarted(started);
  return OkStatus();
}

void RigEngine::Shutdown() {
  control_.reset();
  StopTakingLoopTasks();
  preview_pool_.reset();  // a preview being decoded is finished and dropped
  // Epochs in flight are stored whole before the cameras and the store go.
  if (pipeline_) pipeline_->Drain();
  WaitForCalibration();
  if (calibration_thread_.joinable()) calibration_thread_.join();
  if (cameras_) cameras_->Stop();
  std::lock_guard lock(mutex_);
  status_.state = "stopped";
}

bool RigEngine::DeliversFrames() const {
  std::lock_guard lock(mutex_);
  for (const capture::CameraStats& s : camera_stats_) {
    if (s.streaming) return true;
  }
  return false;
}

void RigEngine::RefreshCameraStats(bool force) {
  const int64_t now = SteadyNowNs();
  if (!force && now - last_stats_ns_ < kStatsIntervalNs) return;
  last_stats_ns_ = now;
  std::vector<capture::CameraStats> stats = cameras_->Stats();
  std::lock_guard lock(mutex_);
  camera_stats_ = std::move(stats);
}

std::vector<capture::CameraStats> RigEngine::camera_stats() const {
  std::lock_guard lock(mutex_);
  return camera_stats_;
}

int RigEngine::Run(const std::atomic<bool>& stop) {
  int64_t last_tick = 0, last_status_line = 0;
  last_interval_trigger_ns_ = SteadyNowNs();
  while (!stop.load()) {
    // The loop outlives whatever one turn of it throws (an allocation that
    // fails, a callback): logged, and the cameras are serviced again.
    try {
      cameras_->Service(20);
      RefreshCameraStats(/*force=*/false);
      const int64_t now = SteadyNowNs();

      RunLoopTasks();
      FireStoredEpochs();
      if (reload_requested_.exchange(false)) {
        // A reload that failed keeps the old settings: an error, not news.
        const std::string reply = Reload();
        if (json::parse(reply, nullptr, false).value("ok", false)) {
          Log()->info("reload: {}", reply);
        } else {
          Log()->error("reload failed: {}", reply);
        }
      }
      const bool at_limit = options_.epoch_limit > 0 && epochs_captured() >= options_.epoch_limit;
      if (at_limit) {
        // Nothing more to take; the cameras are serviced until told to stop.
      } else if (config_.trigger == TriggerMode::kInterval &&
                 now - last_interval_trigger_ns_ >=
                     static_cast<int64_t>(config_.interval_s * 1e9)) {
        last_interval_trigger_ns_ = now;
        if (auto ticket = TriggerEpoch("interval"); !ticket.ok()) Log()->warn("{}", ticket.error());
      }
      ApplyPreview(/*may_trigger=*/!at_limit && config_.trigger == TriggerMode::kStill);
      if (!preview_in_flight_) {
        const bool still = !at_limit && config_.trigger == TriggerMode::kStill &&
                           now - last_preview_ns_ >= kPreviewIntervalNs;
        const bool markers =
            config_.live.preview_hz > 0 &&
            now - last_marker_preview_ns_ >= static_cast<int64_t>(1e9 / config_.live.preview_hz);
        if (still || markers) {
          last_preview_ns_ = now;
          if (markers) last_marker_preview_ns_ = now;
          StartPreview(markers);
        }
      }

      if (config_.calibrate_after > 0 &&
          store_->stored() - last_calibrated_epochs_ >= config_.calibrate_after) {
        RequestCalibration();
      } else if (PrecisionToJudge()) {
        RequestCalibration();
      }

      if (now - last_status_line >= 5'000'000'000) {
        last_status_line = now;
        const std::string line =
            fmt::format("{} epochs in {} ({} decoding); calibration {}", store_->stored(),
                        store_->session_name(), pipeline_->in_flight(), status().calibration_state);
        for (RigEngineObserver* o : observers_) o->OnStatusLine(line);
      }
      if (now - last_tick >= 500'000'000) {
        last_tick = now;
        const bool delivering = DeliversFrames();
        for (RigEngineObserver* o : observers_) o->OnTick(delivering);
      }
    } catch (const std::exception& e) {
      Log()->error("capture loop: {}; going on", e.what());
    } catch (...) {
      Log()->error("capture loop: unknown exception; going on");
    }
  }
  StopTakingLoopTasks();
  for (RigEngineObserver* o : observers_) o->OnStopping();
  {
    std::lock_guard lock(mutex_);
    if (status_.state != "stopped") status_.state = "stopping";
  }
  if (pipeline_) {
    if (const int n = pipeline_->in_flight(); n > 0) {
      Log()->info("stopping: finishing {} epochs still being decoded", n);
    }
    pipeline_->Drain();
  }
  RefreshCameraStats(/*force=*/true);
  FireStoredEpochs();
  return store_ ? store_->stored() : 0;
}

// Decoding 8 MJPEG frames of 1080p takes some 30 ms, and finding their
// markers some 10 times that: off the loop, so the cameras and the socket are
// serviced meanwhile. One preview at a time, so a busy machine gets fewer.
void RigEngine::StartPreview(bool markers) {
  if (preview_in_flight_) return;
  capture::GrabbedEpoch grabbed;
  if (cameras_->GrabEpoch(&grabbed, kGrabTimeoutNs) != 0) return;
  preview_in_flight_ = true;
  FrameDecoder decode = options_.decoder ? options_.decoder : MarkerFrameDecoder();
  preview_pool_->Submit([this, markers, decode = std::move(decode), field = field_,
                         epoch = std::move(grabbed)] {
    thread_local capture::LumaDecoder decoder;
    Preview preview;
    preview.reference_ns = epoch.reference_ns;
    for (const capture::EpochFrame& frame : epoch.frames) {
      PreviewFrame decoded;
      decoded.camera = frame.camera;
      decoded.timestamp_ns = frame.timestamp_ns;
      if (markers) {
        // A decoder that throws loses this frame's preview, never the
        // preview (the still trigger waits for it).
        try {
          auto found = decode(frame, *field);
          if (!found.ok()) continue;
          CameraPreview live = MakePreview(found->luma, found->detections, *field, config_.live);
          decoded.luma = std::move(found->luma);
          std::string too_small;
          {
            std::lock_guard lock(mutex_);
            live.seq = ++preview_seq_;
            live_[static_cast<size_t>(frame.camera)].SetPreview(std::move(live));
            too_small = TooSmallNotice(frame.camera, found->detections);
          }
          if (!too_small.empty()) Log()->warn("camera {}: {}", frame.camera, too_small);
        } catch (const std::exception& e) {
          Log()->warn("camera {}: preview: {}", frame.camera, e.what());
          continue;
        }
      } else if (!decoder.Decode(frame.format, frame.data, &decoded.luma).ok()) {
        continue;
      }
      preview.frames.push_back(std::move(decoded));
    }
    std::lock_guard lock(preview_mutex_);
    preview_done_ = std::move(preview);
  });
}

void RigEngine::ApplyPreview(bool may_trigger) {
  std::optional<Preview> preview;
  {
    std::lock_guard lock(preview_mutex_);
    preview.swap(preview_done_);
  }
  if (!preview) return;
  preview_in_flight_ = false;
  if (!may_trigger) return;
  bool any_moving = false;
  for (const PreviewFrame& frame : preview->frames) {
    still_.AddFrame(frame.camera, frame.timestamp_ns, frame.luma.pixels.data(),
                    static_cast<int>(frame.luma.width), static_cast<int>(frame.luma.height),
                    static_cast<int>(frame.luma.width));
    any_moving = any_moving || still_.Moving(frame.camera);
  }
  if (any_moving) still_armed_ = true;
  // While the decoders are full the still trigger waits: the rig is still
  // standing there, and the epoch is taken once there is room.
  if (still_armed_ && !pipeline_->full() && still_.AllStill(preview->reference_ns)) {
    still_armed_ = false;  // the next still epoch waits for the rig to move
    if (auto ticket = TriggerEpoch("still"); !ticket.ok()) Log()->warn("{}", ticket.error());
  }
}

std::shared_ptr<const std::string> RigEngine::PreviewJpeg(int index) const {
  std::lock_guard lock(mutex_);
  if (index < 0 || static_cast<size_t>(index) >= live_.size()) return nullptr;
  const auto& preview = live_[static_cast<size_t>(index)].preview();
  return preview ? preview->jpeg : nullptr;
}

int RigEngine::epochs_captured() const {
  return pipeline_ ? static_cast<int>(pipeline_->submitted()) : 0;
}

int RigEngine::epochs_in_flight() const { return pipeline_ ? pipeline_->in_flight() : 0; }

Expected<EpochPipeline::Ticket> RigEngine::TriggerEpoch(const char* why) {
  if (!pipeline_) return MakeError("the daemon is not started");
  if (options_.epoch_limit > 0 && epochs_captured() >= options_.epoch_limit) {
    return MakeError(
        fmt::format("{} trigger refused: the session has its {} epochs", why, options_.epoch_limit),
        ECANCELED);
  }
  if (pipeline_->full()) {
    // Refused before grabbing: the frames would have nowhere to go.
    const int in_flight = pipeline_->in_flight();
    uint64_t skipped = 0;
    {
      std::lock_guard lock(mutex_);
      skipped = ++skipped_busy_;
    }
    return MakeError(fmt::format("{} trigger skipped: {} epochs are still being decoded "
                                 "(max_pending_epochs {}); {} skipped so far",
                                 why, in_flight, pipeline_->max_in_flight(), skipped),
                     EBUSY);
  }
  capture::GrabbedEpoch epoch;
  const int rc = cameras_->GrabEpoch(&epoch, kGrabTimeoutNs);
  RefreshCameraStats(/*force=*/true);
  if (rc != 0) return MakeError(fmt::format("no epoch: {}", std::strerror(-rc)), -rc);
  EpochContext context;
  context.trigger = why;
  context.field = field_;
  context.cameras = config_.cameras;
  context.pixel_size_mm = config_.pixel_size_mm;
  for (const capture::CameraStats& s : camera_stats()) context.device_ids.push_back(s.id);
  return pipeline_->Submit(std::move(epoch), std::move(context));
}

Expected<std::string> RigEngine::CaptureEpoch(const char* why) {
  auto ticket = TriggerEpoch(why);
  if (!ticket.ok()) return ticket.failure();
  // The cameras go on being serviced while the epoch decodes.
  while (ticket->outcome.wait_for(std::chrono::milliseconds(5)) != std::future_status::ready) {
    cameras_->Service(5);
  }
  RefreshCameraStats(/*force=*/true);
  FireStoredEpochs();
  const EpochOutcome& outcome = ticket->outcome.get();
  if (!outcome.stored()) return MakeError(outcome.error);
  return outcome.id;
}

std::string RigEngine::TooSmallNotice(int camera, const ImageDetections& detections) {
  CameraRuntime& r = runtime_[static_cast<size_t>(camera)];
  if (static_cast<int>(detections.markers.size()) >= config_.live.points_needed) {
    r.too_small_said = false;
    return {};
  }
  if (detections.too_small.empty() || r.too_small_said) return {};
  r.too_small_said = true;
  return TooSmallWarning(detections);
}

void RigEngine::OnEpochFinished(const EpochOutcome& outcome) {
  std::vector<std::pair<int, std::string>> too_small;
  {
    std::lock_guard lock(mutex_);
    RecordEpoch(outcome, &too_small);
  }
  for (const auto& [camera, line] : too_small) Log()->warn("camera {}: {}", camera, line);
}

void RigEngine::RecordEpoch(const EpochOutcome& outcome,
                            std::vector<std::pair<int, std::string>>* too_small) {
  if (status_.state == "capturing" || status_.state == "disk full" ||
      status_.state == kFolderMissing) {
    status_.state = store_->disk_full()        ? "disk full"
                    : store_->folder_missing() ? kFolderMissing
                                               : "capturing";
  }
  status_.epochs = store_->stored();
  for (const FrameOutcome& frame : outcome.frames) {
    CameraRuntime& r = runtime_[static_cast<size_t>(frame.camera)];
    if (!frame.error.empty()) {
      ++r.decode_failures;
      r.last_error = frame.error;
      continue;
    }
    if (!outcome.stored()) continue;
    r.markers = static_cast<int>(frame.detections.markers.size());
    r.unlabelled = static_cast<int>(frame.detections.unlabelled.size());
    r.coded = 0;
    for (const MarkerDetection& m : frame.detections.markers)
      r.coded += m.kind == MarkerKind::kCoded;
    live_[static_cast<size_t>(frame.camera)].AddStored(frame.detections, *field_, frame.width,
                                                       frame.height);
    r.last_epoch = outcome.id;
    if (std::string line = TooSmallNotice(frame.camera, frame.detections); !line.empty()) {
      too_small->emplace_back(frame.camera, std::move(line));
    }
    if (!frame.detections.too_small.empty() && r.markers < config_.live.points_needed) {
      ++r.too_small_epochs;
      r.too_small_warning = TooSmallWarning(frame.detections);
    }
  }
  if (outcome.stored()) stored_ids_.push_back(outcome.id);
}

void RigEngine::FireStoredEpochs() {
  while (true) {
    std::string id;
    {
      std::lock_guard lock(mutex_);
      if (stored_ids_.empty()) return;
      id = std::move(stored_ids_.front());
      stored_ids_.pop_front();
    }
    for (RigEngineObserver* o : observers_) o->OnEpochStored(id);
  }
}

// The flag is read and the task queued under the one lock the loop takes to
// clear the flag: a task is either refused or queued before the loop's last
// RunLoopTasks, never left waiting for a loop that has gone.
std::string RigEngine::RunOnLoop(std::function<std::string()> task) {
  std::packaged_task<std::string()> packaged(std::move(task));
  std::future<std::string> reply = packaged.get_future();
  {
    std::lock_guard lock(mutex_);
    if (!running_) return ErrorReply("the capture loop is not running");
    loop_tasks_.push_back(std::move(packaged));
  }
  if (reply.wait_for(kLoopReplyTimeout) != std::future_status::ready) {
    return ErrorReply("the capture loop did not answer within 15 s");
  }
  return reply.get();
}

void RigEngine::StopTakingLoopTasks() {
  {
    std::lock_guard lock(mutex_);
    running_ = false;
  }
  RunLoopTasks();  // answer what is queued rather than leave it hanging
}

void RigEngine::RunLoopTasks() {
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

// The loop takes the trigger (grabs and hands the epoch over); this, the
// socket's thread, waits for the epoch to be stored, so the reply names it.
// An epoch still decoding when the reply is due is reported as pending.
std::string RigEngine::TriggerReply() {
  const auto deadline = std::chrono::steady_clock::now() + kTriggerReplyTimeout;
  // Shared with the loop's task, which may run after a timed-out reply.
  auto ticket = std::make_shared<EpochPipeline::Ticket>();
  const std::string refused = RunOnLoop([this, ticket] {
    auto taken = TriggerEpoch("request");
    if (!taken.ok()) return ErrorReply(taken.error());
    *ticket = *taken;
    return std::string();
  });
  if (!refused.empty()) return refused;
  if (ticket->outcome.wait_until(deadline) != std::future_status::ready) {
    return json{{"ok", true}, {"pending", true}, {"capture", ticket->sequence}}.dump();
  }
  const EpochOutcome& outcome = ticket->outcome.get();
  if (!outcome.stored()) return ErrorReply(outcome.error);
  return json{{"ok", true}, {"epoch", outcome.id}, {"cameras", outcome.cameras_stored}}.dump();
}

std::string RigEngine::Reload() {
  if (options_.config_path.empty()) {
    return ErrorReply("reload: the daemon was not started from a file");
  }
  auto config = ReadDaemonConfig(options_.config_path);
  if (!config.ok()) return ErrorReply("reload: " + config.error() + "; keeping the old settings");
  auto field = ReadFieldFile(config->field);
  if (!field.ok()) return ErrorReply("reload: " + field.error() + "; keeping the old settings");
  const bool restart_needed =
      config->cameras.size() != config_.cameras.size() || config->output != config_.output ||
      config->socket != config_.socket || config->exports != config_.exports ||
      config->lens_models != config_.lens_models;
  {
    std::lock_guard lock(mutex_);  // StatusJson reads the config on the socket's thread
    config_.trigger = config->trigger;
    config_.interval_s = config->interval_s;
    config_.still_s = config->still_s;
    config_.calibrate_after = config->calibrate_after;
    config_.pixel_size_mm = config->pixel_size_mm;
    config_.max_pending_epochs = config->max_pending_epochs;
    config_.field = config->field;
  }
  field->Reindex();
  field_ = std::make_shared<const Field>(std::move(*field));  // epochs in flight keep theirs
  if (pipeline_) pipeline_->set_max_in_flight(config_.max_pending_epochs);
  still_ = StillDetector(cameras_->camera_count(), StillOptions{config_.still_s, 1.5});
  json reply = {{"ok", true}, {"trigger", TriggerModeName(config_.trigger)}};
  if (restart_needed)
    reply["note"] = "camera, output, socket, exports and model changes take effect on restart";
  return reply.dump();
}

bool RigEngine::PrecisionToJudge() const {
  // Cheap first: the loop asks on every turn, and nothing changes without
  // a newly stored epoch.
  if (!config_.live.judge_precision || !calibrator_ || calibrating_ || !store_ ||
      store_->stored() <= last_calibrated_epochs_) {
    return false;
  }
  std::lock_guard lock(mutex_);
  bool every_count = true, all_precise = true;
  for (const CameraLive& live : live_) {
    every_count = every_count && live.CountsEnough();
    all_precise = all_precise && live.PreciseEnough();
  }
  return every_count && !all_precise;
}

bool RigEngine::RequestCalibration() {
  if (!store_ || !pipeline_ || !calibrator_) return false;
  const uint64_t captured = pipeline_->submitted();
  const int in_flight = pipeline_->in_flight();
  if (store_->stored() == 0 && in_flight == 0) return false;
  bool expected = false;
  if (!calibrating_.compare_exchange_strong(expected, true)) return false;
  if (calibration_thread_.joinable()) calibration_thread_.join();
  last_calibrated_epochs_ = store_->stored() + in_flight;
  {
    std::lock_guard lock(mutex_);
    for (CameraLive& live : live_) live.StartJudging(last_calibrated_epochs_);
    status_.calibration_state = "running";
    status_.calibration_message =
        in_flight > 0 ? fmt::format("waiting for {} epochs still being decoded", in_flight)
                      : fmt::format("over {} epochs", store_->stored());
  }
  calibration_thread_ =
      std::thread(&RigEngine::RunCalibration, this,
                  std::vector<std::filesystem::path>{store_->session_dir()}, captured);
  return true;
}

void RigEngine::RunCalibration(std::vector<std::filesystem::path> sessions, uint64_t captured) {
  // The capture loop keeps its priority; calibration gets what is left, and
  // at least a tenth of a core where decoding takes all of them (nice 10, a
  // CFS weight of 110 against 1024): at nice 19 (15 against 1024) a
  // calibration of 9 epochs that takes 20 s beside an idle decoder did not
  // end in 10 minutes beside a saturated one (the power-cut test's guest on
  // a loaded host). The child process inherits it.
  ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), 10);
  // Every epoch captured before the request takes part.
  pipeline_->WaitUntilFinished(captured);
  const int judged = store_->stored();
  {
    std::lock_guard lock(mutex_);
    status_.calibration_message = fmt::format("over {} epochs", judged);
    for (CameraLive& live : live_) live.StartJudging(judged);
  }
  Expected<CalibrationOutcome> outcome = MakeError("calibrator did not run");
  Log()->debug("calibration: starting over {} epochs", store_->stored());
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
      ++status_.calibrations_done;
      status_.calibration = *outcome;
      status_.calibration_message.clear();
      for (size_t i = 0; i < live_.size(); ++i) {
        std::optional<CameraPrecision> figure;
        for (const CameraPrecision& p : outcome->precision) {
          if (p.camera == static_cast<int>(i)) figure = p;
        }
        live_[i].SetJudged(figure, judged);
      }
      Log()->info("calibration written to {} (sigma0 {:.3f} px), report {}",
                  outcome->result.string(), outcome->sigma0_px, outcome->report.string());
    } else {
      status_.calibration_state = "failed";
      ++status_.calibrations_failed;
      status_.calibration_message = outcome.error();
      for (CameraLive& live : live_) live.SetJudgingFailed(outcome.error());
      Log()->warn("calibration failed: {}", outcome.error());
    }
  }
  // The adjustment's matrices are freed by now; glibc would keep their pages
  // mapped, and a daemon that calibrates every few minutes would look as if
  // it grew by its largest calibration.
  ::malloc_trim(0);
  calibrating_ = false;
}

void RigEngine::WaitForCalibration() {
  if (calibration_thread_.joinable()) calibration_thread_.join();
}

DaemonStatus RigEngine::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

std::vector<std::string> RigEngine::TooSmallSummary() const {
  std::lock_guard lock(mutex_);
  std::vector<std::string> out;
  for (size_t i = 0; i < runtime_.size(); ++i) {
    const CameraRuntime& r = runtime_[i];
    if (r.too_small_epochs == 0) continue;
    out.push_back(fmt::format(
        "camera {}: {} (fewer than {} points labelled in {} of the {} stored "
        "epochs)",
        i, r.too_small_warning, config_.live.points_needed, r.too_small_epochs, status_.epochs));
  }
  return out;
}

std::string RigEngine::StatusJson() const {
  const int in_flight = pipeline_ ? pipeline_->in_flight() : 0;
  const uint64_t captured = pipeline_ ? pipeline_->submitted() : 0;
  std::lock_guard lock(mutex_);
  json s = {
      {"ok", true},
      {"state", status_.state},
      {"trigger", TriggerModeName(config_.trigger)},
      {"session", status_.session},
      {"epochs", status_.epochs},
      {"epochs_captured", captured},
      {"epochs_in_flight", in_flight},
      {"epochs_skipped_busy", skipped_busy_},
      {"max_pending_epochs", config_.max_pending_epochs},
      {"source", options_.name},
      {"pid", ::getpid()},
      {"socket", config_.socket.string()},
      {"calibration_dir", config_.calibration.string()},
      {"target_epochs", options_.epoch_limit > 0 ? options_.epoch_limit : config_.calibrate_after},
      {"thresholds", ThresholdsJson(config_.live)}};
  json cal = {{"state", status_.calibration_state},
              {"done", status_.calibrations_done},
              {"failed", status_.calibrations_failed}};
  if (!status_.calibration_message.empty()) cal["message"] = status_.calibration_message;
  if (status_.calibration) {
    cal["result"] = status_.calibration->result.string();
    cal["report"] = status_.calibration->report.string();
    cal["sigma0_px"] = status_.calibration->sigma0_px;
    if (status_.calibration->peak_memory_mb > 0)
      cal["peak_memory_mb"] = status_.calibration->peak_memory_mb;
    json exports = json::array();
    for (const auto& path : status_.calibration->exports) exports.push_back(path.string());
    cal["exports"] = exports;
  }
  s["calibration"] = cal;
  json cams = json::array();
  std::vector<std::string> verdicts;
  for (size_t i = 0; i < camera_stats_.size(); ++i) {
    const capture::CameraStats& st = camera_stats_[i];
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
              {"last_epoch", r.last_epoch}};
    c.update(live_[i].ToJson());
    verdicts.push_back(c["verdict"].get<std::string>());
    if (!r.last_error.empty()) c["last_error"] = r.last_error;
    cams.push_back(c);
  }
  s["cameras"] = cams;
  s["verdict"] = RigVerdict(verdicts);
  return s.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string RigEngine::HandleCommand(const std::string& command) {
  if (command == "status") return StatusJson();
  if (command == "trigger") return TriggerReply();
  if (command == "calibrate") {
    if (!RequestCalibration()) {
      return ErrorReply(calibrating_ ? "a calibration is running already"
                                     : "no stored epochs to calibrate from");
    }
    return json{{"ok", true}, {"state", "running"}}.dump();
  }
  if (command == "reload") return RunOnLoop([this] { return Reload(); });
  if (command.rfind("preview ", 0) == 0) {
    const std::string n = command.substr(8);
    const bool number = !n.empty() && n.size() <= 4 && n.find_first_not_of("0123456789") == n.npos;
    const auto jpeg = number ? PreviewJpeg(std::stoi(n)) : nullptr;
    if (!jpeg) return ErrorReply(fmt::format("no preview of camera '{}' (yet)", n));
    return json{{"ok", true}, {"camera", std::stoi(n)}, {"jpeg", Base64Encode(*jpeg)}}.dump();
  }
  return ErrorReply(
      fmt::format("unknown command '{}' (status, trigger, calibrate, reload, preview N)", command));
}

}  // namespace rigcal::engine
