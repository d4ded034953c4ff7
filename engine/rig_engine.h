// SPDX-License-Identifier: Apache-2.0
#pragma once
// rigcald's main loop, independent of where the cameras are (V4L2, libcamera,
// the virtual rig) and of how calibration runs:
//
//  - keeps every camera streaming (MultiCamera) and, on a trigger (control
//    socket, fixed interval, or the rig standing still), grabs an epoch: one
//    frame per camera at the same moment;
//  - hands the epoch to the EpochPipeline and goes straight back to the
//    cameras: its markers are decoded on a worker pool (one frame per
//    thread) while the loop keeps dequeuing and requeuing every camera's
//    buffers, and it is stored whole, in capture order: the camera's bytes as
//    sent (MJPEG is never re-compressed; raw formats are stored as lossless
//    PGM luma) and epoch.json with timestamps, sequence numbers, spread,
//    device ids, controls and detections;
//  - holds at most `max_pending_epochs` epochs in flight: an interval or
//    socket trigger beyond that is skipped with one warning line and counted
//    (status "epochs_skipped_busy"); the still trigger waits for room instead
//    (the rig is still standing there);
//  - once enough epochs are stored, or on request, runs the calibrator in the
//    background at low priority over every epoch captured before the
//    request; the calibration in force stays until the new one is written
//    (the calibrator writes atomically);
//  - answers status / trigger / calibrate / reload on the control socket;
//  - on stop, finishes the epochs in flight (stored whole, or not at all).
//
// Nothing in the loop throws; a camera that fails is reported and the others
// go on.

#include <atomic>
#include <condition_variable>
#include <deque>
#include <filesystem>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "calib/field/field.h"
#include "capture/grabber.h"
#include "engine/config.h"
#include "engine/control_socket.h"
#include "engine/epoch_pipeline.h"
#include "engine/epoch_store.h"
#include "engine/live_status.h"
#include "engine/still_detector.h"
#include "engine/worker_pool.h"

namespace rigcal::engine {

// What a calibration run reports back.
struct CalibrationOutcome {
  std::filesystem::path result;  // result.json written
  double sigma0_px = 0.0;
  std::string summary;           // the human summary (Tables 3 and 4 layout)
  std::filesystem::path report;  // report.html written beside result.json (rigcal report)
  std::vector<std::filesystem::path> exports;  // [calibration] exports written beside result.json
  // Per camera where its covariance was there to judge it; the live
  // verdict's precision (live_status.h).
  std::vector<CameraPrecision> precision;
  // The peak resident memory of the process that calibrated, MB; 0 where the
  // calibration ran in the daemon's own (tests' calibrators).
  double peak_memory_mb = 0.0;
};

// Runs an adjustment over stored sessions and writes `result` atomically.
using Calibrator = std::function<Expected<CalibrationOutcome>(
    const std::vector<std::filesystem::path>& sessions, const std::filesystem::path& result)>;

struct CameraRuntime {
  int markers = 0;  // labelled markers in the last stored epoch
  int coded = 0;
  int unlabelled = 0;
  int decode_failures = 0;  // frames that could not be decoded (corrupt JPEG, ...)
  std::string last_epoch;   // id of the last stored epoch it took part in
  std::string last_error;
  bool too_small_said = false;  // warned that its markers are too small to read
  // Stored epochs in which it labelled fewer than points_needed while
  // markers were seen but too small to read, and the last such warning.
  int too_small_epochs = 0;
  std::string too_small_warning;
};

struct DaemonStatus {
  std::string state;  // "starting", "capturing", "disk full", "stopping", "stopped"
  std::string session;
  int epochs = 0;
  std::string calibration_state = "idle";  // idle | running | done | failed
  std::string calibration_message;
  int calibrations_done = 0;    // since start
  int calibrations_failed = 0;  // since start
  std::optional<CalibrationOutcome> calibration;
};

// What the engine tells whoever runs it: rigcald's service-manager
// notification, `rigcal capture`'s live lines, tests. Every call is on the
// loop thread; an observer must not block it (the cameras wait). The
// defaults do nothing.
class RigEngineObserver {
 public:
  virtual ~RigEngineObserver() = default;
  // Start succeeded: the session is open, the cameras stream and the control
  // socket (when asked for) listens. `status`: "capturing into <session>".
  virtual void OnStarted(const std::string& status) { (void)status; }
  // After every stored epoch, in capture order, once its status is in (also
  // for the epochs Run finishes after `stop`).
  virtual void OnEpochStored(const std::string& epoch_id) { (void)epoch_id; }
  // About twice a second. `delivering`: at least one camera delivers frames
  // (a service watchdog is fed only then, so that a stuck rig is restarted).
  virtual void OnTick(bool delivering) { (void)delivering; }
  // Every five seconds: "N epochs in <session> (K decoding); calibration S".
  virtual void OnStatusLine(const std::string& line) { (void)line; }
  // Run was told to stop; the epochs in flight are being finished.
  virtual void OnStopping() {}
};

// An observer made of functions, for a caller that needs one or two of them.
struct RigEngineCallbacks : RigEngineObserver {
  std::function<void(const std::string& epoch_id)> epoch_stored;
  std::function<void()> tick;
  void OnEpochStored(const std::string& epoch_id) override {
    if (epoch_stored) epoch_stored(epoch_id);
  }
  void OnTick(bool) override {
    if (tick) tick();
  }
};

// How the engine is run, beside the config file's settings.
struct RigEngineOptions {
  // What the status calls this ("rigcald", "rigcal capture").
  std::string name = "rigcald";
  // No trigger is taken once this many epochs were captured (0: no limit),
  // so `rigcal capture --epochs N` stores N, not N plus those in flight.
  int epoch_limit = 0;
  // Listen on config.socket for status / trigger / calibrate / reload. Off:
  // the caller drives the engine through HandleCommand only.
  bool control_socket = true;
  // Re-read on reload (SIGHUP or the socket's "reload"); empty: reload is
  // refused.
  std::filesystem::path config_path;
  // Decodes each frame; empty: markers with the default DecodeOptions.
  FrameDecoder decoder;
};

class RigEngine {
 public:
  RigEngine(DaemonConfig config, Field field, std::unique_ptr<capture::MultiCamera> cameras,
            Calibrator calibrator, RigEngineOptions options = {});
  ~RigEngine();

