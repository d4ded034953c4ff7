// SPDX-License-Identifier: Apache-2.0
#include "engine/epoch_pipeline.h"

#include <fmt/format.h>

#include <cerrno>
#include <exception>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "calib/epoch/epoch.h"
#include "capture/controls.h"
#include "engine/camera_setup.h"
#include "util/log.h"

namespace rigcal::engine {
namespace {

using json = nlohmann::json;

// Luma as binary PGM: how raw (YUYV, GREY) frames are stored, losslessly.
std::vector<uint8_t> EncodePgm(const capture::LumaImage& luma) {
  const std::string header = fmt::format("P5\n{} {}\n255\n", luma.width, luma.height);
  std::vector<uint8_t> out(header.begin(), header.end());
  out.insert(out.end(), luma.pixels.begin(), luma.pixels.end());
  return out;
}

// The detections of one image in the shape of docs/formats.md's Detections JSON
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

}  // namespace

FrameDecoder MarkerFrameDecoder(DecodeOptions options) {
  return [options](const capture::EpochFrame& frame, const Field& field) -> Expected<DecodedFrame> {
    thread_local capture::LumaDecoder decoder;
    DecodedFrame out;
    if (Status st = decoder.Decode(frame.format, frame.data, &out.luma); !st.ok()) {
      return st.failure();
    }
    const cv::Mat gray(static_cast<int>(out.luma.height), static_cast<int>(out.luma.width), CV_8UC1,
                       out.luma.pixels.data());
    auto detections = DetectMarkers(gray, field, options);
    if (!detections.ok()) return detections.failure();
    out.detections = std::move(*detections);
    return out;
  };
}

struct EpochPipeline::InFlight {
  uint64_t sequence = 0;
  capture::GrabbedEpoch epoch;
  EpochContext context;
  std::vector<std::string> errors;    // by frame; empty: decoded
  std::vector<DecodedFrame> decoded;  // by frame
  size_t frames_left = 0;
  std::promise<EpochOutcome> outcome;
};

EpochPipeline::EpochPipeline(EpochStore* store, EpochPipelineOptions options,
                             OnFinished on_finished)
    : store_(store),
      decoder_(options.decoder ? std::move(options.decoder) : MarkerFrameDecoder()),
      on_finished_(std::move(on_finished)),
      max_in_flight_(std::max(1, options.max_in_flight)),
      pool_(options.threads) {}

EpochPipeline::~EpochPipeline() { Drain(); }

Expected<EpochPipeline::Ticket> EpochPipeline::Submit(capture::GrabbedEpoch epoch,
                                                      EpochContext context) {
  if (epoch.frames.empty()) return MakeError("an epoch without frames", EINVAL);
  auto in_flight = std::make_unique<InFlight>();
  InFlight* e = in_flight.get();
  Ticket ticket;
  {
    std::lock_guard lock(mutex_);
    const int held = static_cast<int>(submitted_ - finished_);
    if (held >= max_in_flight_) {
      return MakeError(fmt::format("{} epochs are still being decoded (max_pending_epochs {})",
                                   held, max_in_flight_),
                       EBUSY);
    }
    e->sequence = submitted_++;
    e->epoch = std::move(epoch);
    e->context = std::move(context);
    e->errors.resize(e->epoch.frames.size());
    e->decoded.resize(e->epoch.frames.size());
    e->frames_left = e->epoch.frames.size();
    ticket.sequence = e->sequence;
    ticket.outcome = e->outcome.get_future().share();
    pending_.push_back(std::move(in_flight));
  }
  // `e` stays valid: it leaves pending_ only once all its frames are done.
  for (size_t i = 0; i < e->epoch.frames.size(); ++i) {
    pool_.Submit([this, e, i] {
      DecodeFrame(*e, i);
      FrameDone(*e);
    });
  }
  return ticket;
}

void EpochPipeline::DecodeFrame(InFlight& e, size_t i) {
  std::string& error = e.errors[i];
  try {
    auto decoded = decoder_(e.epoch.frames[i], *e.context.field);
    if (decoded.ok()) {
      e.decoded[i] = std::move(*decoded);
    } else {
      error = decoded.error();
    }
  } catch (const std::exception& ex) {
    error = fmt::format("decoding failed: {}", ex.what());
  } catch (...) {
    error = "decoding failed with an unknown exception";
  }
  if (error.empty() && e.decoded[i].luma.pixels.empty()) error = "the decoder gave no image";
}

// The worker that completes the head of pending_ stores it and every epoch
// behind it that is complete too; a worker completing a later epoch leaves it
// to that one. So one worker at a time stores, in submission order.
void EpochPipeline::FrameDone(InFlight& e) {
  std::unique_lock lock(mutex_);
  if (--e.frames_left > 0 || publishing_) return;
  publishing_ = true;
  while (!pending_.empty() && pending_.front()->frames_left == 0) {
    std::unique_ptr<InFlight> head = std::move(pending_.front());
    pending_.pop_front();
    lock.unlock();
    EpochOutcome outcome = Record(*head);
    try {
      if (on_finished_) on_finished_(outcome);
    } catch (const std::exception& ex) {
      Log()->error("epoch {}: reporting it failed: {}", outcome.id, ex.what());
    } catch (...) {
      Log()->error("epoch {}: reporting it failed", outcome.id);
    }
    head->epoch = {};  // the frames go before the next epoch is stored
    head->decoded.clear();
    // Counted before the outcome is ready, so whoever sees the outcome sees
    // the room it leaves too.
    lock.lock();
    ++finished_;
    head->outcome.set_value(std::move(outcome));
    finished_cv_.notify_all();
  }
  publishing_ = false;
}

EpochOutcome EpochPipeline::Record(InFlight& e) {
  EpochOutcome outcome;
  bool disk_full_refusal = false;
  outcome.sequence = e.sequence;
  outcome.trigger = e.context.trigger;
  const capture::GrabbedEpoch& epoch = e.epoch;
  const EpochContext& context = e.context;
  auto device = [&](int cam) {
    const size_t c = static_cast<size_t>(cam);
    return c < context.device_ids.size() ? context.device_ids[c] : fmt::format("camera {}", cam);
  };
  for (size_t i = 0; i < epoch.frames.size(); ++i) {
    FrameOutcome f;
    f.camera = epoch.frames[i].camera;
    f.error = e.errors[i];
    f.width = static_cast<int>(e.decoded[i].luma.width);
    f.height = static_cast<int>(e.decoded[i].luma.height);
    outcome.frames.push_back(std::move(f));
  }
  try {
    // Only this worker stores now, so the next id is the one Store gives.
    const std::string id = store_->NextEpochId();
    std::vector<EpochImageData> images;  // metadata only: docs/formats.md's keys
    std::vector<std::vector<uint8_t>> pgm_storage;
    pgm_storage.reserve(epoch.frames.size());
    std::vector<NamedBytes> files;
    json extra_cameras = json::array();
    json left_out = json::array();
    for (int cam : epoch.missing) left_out.push_back({{"index", cam}, {"why", "not streaming"}});
    for (size_t i = 0; i < epoch.frames.size(); ++i) {
      const capture::EpochFrame& frame = epoch.frames[i];
      const DecodedFrame& d = e.decoded[i];
      const size_t cam = static_cast<size_t>(frame.camera);
      if (!e.errors[i].empty()) {
        PrefixedLog(device(frame.camera))
            ->warn("epoch {}: frame {} left out: {}", id, frame.sequence, e.errors[i]);
        left_out.push_back({{"index", frame.camera}, {"why", e.errors[i]}});
        continue;
      }
      const bool mjpeg = frame.format.pixel_format == capture::MakeFourCc('M', 'J', 'P', 'G');
      EpochImageData meta;
      meta.index = frame.camera;
      meta.extension = mjpeg ? "jpg" : "pgm";
      meta.width = static_cast<int>(d.luma.width);
      meta.height = static_cast<int>(d.luma.height);
      if (context.pixel_size_mm > 0) meta.pixel_size_mm = context.pixel_size_mm;
      if (cam < context.cameras.size() && context.cameras[cam].pixel_size_mm) {
        meta.pixel_size_mm = context.cameras[cam].pixel_size_mm;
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
                    {"device", device(frame.camera)},
                    {"pixel_format", capture::FourCcToString(frame.format.pixel_format)},
                    {"markers", static_cast<int>(d.detections.markers.size())},
                    {"coded", coded},
                    {"detections", DetectionsJson(d.detections)}};
      if (cam < context.cameras.size())
        extra["controls"] = ControlsJson(ToCameraControls(context.cameras[cam]));
      extra_cameras.push_back(extra);
    }
    if (files.empty()) {
      outcome.error = fmt::format("epoch {}: no camera delivered a usable frame", id);
    } else {
      json doc = json::parse(FormatEpochJson(id, images));
      for (size_t i = 0; i < doc["cameras"].size(); ++i) doc["cameras"][i].update(extra_cameras[i]);
      doc["session"] = store_->session_name();
      doc["trigger"] = context.trigger;
      doc["trigger_ns"] = epoch.trigger_ns;
      doc["reference_ns"] = epoch.reference_ns;
      doc["spread_ns"] = epoch.spread_ns;
      doc["attempts"] = epoch.attempts;
      doc["left_out"] = left_out;
      const std::string metadata = doc.dump(2, ' ', false, json::error_handler_t::replace) + "\n";
      files.push_back({std::string(kEpochMetadataFile),
                       {reinterpret_cast<const std::byte*>(metadata.data()), metadata.size()}});
      Log()->debug("epoch {}: storing {} files", id, files.size());
      auto stored = store_->Store(files);
      if (stored.ok()) {
        outcome.id = *stored;
        outcome.cameras_stored = static_cast<int>(images.size());
      } else {
        outcome.error = stored.error();
        // The store said "disk full" (or "folder gone") once when it
        // happened; not again per trigger.
        disk_full_refusal = store_->refusing();
      }
    }
  } catch (const std::exception& ex) {
    outcome.error = fmt::format("epoch not stored: {}", ex.what());
  }
  if (outcome.stored()) {
    for (size_t i = 0; i < epoch.frames.size(); ++i) {
      outcome.frames[i].detections = std::move(e.decoded[i].detections);
    }
    Log()->info("epoch {} ({}): {} cameras, spread {:.2f} ms", outcome.id, context.trigger,
                outcome.cameras_stored, static_cast<double>(epoch.spread_ns) * 1e-6);
  } else if (disk_full_refusal) {
    Log()->debug("{} epoch not stored: {}", context.trigger, outcome.error);
  } else {
    Log()->warn("{} epoch not stored: {}", context.trigger, outcome.error);
  }
  return outcome;
}

bool EpochPipeline::full() const {
  std::lock_guard lock(mutex_);
  return static_cast<int>(submitted_ - finished_) >= max_in_flight_;
}

int EpochPipeline::in_flight() const {
  std::lock_guard lock(mutex_);
  return static_cast<int>(submitted_ - finished_);
}

uint64_t EpochPipeline::submitted() const {
  std::lock_guard lock(mutex_);
  return submitted_;
}

int EpochPipeline::max_in_flight() const {
  std::lock_guard lock(mutex_);
  return max_in_flight_;
}

void EpochPipeline::set_max_in_flight(int epochs) {
  std::lock_guard lock(mutex_);
  max_in_flight_ = std::max(1, epochs);
}

void EpochPipeline::WaitUntilFinished(uint64_t count) {
  std::unique_lock lock(mutex_);
  finished_cv_.wait(lock, [&] { return finished_ >= count; });
}

void EpochPipeline::Drain() {
  std::unique_lock lock(mutex_);
  const uint64_t count = submitted_;
  finished_cv_.wait(lock, [&] { return finished_ >= count; });
}

}  // namespace rigcal::engine
