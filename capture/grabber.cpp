// SPDX-License-Identifier: Apache-2.0
#include "capture/grabber.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <sstream>

#include "util/log.h"

namespace rigcal::capture {
namespace {

std::string ErrnoText(int negative_errno) { return std::strerror(-negative_errno); }

std::string FormatText(FourCc pf, uint32_t w, uint32_t h) {
  return std::to_string(w) + "x" + std::to_string(h) + " " + FourCcToString(pf);
}

std::string IntervalText(Fraction f) {
  return std::to_string(f.numerator) + "/" + std::to_string(f.denominator) + " s";
}

}  // namespace

Status GrabberOptions::Validate() const {
  if (tolerance_ns < 0) return MakeError("epoch tolerance must not be negative");
  if (reopen_interval_ns <= 0) return MakeError("reopen interval must be positive");
  if (stall_timeout_ns < 0) return MakeError("stall timeout must not be negative");
  if (poll_timeout_ms <= 0) return MakeError("poll timeout must be positive");
  return OkStatus();
}

double CameraStats::MeasuredFps() const {
  if (frames < 2 || last_timestamp_ns <= first_timestamp_ns) return 0.0;
  return static_cast<double>(frames - 1) * 1e9 /
         static_cast<double>(last_timestamp_ns - first_timestamp_ns);
}

std::string DescribeStreamOnError(int error, const CameraConfig& config) {
  if (error == -ENOSPC) {
    const double fps =
        config.interval.numerator
            ? static_cast<double>(config.interval.denominator) / config.interval.numerator
            : 0.0;
    std::ostringstream s;
    s << "USB bandwidth limit: the USB bus cannot carry this stream ("
      << FormatText(config.pixel_format, config.width, config.height) << " at " << fps
      << " fps) next to the others; use MJPG rather than raw formats, put fewer cameras on "
         "each USB controller, or lower the resolution or frame rate";
    return s.str();
  }
  return "cannot start streaming: " + ErrnoText(error);
}

struct V4l2Grabber::Camera {
  Camera(V4l2Io& io, int i, CameraConfig c)
      : index(i), config(std::move(c)), device(io), log(PrefixedLog(config.id)) {
    stats.id = config.id;
  }
  int index;
  CameraConfig config;
  V4l2Device device;
  std::shared_ptr<spdlog::logger> log;
  CameraStats stats;
  bool streaming = false;
  bool have_last = false;
  uint32_t last_sequence = 0;
  int64_t last_timestamp_ns = 0;
  int64_t last_frame_at_ns = 0;  // loop time of the last frame (or of the stream start)
  int64_t next_reopen_ns = 0;
  bool warned_clock = false;
  std::string parked_reason;  // why it is not streaming, said once
};

V4l2Grabber::V4l2Grabber(V4l2Io& io, std::vector<CameraConfig> cameras, GrabberOptions options)
    : io_(io), options_(std::move(options)), assembler_(static_cast<int>(cameras.size())) {
  for (size_t i = 0; i < cameras.size(); ++i) {
    cameras_.push_back(std::make_unique<Camera>(io_, static_cast<int>(i), std::move(cameras[i])));
  }
  streaming_.assign(cameras_.size(), false);
}

V4l2Grabber::~V4l2Grabber() { Stop(); }

int64_t V4l2Grabber::PeriodNs(const Camera& camera) const {
  const Fraction f =
      camera.stats.interval.denominator ? camera.stats.interval : camera.config.interval;
  return static_cast<int64_t>(f.Seconds() * 1e9);
}

Status V4l2Grabber::OpenAndStart(Camera& c, bool first_time) {
  const CameraConfig& cfg = c.config;
  std::string path = cfg.path;
  if (!first_time && options_.resolve_path) path = options_.resolve_path(cfg.id);
  if (path.empty()) return MakeError(cfg.id + ": not present");
  auto fail = [&c](std::string message) {
    c.device.Close();
    return Status(MakeError(c.config.id + ": " + message));
  };
  if (const int r = c.device.Open(path); r < 0) {
    return fail("cannot open " + path + ": " +
                (r == -ENOTTY ? "not a video capture node" : ErrnoText(r)));
  }
  Format format{cfg.pixel_format, cfg.width, cfg.height};
  if (const int r = c.device.SetFormat(&format); r < 0)
    return fail("VIDIOC_S_FMT: " + ErrnoText(r));
  if (format.pixel_format != cfg.pixel_format || format.width != cfg.width ||
      format.height != cfg.height) {
    return fail("camera does not offer " + FormatText(cfg.pixel_format, cfg.width, cfg.height) +
                " (the driver chose " +
                FormatText(format.pixel_format, format.width, format.height) + ")");
  }
  Fraction interval = cfg.interval;
  if (const int r = c.device.SetFrameInterval(&interval); r < 0) {
    return fail("VIDIOC_S_PARM: " + ErrnoText(r));
  }
  if (!(interval == cfg.interval)) {
    c.log->warn("frame interval {} asked, the driver chose {}", IntervalText(cfg.interval),
                IntervalText(interval));
  }
  for (const ControlOutcome& o : ApplyControls(c.device, cfg.controls)) {
    if (o.matches()) {
      c.log->debug("{}", DescribeOutcome(o));
    } else {
      c.log->warn("{}", DescribeOutcome(o));
    }
  }
  if (const int r = c.device.StartStreaming(std::max<uint32_t>(cfg.buffers, 4)); r < 0) {
    return fail(DescribeStreamOnError(r, cfg));
  }
  c.stats.format = format;
  c.stats.interval = interval;
  c.streaming = true;
  c.have_last = false;
  c.last_frame_at_ns = io_.MonotonicNowNs();
  c.parked_reason.clear();
  c.log->info("streaming {} at {} from {} ({} buffers)",
              FormatText(format.pixel_format, format.width, format.height), IntervalText(interval),
              path, c.device.buffer_count());
  return OkStatus();
}

Status V4l2Grabber::Start() {
  if (const Status problem = options_.Validate(); !problem.ok()) {
    return MakeError("grabber options: " + problem.error());
  }
  if (cameras_.empty()) return MakeError("no cameras to grab from");
  std::string errors;
  for (auto& c : cameras_) {
    if (c->config.buffers < 4) {
      errors += (errors.empty() ? "" : "\n") + c->config.id + ": at least 4 buffers are needed";
      continue;
    }
    if (Status s = OpenAndStart(*c, true); !s.ok())
      errors += (errors.empty() ? "" : "\n") + s.error();
  }
  if (!errors.empty()) {
    Stop();
    return MakeError(errors);
  }
  longest_period_ns_ = 0;
  for (const auto& c : cameras_) longest_period_ns_ = std::max(longest_period_ns_, PeriodNs(*c));
  tolerance_ns_ = options_.tolerance_ns > 0 ? options_.tolerance_ns : longest_period_ns_ / 2;
  return OkStatus();
}

void V4l2Grabber::Stop() {
  for (auto& c : cameras_) {
    c->device.Close();
    c->streaming = false;
  }
}

std::vector<CameraStats> V4l2Grabber::Stats() const {
  std::vector<CameraStats> out;
  for (const auto& c : cameras_) {
    out.push_back(c->stats);
    out.back().streaming = c->streaming;
  }
  return out;
}

// Not streaming until Maintain() gets it back: closed, so the driver can
// reconnect it (vivid, for one, re-registers a node only once all its file
// handles are closed).
void V4l2Grabber::MarkLost(Camera& c, int error) {
  if (error == -ENODEV) {
    ++c.stats.lost;
    c.log->warn(
        "lost (ENODEV: unplugged or reset); the other cameras go on, this one is re-opened "
        "when it returns");
  }
  c.device.Close();
  c.streaming = false;
  assembler_.Discard(c.index);
  c.next_reopen_ns = io_.MonotonicNowNs() + options_.reopen_interval_ns;
}

void V4l2Grabber::RestartStream(Camera& c, const char* why) {
  ++c.stats.stream_restarts;
  c.log->warn("{}: restarting the stream", why);
  c.device.StopStreaming();
  assembler_.Discard(c.index);
  c.have_last = false;
  c.last_frame_at_ns = io_.MonotonicNowNs();
  if (const int r = c.device.StartStreaming(std::max<uint32_t>(c.config.buffers, 4)); r < 0) {
    if (r != -ENODEV) {
      c.parked_reason = DescribeStreamOnError(r, c.config);
      c.log->warn("{}; retrying every {} ms", c.parked_reason,
                  options_.reopen_interval_ns / 1'000'000);
    }
    MarkLost(c, r);
  }
}

bool V4l2Grabber::HandleFrame(Camera& c, const Frame& frame) {
  const int64_t now = io_.MonotonicNowNs();
  c.last_frame_at_ns = now;
  int64_t ts = frame.timestamp_ns;
  if (!frame.monotonic) {
    // Grouping needs one clock for all cameras; dequeue time is the next best.
    if (!c.warned_clock)
      c.log->warn("driver timestamps are not CLOCK_MONOTONIC; using dequeue time");
    c.warned_clock = true;
    ts = now;
  }
  const int64_t period = PeriodNs(c);
  if (c.have_last) {
    const uint32_t step = frame.sequence - c.last_sequence;  // wraps like the driver's counter
    if (step > 1 && step < (1u << 31)) {
      c.stats.dropped += step - 1;
      c.log->debug("{} frame(s) dropped before sequence {}", step - 1, frame.sequence);
    }
    const int64_t dt = ts - c.last_timestamp_ns;
    const int64_t expected = static_cast<int64_t>(step) * period;
    if (dt <= 0 || std::abs(dt - expected) > period / 2) {
      ++c.stats.timestamp_jumps;
      c.log->warn("timestamp jumped by {:.3f} ms over {} frame(s) (expected {:.3f} ms)", dt / 1e6,
                  step, expected / 1e6);
    }
  }
  c.have_last = true;
  c.last_sequence = frame.sequence;
  c.last_timestamp_ns = ts;
  if (frame.error) {
    ++c.stats.error_frames;
    c.log->debug("frame {} flagged V4L2_BUF_FLAG_ERROR, skipped", frame.sequence);
  } else {
    if (c.stats.frames == 0) c.stats.first_timestamp_ns = ts;
    ++c.stats.frames;
    c.stats.last_timestamp_ns = ts;
    assembler_.Offer(c.index, frame.sequence, ts, c.stats.format, frame.data);
  }
  if (const int r = c.device.RequeueFrame(frame.index); r < 0) {
    if (r == -ENODEV) {
      MarkLost(c, r);
    } else {
      ++c.stats.io_errors;
      c.log->warn("VIDIOC_QBUF: {}", ErrnoText(r));
      RestartStream(c, "QBUF failed");
    }
    return false;
  }
  return true;
}

void V4l2Grabber::Service(Camera& c, short revents) {
  // Bounded: a driver that keeps handing out buffers cannot starve the others.
  const uint32_t limit = 2 * c.device.buffer_count() + 2;
  uint32_t dequeued = 0;
  for (; dequeued < limit; ++dequeued) {
    Frame frame;
    const int r = c.device.DequeueFrame(&frame);
    if (r == -EAGAIN) break;
    if (r == -ENODEV) {
      MarkLost(c, r);
      return;
    }
    if (r < 0) {
      ++c.stats.io_errors;
      c.log->warn("VIDIOC_DQBUF: {}", ErrnoText(r));
      RestartStream(c, r == -EIO ? "stream error (EIO)" : "DQBUF failed");
      return;
    }
    if (!HandleFrame(c, frame)) return;
  }
  // An error poll with nothing to dequeue: the queue is dead without saying why.
  if (dequeued == 0 && (revents & (POLLERR | POLLHUP))) {
    ++c.stats.io_errors;
    RestartStream(c, "poll reported an error");
  }
}

void V4l2Grabber::Maintain(int64_t now) {
  for (auto& cp : cameras_) {
    Camera& c = *cp;
    if (c.streaming) {
      const int64_t stall = options_.stall_timeout_ns > 0
                                ? options_.stall_timeout_ns
                                : std::max<int64_t>(2'000'000'000, 10 * PeriodNs(c));
      if (now - c.last_frame_at_ns > stall) {
        ++c.stats.stalls;
        RestartStream(c, "no frame for too long");
      }
      continue;
    }
    if (now < c.next_reopen_ns) continue;
    if (Status s = OpenAndStart(c, false); s.ok()) {
      ++c.stats.reopened;
      c.log->info("back: re-opened and streaming");
    } else {
      if (c.parked_reason != s.error()) c.log->warn("still unavailable: {}", s.error());
      c.parked_reason = s.error();
      c.next_reopen_ns = now + options_.reopen_interval_ns;
    }
  }
}

void V4l2Grabber::Step(int timeout_ms) {
  pollfds_.clear();
  poll_cameras_.clear();
  for (auto& c : cameras_) {
    if (!c->streaming) continue;
    pollfds_.push_back({c->device.fd(), POLLIN, 0});
    poll_cameras_.push_back(c->index);
  }
  const int r = io_.Poll(pollfds_.data(), pollfds_.size(), timeout_ms);
  if (r < 0) {
    Log()->error("poll over {} cameras: {}", pollfds_.size(), ErrnoText(r));
  } else if (r > 0) {
    for (size_t i = 0; i < pollfds_.size(); ++i) {
      if (pollfds_[i].revents)
        Service(*cameras_[static_cast<size_t>(poll_cameras_[i])], pollfds_[i].revents);
    }
  }
  Maintain(io_.MonotonicNowNs());
}

int V4l2Grabber::GrabEpoch(GrabbedEpoch* epoch, int64_t timeout_ns) {
  const int64_t start = io_.MonotonicNowNs();
  const int64_t deadline = start + timeout_ns;
  assembler_.Trigger(start, tolerance_ns_, longest_period_ns_);
  for (;;) {
    bool any = false;
    for (size_t i = 0; i < cameras_.size(); ++i) {
      streaming_[i] = cameras_[i]->streaming;
      any = any || streaming_[i];
    }
    if (assembler_.TryComplete(streaming_, epoch)) return 0;
    const int64_t remaining = deadline - io_.MonotonicNowNs();
    if (remaining <= 0) return any ? -ETIMEDOUT : -ENODEV;
    const int64_t remaining_ms = (remaining + 999'999) / 1'000'000;
    Step(static_cast<int>(std::min<int64_t>(options_.poll_timeout_ms, remaining_ms)));
  }
}

}  // namespace rigcal::capture
