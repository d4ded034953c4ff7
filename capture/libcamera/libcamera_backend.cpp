// SPDX-License-Identifier: Apache-2.0
#include "capture/libcamera/libcamera_backend.h"

#include <libcamera/libcamera.h>
#include <sys/mman.h>

#include <cerrno>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <map>
#include <mutex>

#include "util/log.h"

namespace rigcal::capture {
namespace {

namespace lc = libcamera;

constexpr FourCc kMjpg = MakeFourCc('M', 'J', 'P', 'G');
constexpr FourCc kYuyv = MakeFourCc('Y', 'U', 'Y', 'V');
constexpr FourCc kGrey = MakeFourCc('G', 'R', 'E', 'Y');
constexpr FourCc kRgb24 = MakeFourCc('R', 'G', 'B', '3');
constexpr FourCc kBgr24 = MakeFourCc('B', 'G', 'R', '3');

// libcamera names packed formats as DRM does, by a little-endian word:
// its RGB888 is the bytes B,G,R (V4L2's BGR3), its BGR888 the bytes R,G,B.
lc::PixelFormat ToLibcamera(FourCc f) {
  if (f == kMjpg) return lc::formats::MJPEG;
  if (f == kYuyv) return lc::formats::YUYV;
  if (f == kGrey) return lc::formats::R8;
  if (f == kRgb24) return lc::formats::BGR888;
  if (f == kBgr24) return lc::formats::RGB888;
  return {};
}

// libcamera logs at INFO to stderr by default; rigcal's own log says what
// matters. Its logger reads LIBCAMERA_LOG_LEVELS once, on first use, so this
// must come first; a level the user set is kept.
std::unique_ptr<lc::CameraManager> StartManager(int* error) {
  setenv("LIBCAMERA_LOG_LEVELS", "*:ERROR", 0);
  auto manager = std::make_unique<lc::CameraManager>();
  *error = manager->start();
  if (*error < 0) return nullptr;
  return manager;
}

int64_t MonotonicNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace

Expected<std::vector<LibcameraCamera>> ListLibcameraCameras() {
  int error = 0;
  auto manager = StartManager(&error);
  if (!manager) return MakeError(std::string("libcamera: cannot start: ") + std::strerror(-error));
  std::vector<LibcameraCamera> out;
  for (const auto& camera : manager->cameras()) {
    LibcameraCamera c;
    c.id = camera->id();
    if (const auto model = camera->properties().get(lc::properties::Model)) c.model = *model;
    out.push_back(std::move(c));
  }
  manager->stop();
  return out;
}

struct LibcameraGrabber::Impl {
  struct Cam {
    CameraConfig config;
    std::shared_ptr<spdlog::logger> log;
    std::shared_ptr<lc::Camera> camera;
    bool acquired = false;
    bool started = false;
    std::unique_ptr<lc::CameraConfiguration> configuration;
    std::unique_ptr<lc::FrameBufferAllocator> allocator;
    std::vector<std::unique_ptr<lc::Request>> requests;
    std::map<const lc::FrameBuffer*, std::pair<void*, size_t>> mappings;
    Format format;
    CameraStats stats;
    bool streaming = false;
    bool have_last = false;
    uint32_t last_sequence = 0;
  };
  struct Completion {
    int camera = 0;
    lc::Request* request = nullptr;  // null: the camera was removed
  };

  explicit Impl(std::vector<CameraConfig> configs, GrabberOptions o)
      : options(std::move(o)), assembler(static_cast<int>(configs.size())) {
    for (CameraConfig& c : configs) {
      auto cam = std::make_unique<Cam>();
      cam->log = PrefixedLog(c.id);
      cam->stats.id = c.id;
      cam->config = std::move(c);
      cams.push_back(std::move(cam));
    }
  }