  // `observer` is told what the loop does (not owned; it outlives the
  // engine's Run and Shutdown). Before Start.
  void AddObserver(RigEngineObserver* observer);

  // Creates the session, starts the cameras and, when asked for, the control
  // socket.
  Status Start();
  // Runs until `stop` is set, then finishes the epochs in flight (observers
  // hear of them). Returns the number of epochs stored.
  int Run(const std::atomic<bool>& stop);
  // Finishes the epochs in flight, waits for a running calibration, stops the
  // cameras.
  void Shutdown();

  // Control commands (what the socket calls): one JSON line each.
  std::string HandleCommand(const std::string& command);

  // The loop's trigger path: grabs an epoch now and hands it to the decoders;
  // returns at once with a ticket whose outcome is ready once the epoch is
  // stored (or failed). Refused, counted as skipped (EBUSY), when
  // max_pending_epochs epochs are in flight. On the loop thread, or with no
  // loop running.
  Expected<EpochPipeline::Ticket> TriggerEpoch(const char* why);
  // Epochs grabbed and handed to the decoders, and of those the ones not yet
  // stored or failed.
  int epochs_captured() const;
  int epochs_in_flight() const;
  // TriggerEpoch, then services the cameras until the epoch is stored, and
  // tells the observers. For callers that drive the daemon without Run (tests,
  // tools); never while Run runs. Returns the epoch id.
  Expected<std::string> CaptureEpoch(const char* why);
  // Starts a background calibration over the session's epochs, every epoch
  // captured so far included (it waits for those still decoding); false when
  // one is running already or nothing is stored or in flight.
  bool RequestCalibration();
  // With judge_precision: every camera's counts are enough, some camera's
  // precision is not yet, and epochs were stored since the last calibration
  // (which the loop then starts, to judge it).
  bool PrecisionToJudge() const;
  // Blocks until no calibration is running.
  void WaitForCalibration();
  // Re-reads the config file and the field: trigger settings, calibration
  // threshold and the field take effect at once; camera settings need a
  // restart (said in the reply). On error nothing changes. A JSON line.
  std::string Reload();
  // Asks the loop thread to reload (for a SIGHUP handler: async-signal-safe).
  void RequestReload() { reload_requested_ = true; }

  // Camera `index`'s latest preview JPEG (detections drawn); null when it has
  // none yet. Any thread.
  std::shared_ptr<const std::string> PreviewJpeg(int index) const;

