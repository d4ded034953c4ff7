// SPDX-License-Identifier: Apache-2.0
#pragma once
// Epochs: one frame from each camera, taken at the same moment.
//
// Webcams free-run, each with its own phase. On a trigger at time t the
// assembler sets a reference time r = t + tolerance and takes, from each
// camera, the first frame whose timestamp lies in [r - tolerance,
// r + tolerance]. With the default tolerance of half a frame period that
// window is exactly one period long, so every camera that delivers all its
// frames has one in it. A camera whose next frame lands after the window
// (it dropped the one inside) restarts the attempt one period later; the
// spread (latest minus earliest timestamp) is recorded with the epoch.
// Backend-independent: the V4L2 grabber and the libcamera backend share it.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "capture/v4l2_device.h"

namespace rigcal::capture {

struct EpochFrame {
  int camera = 0;             // index of the camera in the grabber's list
  uint32_t sequence = 0;      // the driver's frame sequence number
  int64_t timestamp_ns = 0;   // CLOCK_MONOTONIC
  Format format;              // how to read `data`
  std::vector<uint8_t> data;  // a copy of the frame (the driver's buffer went back)
};

// The frames of one trigger, one per camera, taken at the same moment (the
// stored epoch, epoch.json and its images, is calib/epoch's Epoch).
struct GrabbedEpoch {
  uint64_t index = 0;              // counts epochs of one grabber from 0
  int64_t trigger_ns = 0;          // when it was requested
  int64_t reference_ns = 0;        // the common reference time the frames are close to
  int64_t spread_ns = 0;           // latest minus earliest frame timestamp
  int attempts = 0;                // windows tried (1 unless a camera missed one)
  std::vector<EpochFrame> frames;  // one per camera that was streaming, by camera index
  std::vector<int> missing;        // cameras that were not streaming (lost, restarting)
};

class EpochAssembler {
 public:
  explicit EpochAssembler(int camera_count);

  // Starts collecting for a trigger at `trigger_ns`. `period_ns` is how far
  // the window moves when a camera misses it.
  void Trigger(int64_t trigger_ns, int64_t tolerance_ns, int64_t period_ns);
  bool pending() const { return pending_; }
  int64_t reference_ns() const { return reference_ns_; }

  // Offers a frame. Copies it and returns true when it is the camera's frame
  // for the epoch; false when it is not wanted (no trigger, too early, or the
  // camera already has one).
  bool Offer(int camera, uint32_t sequence, int64_t timestamp_ns, const Format& format,
             std::span<const uint8_t> data);

  // Forgets what a camera contributed (it stopped streaming).
  void Discard(int camera);

  // When every camera marked in `streaming` has its frame (and at least one
  // does), moves the epoch into *epoch (reusing its frame storage) and
  // returns true.
  bool TryComplete(const std::vector<bool>& streaming, GrabbedEpoch* epoch);

 private:
  struct Slot {
    bool filled = false;
    EpochFrame frame;
  };
  void MoveWindow();

  std::vector<Slot> slots_;
  bool pending_ = false;
  int64_t trigger_ns_ = 0;
  int64_t reference_ns_ = 0;
  int64_t tolerance_ns_ = 0;
  int64_t period_ns_ = 0;
  int attempts_ = 0;
  uint64_t next_index_ = 0;
};

}  // namespace rigcal::capture