  // Called on libcamera's thread: hand over and return at once.
  void OnRequestCompleted(lc::Request* request) {
    std::lock_guard lock(mutex);
    done.push_back({static_cast<int>(request->cookie()), request});
    cv.notify_one();
  }
  void OnCameraRemoved(std::shared_ptr<lc::Camera> camera) {
    std::lock_guard lock(mutex);
    for (size_t i = 0; i < cams.size(); ++i) {
      if (cams[i]->camera == camera) done.push_back({static_cast<int>(i), nullptr});
    }
    cv.notify_one();
  }

  Status StartCamera(int index);
  void StopCamera(Cam& cam);
  void Handle(const Completion& c);

  GrabberOptions options;
  std::unique_ptr<lc::CameraManager> manager;
  std::vector<std::unique_ptr<Cam>> cams;
  EpochAssembler assembler;
  int64_t tolerance_ns = 0;
  int64_t period_ns = 0;
  std::mutex mutex;
  std::condition_variable cv;
  std::deque<Completion> done;
  std::vector<bool> streaming;
};

Status LibcameraGrabber::Impl::StartCamera(int index) {
  Cam& cam = *cams[static_cast<size_t>(index)];
  const CameraConfig& cfg = cam.config;
  auto fail = [&cfg](const std::string& what) { return Status(MakeError(cfg.id + ": " + what)); };
  cam.camera = manager->get(cfg.id);
  if (!cam.camera)
    return fail("libcamera has no such camera (see 'rigcal cameras --backend libcamera')");
  if (cam.camera->acquire() < 0) return fail("in use by another process");
  cam.acquired = true;
  cam.configuration = cam.camera->generateConfiguration({lc::StreamRole::VideoRecording});
  if (!cam.configuration || cam.configuration->empty()) return fail("no stream configuration");
  lc::StreamConfiguration& stream = cam.configuration->at(0);
  stream.pixelFormat = ToLibcamera(cfg.pixel_format);
  stream.size = lc::Size(cfg.width, cfg.height);
  stream.bufferCount = std::max<unsigned>(cfg.buffers, 4);
  if (cam.configuration->validate() == lc::CameraConfiguration::Invalid ||
      stream.pixelFormat != ToLibcamera(cfg.pixel_format) || stream.size.width != cfg.width ||
      stream.size.height != cfg.height) {
    return fail("camera does not offer " + std::to_string(cfg.width) + "x" +
                std::to_string(cfg.height) + " " + FourCcToString(cfg.pixel_format) +
                " (libcamera chose " + stream.toString() + ")");
  }
  if (const int r = cam.camera->configure(cam.configuration.get()); r < 0) {
    return fail(std::string("configure: ") + std::strerror(-r));
  }
  cam.allocator = std::make_unique<lc::FrameBufferAllocator>(cam.camera);
  if (cam.allocator->allocate(stream.stream()) < 0) return fail("cannot allocate buffers");
  for (const auto& buffer : cam.allocator->buffers(stream.stream())) {
    const auto& plane = buffer->planes()[0];
    size_t length = 0;
    for (const auto& p : buffer->planes()) length = std::max<size_t>(length, p.offset + p.length);
    void* address = mmap(nullptr, length, PROT_READ, MAP_SHARED, plane.fd.get(), 0);
    if (address == MAP_FAILED) return fail(std::string("mmap: ") + std::strerror(errno));
    cam.mappings[buffer.get()] = {address, length};
    auto request = cam.camera->createRequest(static_cast<uint64_t>(index));
    if (!request || request->addBuffer(stream.stream(), buffer.get()) < 0) {
      return fail("cannot create a request");
    }
    cam.requests.push_back(std::move(request));
  }
  cam.format = {cfg.pixel_format, stream.size.width, stream.size.height, stream.stride,
                stream.frameSize};
  cam.stats.format = cam.format;
  cam.stats.interval = cfg.interval;
  cam.camera->requestCompleted.connect(this, &Impl::OnRequestCompleted);

  lc::ControlList controls(cam.camera->controls());
  const auto& info = cam.camera->controls();
  const int64_t frame_us = static_cast<int64_t>(cfg.interval.Seconds() * 1e6);
  if (info.count(&lc::controls::FrameDurationLimits)) {
    const int64_t limits[2] = {frame_us, frame_us};
    controls.set(lc::controls::FrameDurationLimits, lc::Span<const int64_t, 2>(limits));
  } else {
    cam.log->warn("libcamera offers no frame duration control; the rate is the camera's default");
  }
  if (cfg.controls.exposure_100us) {
    if (info.count(&lc::controls::ExposureTime)) {
      if (info.count(&lc::controls::AeEnable)) controls.set(lc::controls::AeEnable, false);
      controls.set(lc::controls::ExposureTime, *cfg.controls.exposure_100us * 100);
    } else {
      cam.log->warn("libcamera offers no exposure control for this camera");
    }
  }
  if (cfg.controls.focus || cfg.controls.white_balance_kelvin ||
      cfg.controls.power_line_frequency || cfg.controls.gain) {
    cam.log->warn(
        "focus, white balance, power line and gain are set through the V4L2 backend only");
  }
  if (const int r = cam.camera->start(&controls); r < 0) {
    return fail(std::string("start: ") + std::strerror(-r));
  }
  cam.started = true;
  for (auto& request : cam.requests) {
    if (const int r = cam.camera->queueRequest(request.get()); r < 0) {
      return fail(std::string("queueRequest: ") + std::strerror(-r));
    }
  }
  cam.streaming = true;
  cam.log->info("streaming {} through libcamera", stream.toString());
  return OkStatus();
}

void LibcameraGrabber::Impl::StopCamera(Cam& cam) {
  if (cam.started) cam.camera->stop();
  cam.started = false;
  if (cam.camera) cam.camera->requestCompleted.disconnect(this);
  cam.requests.clear();
  for (auto& [buffer, mapping] : cam.mappings) munmap(mapping.first, mapping.second);
  cam.mappings.clear();
  cam.allocator.reset();
  if (cam.acquired) cam.camera->release();
  cam.acquired = false;
  cam.camera.reset();
  cam.streaming = false;
}

void LibcameraGrabber::Impl::Handle(const Completion& c) {
  Cam& cam = *cams[static_cast<size_t>(c.camera)];
  if (!c.request) {
    if (!cam.streaming) return;
    ++cam.stats.lost;
    cam.log->warn("removed from the system; the other cameras go on");
    assembler.Discard(c.camera);
    StopCamera(cam);
    return;
  }
  if (!cam.streaming || c.request->status() == lc::Request::RequestCancelled) return;
  const auto& buffers = c.request->buffers();
  if (buffers.empty()) return;
  lc::FrameBuffer* buffer = buffers.begin()->second;
  const lc::FrameMetadata& meta = buffer->metadata();
  if (cam.have_last) {
    const uint32_t step = meta.sequence - cam.last_sequence;
    if (step > 1 && step < (1u << 31)) cam.stats.dropped += step - 1;
  }
  cam.have_last = true;
  cam.last_sequence = meta.sequence;
  if (meta.status != lc::FrameMetadata::FrameSuccess) {
    ++cam.stats.error_frames;
  } else {
    const int64_t ts = static_cast<int64_t>(meta.timestamp);
    if (cam.stats.frames == 0) cam.stats.first_timestamp_ns = ts;
    ++cam.stats.frames;
    cam.stats.last_timestamp_ns = ts;
    const auto mapping = cam.mappings.find(buffer);
    size_t used = 0;
    for (const auto& p : meta.planes()) used += p.bytesused;
    if (mapping != cam.mappings.end()) {
      assembler.Offer(c.camera, meta.sequence, ts, cam.format,
                      {static_cast<const uint8_t*>(mapping->second.first),
                       std::min(used, mapping->second.second)});
    }
  }
  c.request->reuse(lc::Request::ReuseBuffers);
  if (const int r = cam.camera->queueRequest(c.request); r < 0) {
    ++cam.stats.io_errors;
    cam.log->warn("queueRequest: {}", std::strerror(-r));
  }
}

LibcameraGrabber::LibcameraGrabber(std::vector<CameraConfig> cameras, GrabberOptions options)
    : impl_(std::make_unique<Impl>(std::move(cameras), std::move(options))) {}

LibcameraGrabber::~LibcameraGrabber() { Stop(); }

Status LibcameraGrabber::Start() {
  if (const Status problem = impl_->options.Validate(); !problem.ok()) {
    return MakeError("grabber options: " + problem.error());
  }
  int error = 0;
  impl_->manager = StartManager(&error);
  if (!impl_->manager)
    return MakeError(std::string("libcamera: cannot start: ") + std::strerror(-error));
  if (impl_->manager->cameras().empty()) {
    Stop();
    return MakeError("libcamera: no camera found");
  }
  if (impl_->cams.empty()) return MakeError("no cameras to grab from");
  impl_->manager->cameraRemoved.connect(impl_.get(), &Impl::OnCameraRemoved);
  std::string errors;
  for (int i = 0; i < static_cast<int>(impl_->cams.size()); ++i) {
    if (Status s = impl_->StartCamera(i); !s.ok())
      errors += (errors.empty() ? "" : "\n") + s.error();
  }
  if (!errors.empty()) {
    Stop();
    return MakeError(errors);
  }
  for (const auto& cam : impl_->cams) {
    impl_->period_ns =
        std::max(impl_->period_ns, static_cast<int64_t>(cam->config.interval.Seconds() * 1e9));
  }
  impl_->tolerance_ns =
      impl_->options.tolerance_ns > 0 ? impl_->options.tolerance_ns : impl_->period_ns / 2;
  return OkStatus();
}

int LibcameraGrabber::GrabEpoch(GrabbedEpoch* epoch, int64_t timeout_ns) {
  Impl& d = *impl_;
  const int64_t start = MonotonicNs();
  d.assembler.Trigger(start, d.tolerance_ns, d.period_ns);
  d.streaming.resize(d.cams.size());
  for (;;) {
    bool any = false;
    for (size_t i = 0; i < d.cams.size(); ++i) {
      d.streaming[i] = d.cams[i]->streaming;
      any = any || d.streaming[i];
    }
    if (d.assembler.TryComplete(d.streaming, epoch)) return 0;
    if (!any) return -ENODEV;
    std::deque<Impl::Completion> batch;
    {
      std::unique_lock lock(d.mutex);
      const int64_t remaining = start + timeout_ns - MonotonicNs();
      if (remaining <= 0) return -ETIMEDOUT;
      d.cv.wait_for(lock, std::chrono::nanoseconds(remaining), [&d] { return !d.done.empty(); });
      batch.swap(d.done);
    }
    // Requests are requeued outside the lock: libcamera may complete one
    // synchronously inside queueRequest.
    for (const Impl::Completion& c : batch) d.Handle(c);
  }
}

void LibcameraGrabber::Service(int timeout_ms) {
  Impl& d = *impl_;
  std::deque<Impl::Completion> batch;
  {
    std::unique_lock lock(d.mutex);
    d.cv.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&d] { return !d.done.empty(); });
    batch.swap(d.done);
  }
  for (const Impl::Completion& c : batch) d.Handle(c);
}

void LibcameraGrabber::Stop() {
  if (!impl_->manager) return;
  for (auto& cam : impl_->cams) impl_->StopCamera(*cam);
  impl_->manager->cameraRemoved.disconnect(impl_.get());
  impl_->manager->stop();
  impl_->manager.reset();
}

int64_t LibcameraGrabber::tolerance_ns() const { return impl_->tolerance_ns; }

int LibcameraGrabber::camera_count() const { return static_cast<int>(impl_->cams.size()); }

std::vector<CameraStats> LibcameraGrabber::Stats() const {
  std::vector<CameraStats> out;
  for (const auto& cam : impl_->cams) {
    out.push_back(cam->stats);
    out.back().streaming = cam->streaming;
  }
  return out;
}

}  // namespace rigcal::capture
