// SPDX-License-Identifier: Apache-2.0
#pragma once
// Decoding and storing captured epochs off the capture loop.
//
// The loop thread grabs an epoch (its frames are copies: the drivers' buffers
// went back to the cameras at once) and hands it to Submit(), which returns
// at once, so the loop goes straight back to servicing the cameras and the
// control socket. The epoch's frames are decoded on a worker pool, one frame
// per job. Once every frame of an epoch is decoded the epoch is recorded (the
// camera's bytes as sent, epoch.json with timestamps, sequence numbers,
// spread, device ids, controls and detections) and published in the
// EpochStore, in the order the epochs were submitted even when a later one
// finishes decoding first: epoch ids follow capture order, and so do the
// cameras' frame sequence numbers from one stored epoch to the next.
//
// At most `max_in_flight` epochs are held (submitted, not yet finished);
// Submit refuses more, so memory stays bounded when decoding falls behind the
// trigger. The destructor finishes what is in flight. Nothing throws out of
// here: an exception from the decoder becomes that frame's error, one from
// recording or storing becomes the epoch's.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "calib/decode/detect.h"
#include "calib/decode/detections.h"
#include "calib/field/field.h"
#include "capture/epoch.h"
#include "capture/luma.h"
#include "engine/config.h"
#include "engine/epoch_store.h"
#include "engine/worker_pool.h"
#include "util/expected.h"

namespace rigcal::engine {

// One frame decoded: its luma and the markers found in it.
struct DecodedFrame {
  capture::LumaImage luma;
  ImageDetections detections;
};

// Decodes one frame against the field. Called on several worker threads at
// once; may block (the capture loop does not wait for it).
using FrameDecoder =
    std::function<Expected<DecodedFrame>(const capture::EpochFrame& frame, const Field& field)>;

// The daemon's decoder: MJPG, YUYV or GREY to luma (one libturbojpeg
// decompressor per thread), then DetectMarkers with `options`.
FrameDecoder MarkerFrameDecoder(DecodeOptions options = {});

// What an epoch's record needs besides its frames, taken on the loop thread
// when the epoch is captured: a reload meanwhile changes later epochs only.
struct EpochContext {
  std::string trigger;  // "interval", "still", "request", ...
  std::shared_ptr<const Field> field;
  std::vector<std::string> device_ids;  // by camera index
  std::vector<CameraSettings> cameras;  // the config's cameras (controls, pixel size); may be empty
  double pixel_size_mm = 0.0;           // 0 = unknown
};

// How one camera's frame of an epoch went.
struct FrameOutcome {
  int camera = 0;
  std::string error;  // empty: decoded
  int width = 0;      // pixels of the decoded luma
  int height = 0;
  ImageDetections detections;
};

// How an epoch went, once it is finished.
struct EpochOutcome {
  uint64_t sequence = 0;  // capture order, from 0
  std::string trigger;
  std::string id;                    // the stored epoch's id; empty when it was not stored
  std::string error;                 // why it was not stored
  std::vector<FrameOutcome> frames;  // the cameras that delivered a frame, by camera index
  int cameras_stored = 0;
  bool stored() const { return !id.empty(); }
};

struct EpochPipelineOptions {
  size_t threads = 0;     // decoding threads; 0 = one per core
  int max_in_flight = 2;  // epochs held at once, at least 1
  FrameDecoder decoder;   // empty: MarkerFrameDecoder()
};

class EpochPipeline {
 public:
  // Called once per epoch, in submission order, on a worker thread, once the
  // epoch is stored (or failed) and before its ticket's outcome is ready.
  using OnFinished = std::function<void(const EpochOutcome&)>;

  EpochPipeline(EpochStore* store, EpochPipelineOptions options, OnFinished on_finished);
  ~EpochPipeline();  // finishes the epochs in flight, then joins

  EpochPipeline(const EpochPipeline&) = delete;
  EpochPipeline& operator=(const EpochPipeline&) = delete;

  struct Ticket {
    uint64_t sequence = 0;
    std::shared_future<EpochOutcome> outcome;
  };
  // Hands an epoch over and returns at once. Refused (EBUSY, nothing kept)
  // when max_in_flight epochs are in flight; EINVAL for an epoch without frames.
  Expected<Ticket> Submit(capture::GrabbedEpoch epoch, EpochContext context);

  bool full() const;
  int in_flight() const;
  uint64_t submitted() const;  // epochs handed over so far
  int max_in_flight() const;
  void set_max_in_flight(int epochs);  // epochs already in flight stay
  size_t threads() const { return pool_.size(); }

  // Blocks until the first `count` submitted epochs are finished.
  void WaitUntilFinished(uint64_t count);
  // Blocks until every epoch submitted so far is finished.
  void Drain();

 private:
  struct InFlight;
  void DecodeFrame(InFlight& epoch, size_t frame);
  void FrameDone(InFlight& epoch);
  EpochOutcome Record(InFlight& epoch);

  EpochStore* store_;
  FrameDecoder decoder_;
  OnFinished on_finished_;

  mutable std::mutex mutex_;
  std::condition_variable finished_cv_;
  std::deque<std::unique_ptr<InFlight>> pending_;  // submission order
  uint64_t submitted_ = 0;
  uint64_t finished_ = 0;
  int max_in_flight_;
  bool publishing_ = false;  // a worker is storing the finished head of pending_

  WorkerPool pool_;  // last: its jobs use everything above, it goes first
};

}  // namespace rigcal::engine