  // Status, as the socket's "status" answers it. Camera figures are those the
  // loop thread last saw (it refreshes them as it services the cameras).
  std::string StatusJson() const;
  DaemonStatus status() const;
  // For each camera that labelled too few points in a stored epoch because
  // its markers were too small to read: "camera I: <TooSmallWarning> (fewer
  // than 6 points labelled in N of the M stored epochs)". Empty when none
  // did. Any thread.
  std::vector<std::string> TooSmallSummary() const;
  std::vector<capture::CameraStats> camera_stats() const;
  const EpochStore* store() const { return store_.get(); }
  const DaemonConfig& config() const { return config_; }

  const RigEngineOptions& options() const { return options_; }

 private:
  bool DeliversFrames() const;
  // Copies the cameras' statistics for the other threads (loop thread);
  // `force`: also when the last copy is recent.
  void RefreshCameraStats(bool force);
  // Tells the observers of the epochs stored since (loop thread).
  void FireStoredEpochs();
  // The pipeline's report of a finished epoch (worker thread).
  void OnEpochFinished(const EpochOutcome& outcome);
  // Its bookkeeping (mutex_ held); the cameras to warn about small markers go to `too_small`.
  void RecordEpoch(const EpochOutcome& outcome,
                   std::vector<std::pair<int, std::string>>* too_small);
  // The warning for a camera whose markers are seen but too small to read
  // (calib/decode/too_small.h) and that labels fewer than points_needed;
  // once until it labels enough again, else empty (mutex_ held).
  std::string TooSmallNotice(int camera, const ImageDetections& detections);
  std::string TriggerReply();
  // Runs `task` on the loop thread and returns its reply (socket thread).
  std::string RunOnLoop(std::function<std::string()> task);
  // Refuses tasks from now on and answers those already queued (loop thread).
  void StopTakingLoopTasks();
  void RunLoopTasks();
  // The still trigger's preview: grabs frames of every camera on the loop
  // thread and hands them to preview_pool_ to decode; ApplyPreview feeds the
  // decoded frames to the still detector (loop thread) and takes the epoch
  // when every camera stands still.
  // Previews also run, at config.live.preview_hz, for the live figures: the
  // frames' markers are decoded (`markers`) and each camera's CameraLive
  // gets the result, on preview_pool_'s one low-priority thread.
  void StartPreview(bool markers);
  void ApplyPreview(bool may_trigger);
  void RunCalibration(std::vector<std::filesystem::path> sessions, uint64_t captured);

  DaemonConfig config_;
  std::shared_ptr<const Field> field_;  // epochs in flight keep the one they were captured with
  std::unique_ptr<capture::MultiCamera> cameras_;
  Calibrator calibrator_;
  RigEngineOptions options_;
  std::vector<RigEngineObserver*> observers_;
  std::unique_ptr<EpochStore> store_;
  std::unique_ptr<ControlServer> control_;
  StillDetector still_;

  mutable std::mutex mutex_;  // guards what the socket thread reads and asks
  DaemonStatus status_;
  std::vector<CameraRuntime> runtime_;
  std::vector<CameraLive> live_;  // by camera index
  uint64_t preview_seq_ = 0;
  std::vector<capture::CameraStats> camera_stats_;
  std::deque<std::string> stored_ids_;  // for the observers
  uint64_t skipped_busy_ = 0;
  std::deque<std::packaged_task<std::string()>> loop_tasks_;
  bool running_ = false;  // the loop takes tasks (guarded by mutex_)
  std::atomic<bool> reload_requested_{false};

  std::thread calibration_thread_;
  std::atomic<bool> calibrating_{false};
  bool still_armed_ = true;  // a still trigger needs motion after the last one
  int64_t last_interval_trigger_ns_ = 0;
  int64_t last_preview_ns_ = 0;
  int64_t last_marker_preview_ns_ = 0;
  int64_t last_stats_ns_ = 0;
  std::atomic<int> last_calibrated_epochs_{0};

  // A decoded preview: luma of every camera's frame, with its time.
  struct PreviewFrame {
    int camera = 0;
    int64_t timestamp_ns = 0;
    capture::LumaImage luma;
  };
  struct Preview {
    int64_t reference_ns = 0;
    std::vector<PreviewFrame> frames;
  };
  std::mutex preview_mutex_;
  std::optional<Preview> preview_done_;  // decoded, not yet applied
  bool preview_in_flight_ = false;       // loop thread

  // Last: their workers report into what is above, so they go first.
  std::unique_ptr<WorkerPool> preview_pool_;
  std::unique_ptr<EpochPipeline> pipeline_;
};

}  // namespace rigcal::engine
