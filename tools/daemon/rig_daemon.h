#pragma once
// rigcald's main loop, independent of where the cameras are (V4L2, libcamera,
// the virtual rig) and of how calibration runs:
//
//  - keeps every camera streaming (MultiCamera) and, on a trigger (control
//    socket, fixed interval, or the rig standing still), grabs an epoch: one
//    frame per camera at the same moment;
//  - decodes the markers of the epoch's frames on a worker pool (one frame per
//    thread) and stores the epoch whole: the camera's bytes as sent (MJPEG is
//    never re-compressed; raw formats are stored as lossless PGM luma) and
//    epoch.json with timestamps, sequence numbers, spread, device ids,
//    controls and detections;
//  - once enough epochs are stored, or on request, runs the calibrator in the
//    background at low priority; the calibration in force stays until the
//    new one is written (the calibrator writes atomically);
//  - answers status / trigger / calibrate / reload on the control socket.
//
// Nothing in the loop throws; a camera that fails is reported and the others
// go on.

#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "calib/decode/detect.h"
#include "calib/field/field.h"
#include "capture/grabber.h"
#include "tools/daemon/config.h"
#include "tools/daemon/control_socket.h"
#include "tools/daemon/epoch_store.h"
#include "tools/daemon/still_detector.h"
#include "tools/daemon/systemd_notify.h"
#include "tools/daemon/worker_pool.h"

namespace rigcal::daemon {

// What a calibration run reports back.
struct CalibrationOutcome {
  std::filesystem::path result;  // result.json written
  double sigma0_px = 0.0;
  std::string summary;  // the human summary (Tables 3 and 4 layout)
};

// Runs an adjustment over stored sessions and writes `result` atomically.
using Calibrator = std::function<Expected<CalibrationOutcome>(
    const std::vector<std::filesystem::path>& sessions, const std::filesystem::path& result)>;

// Where in the image a camera has seen labelled markers so far: a coarse
// grid of cells, so an operator sees whether the corners (where distortion
// is largest) are covered.
struct Coverage {
  static constexpr int kCols = 16, kRows = 9;
  std::vector<bool> cells = std::vector<bool>(kCols * kRows, false);
  void Add(double col, double row, int width, int height);
  double Fraction() const;  // 0..1
};

struct CameraRuntime {
  Coverage coverage;
  int markers = 0;  // labelled markers in the last stored epoch
  int coded = 0;
  int unlabelled = 0;
  int decode_failures = 0;  // frames that could not be decoded (corrupt JPEG, ...)
  std::string last_epoch;   // id of the last stored epoch it took part in
  std::string last_error;
};

struct DaemonStatus {
  std::string state;  // "starting", "capturing", "disk full", "stopped"
  std::string session;
  int epochs = 0;
  std::string calibration_state = "idle";  // idle | running | done | failed
  std::string calibration_message;
  std::optional<CalibrationOutcome> calibration;
};

class RigDaemon {
 public:
  // `config_path` is re-read on reload (SIGHUP or the socket's "reload");
  // empty: reload is refused.
  RigDaemon(DaemonConfig config, Field field, std::unique_ptr<capture::MultiCamera> cameras,
            Calibrator calibrator, std::filesystem::path config_path = {},
            DecodeOptions decode_options = {});
  ~RigDaemon();

  // Creates the session, starts the cameras and the control socket.
  Status Start();
  // Runs until `stop` is set. Returns the number of epochs stored.
  int Run(const std::atomic<bool>& stop);
  // Stops the cameras; waits for a running calibration.
  void Shutdown();

  // Control commands (what the socket calls): one JSON line each.
  std::string HandleCommand(const std::string& command);

  // Grabs, decodes and stores one epoch now (the loop's trigger path).
  // Returns the epoch id.
  Expected<std::string> CaptureEpoch(const char* why);
  // Starts a background calibration over the session's epochs; false when
  // one is running already or nothing is stored.
  bool RequestCalibration();
  // Blocks until no calibration is running.
  void WaitForCalibration();
  // Re-reads the config file and the field: trigger settings, calibration
  // threshold and the field take effect at once; camera settings need a
  // restart (said in the reply). On error nothing changes. A JSON line.
  std::string Reload();
  // Asks the loop thread to reload (for a SIGHUP handler: async-signal-safe).
  void RequestReload() { reload_requested_ = true; }

  std::string StatusJson() const;
  DaemonStatus status() const;
  const EpochStore* store() const { return store_.get(); }
  const DaemonConfig& config() const { return config_; }

  // Called on the loop thread after every stored epoch (tests, `rigcal
  // capture`'s live lines).
  std::function<void(const std::string& epoch_id)> on_epoch;
  // Called on the loop thread about twice a second.
  std::function<void()> on_tick;

 private:
  bool DeliversFrames() const;
  // Runs `task` on the loop thread and returns its reply (socket thread).
  std::string RunOnLoop(std::function<std::string()> task);
  void RunLoopTasks();
  void PreviewForStillness(int64_t now_ns);
  void RunCalibration(std::vector<std::filesystem::path> sessions);

  DaemonConfig config_;
  Field field_;
  std::unique_ptr<capture::MultiCamera> cameras_;
  Calibrator calibrator_;
  DecodeOptions decode_options_;
  std::unique_ptr<EpochStore> store_;
  std::unique_ptr<ControlServer> control_;
  std::unique_ptr<WorkerPool> pool_;
  StillDetector still_;
  SystemdNotifier notifier_;

  mutable std::mutex mutex_;  // guards what the socket thread reads and asks
  DaemonStatus status_;
  std::vector<CameraRuntime> runtime_;
  std::deque<std::packaged_task<std::string()>> loop_tasks_;
  std::atomic<bool> running_{false};
  std::atomic<bool> reload_requested_{false};
  std::filesystem::path config_path_;

  std::thread calibration_thread_;
  std::atomic<bool> calibrating_{false};
  bool still_armed_ = true;  // a still trigger needs motion after the last one
  int64_t last_interval_trigger_ns_ = 0;
  int64_t last_preview_ns_ = 0;
  int last_calibrated_epochs_ = 0;
};

}  // namespace rigcal::daemon
