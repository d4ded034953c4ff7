// SPDX-License-Identifier: Apache-2.0
#pragma once
// Grabbing from all cameras at once.
//
// MultiCamera is what the rest of rigcal sees: start the cameras, ask for
// epochs, read per-camera statistics. V4l2Grabber implements it with one
// poll(2) loop over every V4L2 node (no thread per camera); the libcamera
// backend (capture/libcamera/) implements it too.
//
// Faults never stop the other cameras: an unplugged camera (-ENODEV) is
// marked lost, closed, and re-opened — found again by its stable id — when
// it returns; -EIO and stalls restart the camera's stream; frames flagged
// V4L2_BUF_FLAG_ERROR are counted and skipped; sequence gaps are counted as
// drops; timestamps that jump are counted. Nothing in the loop throws.

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "capture/controls.h"
#include "capture/epoch.h"
#include "capture/v4l2_device.h"
#include "capture/v4l2_io.h"
#include "util/expected.h"

namespace spdlog {
class logger;
}

namespace rigcal::capture {

struct CameraConfig {
  std::string id;    // stable camera id (discovery.h); names the camera in logs
  std::string path;  // its device node now
  FourCc pixel_format = MakeFourCc('M', 'J', 'P', 'G');
  uint32_t width = 1920;
  uint32_t height = 1080;
  Fraction interval{1, 30};  // time per frame
  uint32_t buffers = 4;      // MMAP buffers, at least 4
  CameraControls controls;
};

struct GrabberOptions {
  // Epoch tolerance: a frame belongs to an epoch when its timestamp is within
  // this of the reference time. 0: half the longest frame period.
  int64_t tolerance_ns = 0;
  // How often a lost camera is looked for again.
  int64_t reopen_interval_ns = 1'000'000'000;
  // A streaming camera silent for this long is restarted. 0: max(2 s, 10 periods).
  int64_t stall_timeout_ns = 0;
  // Longest single poll(2) wait; bounds how late reopen attempts run.
  int poll_timeout_ms = 100;
  // Finds a camera's node from its id when it is re-opened (after an unplug
  // it may come back under another /dev/videoN). Unset: CameraConfig::path.
  std::function<std::string(const std::string& id)> resolve_path;

  // Empty when valid, else what is wrong.
  Status Validate() const;
};

struct CameraStats {
  std::string id;
  bool streaming = false;
  Format format;                 // as negotiated
  Fraction interval;             // as negotiated
  uint64_t frames = 0;           // good frames dequeued
  uint64_t dropped = 0;          // missing sequence numbers
  uint64_t error_frames = 0;     // V4L2_BUF_FLAG_ERROR
  uint64_t io_errors = 0;        // -EIO (and other unexpected errors) from DQBUF/QBUF
  uint64_t timestamp_jumps = 0;  // interval off by more than half a period, or backwards
  uint64_t stalls = 0;           // restarts after silence
  uint64_t stream_restarts = 0;
  uint64_t lost = 0;  // -ENODEV
  uint64_t reopened = 0;
  int64_t first_timestamp_ns = 0;
  int64_t last_timestamp_ns = 0;
  // Frames per second over the good frames' timestamps.
  double MeasuredFps() const;
};

class MultiCamera {
 public:
  virtual ~MultiCamera() = default;
  // Opens, configures and starts every camera. Fails (one line per problem,
  // naming the camera) when a camera cannot be set up as asked.
  virtual Status Start() = 0;
  // Triggers an epoch now and runs the capture loop until it is complete.
  // 0, -ETIMEDOUT, or -ENODEV when no camera is streaming.
  virtual int GrabEpoch(GrabbedEpoch* epoch, int64_t timeout_ns) = 0;
  // Keeps every camera streaming between epochs (dequeues and requeues, so
  // the drivers never run out of buffers and drops stay meaningful), waiting
  // up to `timeout_ms`. Backends that stream on threads of their own just wait.
  virtual void Service(int timeout_ms) {
    std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
  }
  virtual void Stop() = 0;
  virtual int camera_count() const = 0;
  virtual std::vector<CameraStats> Stats() const = 0;
  // The epoch tolerance in use after Start; 0 when the backend does not say.
  virtual int64_t tolerance_ns() const { return 0; }
};

// "USB bandwidth limit ..." for ENOSPC at STREAMON, the errno text otherwise.
std::string DescribeStreamOnError(int error, const CameraConfig& config);

class V4l2Grabber final : public MultiCamera {
 public:
  V4l2Grabber(V4l2Io& io, std::vector<CameraConfig> cameras, GrabberOptions options = {});
  ~V4l2Grabber() override;

  Status Start() override;
  int GrabEpoch(GrabbedEpoch* epoch, int64_t timeout_ns) override;
  void Service(int timeout_ms) override { Step(timeout_ms); }
  void Stop() override;
  int camera_count() const override { return static_cast<int>(cameras_.size()); }
  std::vector<CameraStats> Stats() const override;

  // One turn of the loop: waits up to `timeout_ms` for frames, services every
  // ready camera, retries lost ones that are due. For streaming without epochs.
  void Step(int timeout_ms);

  int64_t tolerance_ns() const override { return tolerance_ns_; }

 private:
  struct Camera;
  Status OpenAndStart(Camera& camera, bool first_time);
  void Service(Camera& camera, short revents);
  bool HandleFrame(Camera& camera, const Frame& frame);
  void RestartStream(Camera& camera, const char* why);
  void MarkLost(Camera& camera, int error);
  void Maintain(int64_t now_ns);
  int64_t PeriodNs(const Camera& camera) const;

  V4l2Io& io_;
  GrabberOptions options_;
  std::vector<std::unique_ptr<Camera>> cameras_;
  EpochAssembler assembler_;
  int64_t tolerance_ns_ = 0;
  int64_t longest_period_ns_ = 0;
  std::vector<pollfd> pollfds_;
  std::vector<int> poll_cameras_;
  std::vector<bool> streaming_;
};

}  // namespace rigcal::capture
