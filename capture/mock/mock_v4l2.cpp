#include "capture/mock/mock_v4l2.h"

#include <fcntl.h>
#include <linux/videodev2.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <ctime>

namespace rigcal::capture {
namespace {

constexpr FourCc kMjpg = MakeFourCc('M', 'J', 'P', 'G');
constexpr FourCc kYuyv = MakeFourCc('Y', 'U', 'Y', 'V');

int64_t RealNowNs() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
}

void SleepUntilNs(int64_t t) {
  timespec ts{};
  ts.tv_sec = t / 1'000'000'000;
  ts.tv_nsec = t % 1'000'000'000;
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

template <size_t N>
void CopyName(uint8_t (&dst)[N], const std::string& src) {
  std::memset(dst, 0, N);
  std::memcpy(dst, src.data(), std::min(N - 1, src.size()));
}
template <size_t N>
void CopyName(char (&dst)[N], const std::string& src) {
  std::memset(dst, 0, N);
  std::memcpy(dst, src.data(), std::min(N - 1, src.size()));
}

uint32_t BufferOffset(uint32_t index) { return index << 12; }

struct MockControl {
  ControlInfo info;
  int32_t value = 0;
};

std::map<uint32_t, MockControl> DefaultControls() {
  std::map<uint32_t, MockControl> c;
  auto add = [&c](uint32_t id, uint32_t type, const char* name, int64_t min, int64_t max,
                  uint64_t step, int64_t def,
                  std::vector<std::pair<int64_t, std::string>> menu = {}) {
    ControlInfo info{id, type, name, min, max, step, def, 0, std::move(menu)};
    c[id] = MockControl{std::move(info), static_cast<int32_t>(def)};
  };
  add(V4L2_CID_BRIGHTNESS, V4L2_CTRL_TYPE_INTEGER, "Brightness", -64, 64, 1, 0);
  add(V4L2_CID_AUTO_WHITE_BALANCE, V4L2_CTRL_TYPE_BOOLEAN, "White Balance, Automatic", 0, 1, 1, 1);
  add(V4L2_CID_GAIN, V4L2_CTRL_TYPE_INTEGER, "Gain", 0, 255, 1, 32);
  add(V4L2_CID_POWER_LINE_FREQUENCY, V4L2_CTRL_TYPE_MENU, "Power Line Frequency", 0, 2, 1, 1,
      {{0, "Disabled"}, {1, "50 Hz"}, {2, "60 Hz"}});
  add(V4L2_CID_WHITE_BALANCE_TEMPERATURE, V4L2_CTRL_TYPE_INTEGER, "White Balance Temperature", 2800,
      6500, 10, 4600);
  add(V4L2_CID_EXPOSURE_AUTO, V4L2_CTRL_TYPE_MENU, "Auto Exposure", 0, 3, 1, 3,
      {{1, "Manual Mode"}, {3, "Aperture Priority Mode"}});
  add(V4L2_CID_EXPOSURE_ABSOLUTE, V4L2_CTRL_TYPE_INTEGER, "Exposure Time, Absolute", 3, 2047, 1,
      250);
  add(V4L2_CID_EXPOSURE_AUTO_PRIORITY, V4L2_CTRL_TYPE_BOOLEAN, "Exposure, Dynamic Framerate", 0, 1,
      1, 1);
  add(V4L2_CID_FOCUS_ABSOLUTE, V4L2_CTRL_TYPE_INTEGER, "Focus, Absolute", 0, 250, 5, 0);
  add(V4L2_CID_FOCUS_AUTO, V4L2_CTRL_TYPE_BOOLEAN, "Focus, Automatic Continuous", 0, 1, 1, 1);
  return c;
}

Format MakeFormat(FourCc pixel_format, FrameSize size) {
  Format f{pixel_format, size.width, size.height, 0, 0};
  if (pixel_format == kMjpg) {
    f.size_image = size.width * size.height;
  } else {
    const uint32_t bpp = pixel_format == kYuyv ? 2 : 1;
    f.bytes_per_line = size.width * bpp;
    f.size_image = f.bytes_per_line * size.height;
  }
  return f;
}

}  // namespace

struct MockV4l2Io::Node {
  struct Buffer {
    enum class State { kUser, kQueued, kDone };
    std::shared_ptr<uint8_t[]> storage;
    size_t length = 0;
    State state = State::kUser;
    uint32_t bytes_used = 0;
    uint32_t sequence = 0;
    uint32_t flags = 0;
    int64_t timestamp_ns = 0;
  };

  int camera = 0;
  bool alive = true;
  Format format;
  Fraction interval;
  std::map<uint32_t, MockControl> controls;
  std::vector<Buffer> buffers;
  int owner_fd = -1;  // the file handle that owns the vb2 queue
  bool streaming = false;
  bool queue_error = false;
  std::deque<uint32_t> queued;  // in QBUF order, as the driver fills them
  std::deque<uint32_t> done;
  int64_t next_frame_ns = 0;
  uint32_t sequence = 0;

  std::map<unsigned long, std::pair<int, int>> ioctl_faults;  // request -> (errno, times)
  int error_frames = 0;
  int drop_frames = 0;
  int truncate_frames = 0;
  size_t truncate_keep = 0;
  int64_t timestamp_offset_ns = 0;

  bool Mapped(const std::map<void*, Mapping>& mappings) const {
    for (const Buffer& b : buffers) {
      if (mappings.count(b.storage.get())) return true;
    }
    return false;
  }
};

struct MockV4l2Io::Camera {
  std::string path;
  MockCameraSpec spec;
  std::shared_ptr<Node> node;  // null while unplugged
  uint64_t frames_produced = 0;
  double period_ns(const Node& n) const { return 1e9 * n.interval.Seconds() * spec.period_scale; }
};

MockV4l2Io::MockV4l2Io(std::shared_ptr<FrameGenerator> generator, Clock clock)
    : generator_(std::move(generator)), clock_(clock) {}

MockV4l2Io::~MockV4l2Io() = default;

int MockV4l2Io::AddCamera(const std::string& path, MockCameraSpec spec) {
  auto camera = std::make_unique<Camera>();
  camera->path = path;
  camera->spec = std::move(spec);
  cameras_.push_back(std::move(camera));
  const int index = static_cast<int>(cameras_.size()) - 1;
  cameras_.back()->node = MakeNode(index);
  return index;
}

std::shared_ptr<MockV4l2Io::Node> MockV4l2Io::MakeNode(int camera) {
  const MockCameraSpec& spec = cameras_[static_cast<size_t>(camera)]->spec;
  auto node = std::make_shared<Node>();
  node->camera = camera;
  node->format = MakeFormat(spec.formats.at(0), spec.sizes.at(0));
  node->interval = spec.intervals.at(0);
  node->controls = DefaultControls();
  return node;
}

const std::string& MockV4l2Io::path(int camera) const {
  return cameras_.at(static_cast<size_t>(camera))->path;
}

void MockV4l2Io::Unplug(int camera) {
  Camera& c = *cameras_.at(static_cast<size_t>(camera));
  if (!c.node) return;
  c.node->alive = false;
  c.node->streaming = false;
  c.node.reset();
}

void MockV4l2Io::Replug(int camera, const std::string& path) {
  Camera& c = *cameras_.at(static_cast<size_t>(camera));
  Unplug(camera);
  if (!path.empty()) c.path = path;
  c.node = MakeNode(camera);
}

void MockV4l2Io::FailIoctl(int camera, unsigned long request, int error, int times) {
  if (auto& n = cameras_.at(static_cast<size_t>(camera))->node)
    n->ioctl_faults[request] = {error, times};
}
void MockV4l2Io::InjectQueueError(int camera) {
  if (auto& n = cameras_.at(static_cast<size_t>(camera))->node; n && n->streaming)
    n->queue_error = true;
}
void MockV4l2Io::FlagErrorFrames(int camera, int count) {
  if (auto& n = cameras_.at(static_cast<size_t>(camera))->node) n->error_frames += count;
}
void MockV4l2Io::DropFrames(int camera, int count) {
  if (auto& n = cameras_.at(static_cast<size_t>(camera))->node) n->drop_frames += count;
}
void MockV4l2Io::TruncateFrames(int camera, int count, size_t keep_bytes) {
  if (auto& n = cameras_.at(static_cast<size_t>(camera))->node) {
    n->truncate_frames += count;
    n->truncate_keep = keep_bytes;
  }
}
void MockV4l2Io::JumpTimestamps(int camera, int64_t delta_ns) {
  if (auto& n = cameras_.at(static_cast<size_t>(camera))->node) n->timestamp_offset_ns += delta_ns;
}

void MockV4l2Io::AdvanceTime(int64_t ns) {
  if (clock_ == Clock::kVirtual) virtual_now_ns_ += ns;
}

uint64_t MockV4l2Io::frames_produced(int camera) const {
  return cameras_.at(static_cast<size_t>(camera))->frames_produced;
}

int32_t MockV4l2Io::control_value(int camera, uint32_t id) const {
  const auto& n = cameras_.at(static_cast<size_t>(camera))->node;
  if (!n) return 0;
  const auto it = n->controls.find(id);
  return it == n->controls.end() ? 0 : it->second.value;
}

int64_t MockV4l2Io::MonotonicNowNs() {
  return clock_ == Clock::kVirtual ? virtual_now_ns_ : RealNowNs();
}

// Runs the camera's sensor up to `now_ns`: every frame whose time has come
// lands in the oldest queued buffer, or is lost when none is queued (its
// sequence number is still used up, so the client sees the gap).
void MockV4l2Io::Produce(Node& node, int64_t now_ns) {
  Camera& camera = *cameras_[static_cast<size_t>(node.camera)];
  const double period = camera.period_ns(node);
  while (node.alive && node.streaming && !node.queue_error && node.next_frame_ns <= now_ns) {
    const int64_t frame_ns = node.next_frame_ns;
    node.next_frame_ns = frame_ns + static_cast<int64_t>(period);
    const uint32_t sequence = node.sequence++;
    ++camera.frames_produced;
    if (node.drop_frames > 0) {
      --node.drop_frames;
      continue;
    }
    if (node.queued.empty()) continue;
    const uint32_t index = node.queued.front();
    node.queued.pop_front();
    Node::Buffer& b = node.buffers[index];
    const int64_t timestamp = frame_ns + node.timestamp_offset_ns;
    FrameRequest request{node.camera, sequence, timestamp, node.format};
    const int64_t bytes = generator_->Generate(request, {b.storage.get(), b.length});
    b.flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
    b.bytes_used = bytes > 0 ? static_cast<uint32_t>(bytes) : 0;
    if (bytes < 0) b.flags |= V4L2_BUF_FLAG_ERROR;
    if (node.error_frames > 0) {
      --node.error_frames;
      b.flags |= V4L2_BUF_FLAG_ERROR;
    }
    if (node.truncate_frames > 0) {
      --node.truncate_frames;
      b.bytes_used = static_cast<uint32_t>(std::min<size_t>(b.bytes_used, node.truncate_keep));
    }
    b.sequence = sequence;
    b.timestamp_ns = timestamp;
    b.state = Node::Buffer::State::kDone;
    node.done.push_back(index);
  }
}

void MockV4l2Io::CatchUp(int64_t now_ns) {
  for (auto& camera : cameras_) {
    if (camera->node) Produce(*camera->node, now_ns);
  }
}

int MockV4l2Io::Open(const char* path, int flags) {
  for (auto& camera : cameras_) {
    if (camera->node && camera->path == path) {
      const int fd = next_fd_++;
      fds_[fd] = OpenFile{camera->node, (flags & O_NONBLOCK) != 0};
      return fd;
    }
  }
  return -ENOENT;
}

int MockV4l2Io::Close(int fd) {
  const auto it = fds_.find(fd);
  if (it == fds_.end()) return -EBADF;
  Node& node = *it->second.node;
  if (node.owner_fd == fd) {
    // Closing the owner is STREAMOFF + REQBUFS(0), except for buffers still
    // mapped: their memory lives on until munmap.
    node.streaming = false;
    node.queue_error = false;
    node.queued.clear();
    node.done.clear();
    node.buffers.clear();
    node.owner_fd = -1;
  }
  fds_.erase(it);
  return 0;
}

int MockV4l2Io::Mmap(int fd, size_t length, off_t offset, void** address) {
  const auto it = fds_.find(fd);
  if (it == fds_.end()) return -EBADF;
  Node& node = *it->second.node;
  if (!node.alive) return -ENODEV;
  for (uint32_t i = 0; i < node.buffers.size(); ++i) {
    if (static_cast<off_t>(BufferOffset(i)) != offset) continue;
    Node::Buffer& b = node.buffers[i];
    if (length == 0 || length > b.length) return -EINVAL;
    if (mappings_.count(b.storage.get())) return -EINVAL;  // one mapping per buffer here
    mappings_[b.storage.get()] = Mapping{b.storage, length};
    *address = b.storage.get();
    return 0;
  }
  return -EINVAL;
}

int MockV4l2Io::Munmap(void* address, size_t length) {
  const auto it = mappings_.find(address);
  if (it == mappings_.end() || it->second.length != length) return -EINVAL;
  mappings_.erase(it);
  return 0;
}

int MockV4l2Io::Ioctl(int fd, unsigned long request, void* arg) {
  const auto it = fds_.find(fd);
  if (it == fds_.end()) return -EBADF;
  std::shared_ptr<Node> node = it->second.node;
  if (!node->alive) return -ENODEV;
  if (auto f = node->ioctl_faults.find(request);
      f != node->ioctl_faults.end() && f->second.second > 0) {
    --f->second.second;
    return -f->second.first;
  }
  CatchUp(MonotonicNowNs());
  if (request == VIDIOC_DQBUF && !it->second.nonblocking) {
    // A blocking DQBUF: wait for this node's next frame (never forever: with
    // nothing queued no frame can come, and the kernel would hang).
    while (node->streaming && !node->queue_error && node->done.empty() && !node->queued.empty()) {
      if (clock_ == Clock::kVirtual) {
        virtual_now_ns_ = std::max(virtual_now_ns_, node->next_frame_ns);
      } else {
        SleepUntilNs(node->next_frame_ns);
      }
      CatchUp(MonotonicNowNs());
    }
  }
  return DeviceIoctl(fd, *node, request, arg);
}

int MockV4l2Io::DeviceIoctl(int fd, Node& node, unsigned long request, void* arg) {
  const Camera& camera = *cameras_[static_cast<size_t>(node.camera)];
  const MockCameraSpec& spec = camera.spec;
  using State = Node::Buffer::State;
  auto has_format = [&spec](FourCc f) {
    return std::find(spec.formats.begin(), spec.formats.end(), f) != spec.formats.end();
  };
  switch (request) {
    case VIDIOC_QUERYCAP: {
      auto* cap = static_cast<v4l2_capability*>(arg);
      std::memset(cap, 0, sizeof(*cap));
      CopyName(cap->driver, "rigcal-mock");
      CopyName(cap->card, spec.card);
      CopyName(cap->bus_info, spec.bus_info);
      cap->version = 0x060100;
      cap->device_caps = spec.device_caps;
      cap->capabilities = cap->device_caps | V4L2_CAP_DEVICE_CAPS;
      return 0;
    }
    case VIDIOC_ENUM_FMT: {
      auto* d = static_cast<v4l2_fmtdesc*>(arg);
      if (d->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || d->index >= spec.formats.size()) return -EINVAL;
      const FourCc f = spec.formats[d->index];
      const uint32_t index = d->index;
      std::memset(d, 0, sizeof(*d));
      d->index = index;
      d->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      d->pixelformat = f;
      d->flags = f == kMjpg ? V4L2_FMT_FLAG_COMPRESSED : 0;
      CopyName(d->description, f == kMjpg ? "Motion-JPEG" : FourCcToString(f));
      return 0;
    }
    case VIDIOC_ENUM_FRAMESIZES: {
      auto* e = static_cast<v4l2_frmsizeenum*>(arg);
      if (!has_format(e->pixel_format) || e->index >= spec.sizes.size()) return -EINVAL;
      e->type = V4L2_FRMSIZE_TYPE_DISCRETE;
      e->discrete.width = spec.sizes[e->index].width;
      e->discrete.height = spec.sizes[e->index].height;
      return 0;
    }
    case VIDIOC_ENUM_FRAMEINTERVALS: {
      auto* e = static_cast<v4l2_frmivalenum*>(arg);
      const FrameSize size{e->width, e->height};
      if (!has_format(e->pixel_format) ||
          std::find(spec.sizes.begin(), spec.sizes.end(), size) == spec.sizes.end() ||
          e->index >= spec.intervals.size()) {
        return -EINVAL;
      }
      e->type = V4L2_FRMIVAL_TYPE_DISCRETE;
      e->discrete.numerator = spec.intervals[e->index].numerator;
      e->discrete.denominator = spec.intervals[e->index].denominator;
      return 0;
    }
    case VIDIOC_G_FMT:
    case VIDIOC_S_FMT:
    case VIDIOC_TRY_FMT: {
      auto* f = static_cast<v4l2_format*>(arg);
      if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return -EINVAL;
      if (request != VIDIOC_G_FMT) {
        // Like a driver: an unknown pixel format becomes the default one and
        // the size the nearest the camera has; never -EINVAL.
        const FourCc pf =
            has_format(f->fmt.pix.pixelformat) ? f->fmt.pix.pixelformat : spec.formats[0];
        FrameSize best = spec.sizes[0];
        int64_t best_cost = INT64_MAX;
        for (const FrameSize& s : spec.sizes) {
          const int64_t cost = std::abs(static_cast<int64_t>(s.width) - f->fmt.pix.width) +
                               std::abs(static_cast<int64_t>(s.height) - f->fmt.pix.height);
          if (cost < best_cost) best = s, best_cost = cost;
        }
        const Format chosen = MakeFormat(pf, best);
        if (request == VIDIOC_S_FMT) {
          if (!node.buffers.empty()) return -EBUSY;  // vb2_is_busy()
          node.format = chosen;
        }
        std::memset(&f->fmt.pix, 0, sizeof(f->fmt.pix));
        f->fmt.pix.pixelformat = chosen.pixel_format;
        f->fmt.pix.width = chosen.width;
        f->fmt.pix.height = chosen.height;
        f->fmt.pix.bytesperline = chosen.bytes_per_line;
        f->fmt.pix.sizeimage = chosen.size_image;
        f->fmt.pix.field = V4L2_FIELD_NONE;
        f->fmt.pix.colorspace = V4L2_COLORSPACE_SRGB;
        return 0;
      }
      std::memset(&f->fmt.pix, 0, sizeof(f->fmt.pix));
      f->fmt.pix.pixelformat = node.format.pixel_format;
      f->fmt.pix.width = node.format.width;
      f->fmt.pix.height = node.format.height;
      f->fmt.pix.bytesperline = node.format.bytes_per_line;
      f->fmt.pix.sizeimage = node.format.size_image;
      f->fmt.pix.field = V4L2_FIELD_NONE;
      f->fmt.pix.colorspace = V4L2_COLORSPACE_SRGB;
      return 0;
    }
    case VIDIOC_G_PARM:
    case VIDIOC_S_PARM: {
      auto* p = static_cast<v4l2_streamparm*>(arg);
      if (p->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return -EINVAL;
      if (request == VIDIOC_S_PARM) {
        if (node.streaming) return -EBUSY;
        const auto& want = p->parm.capture.timeperframe;
        const double want_s =
            want.denominator ? static_cast<double>(want.numerator) / want.denominator : 0.0;
        Fraction best = spec.intervals[0];
        for (const Fraction& i : spec.intervals) {
          if (std::abs(i.Seconds() - want_s) < std::abs(best.Seconds() - want_s)) best = i;
        }
        node.interval = best;
      }
      std::memset(&p->parm, 0, sizeof(p->parm));
      p->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
      p->parm.capture.timeperframe.numerator = node.interval.numerator;
      p->parm.capture.timeperframe.denominator = node.interval.denominator;
      p->parm.capture.readbuffers = 0;
      return 0;
    }
    case VIDIOC_QUERYCTRL: {
      auto* q = static_cast<v4l2_queryctrl*>(arg);
      const bool next = (q->id & V4L2_CTRL_FLAG_NEXT_CTRL) != 0;
      const uint32_t id = q->id & ~(V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND);
      const auto c = next ? node.controls.upper_bound(id) : node.controls.find(id);
      if (c == node.controls.end()) return -EINVAL;
      const ControlInfo& info = c->second.info;
      std::memset(q, 0, sizeof(*q));
      q->id = info.id;
      q->type = info.type;
      CopyName(q->name, info.name);
      q->minimum = static_cast<int32_t>(info.minimum);
      q->maximum = static_cast<int32_t>(info.maximum);
      q->step = static_cast<int32_t>(info.step);
      q->default_value = static_cast<int32_t>(info.default_value);
      // Like uvcvideo: the manual value is inactive while its automatic mode is on.
      auto value_of = [&node](uint32_t cid) { return node.controls.at(cid).value; };
      if ((info.id == V4L2_CID_EXPOSURE_ABSOLUTE &&
           value_of(V4L2_CID_EXPOSURE_AUTO) != V4L2_EXPOSURE_MANUAL) ||
          (info.id == V4L2_CID_FOCUS_ABSOLUTE && value_of(V4L2_CID_FOCUS_AUTO)) ||
          (info.id == V4L2_CID_WHITE_BALANCE_TEMPERATURE &&
           value_of(V4L2_CID_AUTO_WHITE_BALANCE))) {
        q->flags |= V4L2_CTRL_FLAG_INACTIVE;
      }
      return 0;
    }
    case VIDIOC_QUERYMENU: {
      auto* m = static_cast<v4l2_querymenu*>(arg);
      const auto c = node.controls.find(m->id);
      if (c == node.controls.end()) return -EINVAL;
      for (const auto& [index, name] : c->second.info.menu) {
        if (index == static_cast<int64_t>(m->index)) {
          uint8_t text[sizeof(m->name)];
          CopyName(text, name);
          std::memcpy(m->name, text, sizeof(text));
          return 0;
        }
      }
      return -EINVAL;
    }
    case VIDIOC_G_CTRL:
    case VIDIOC_S_CTRL: {
      auto* ctl = static_cast<v4l2_control*>(arg);
      const auto c = node.controls.find(ctl->id);
      if (c == node.controls.end()) return -EINVAL;
      MockControl& control = c->second;
      if (request == VIDIOC_G_CTRL) {
        ctl->value = control.value;
        return 0;
      }
      const ControlInfo& info = control.info;
      int64_t v = ctl->value;
      // The control framework's validation: integers are clamped and rounded
      // to the step, booleans normalised, menus range-checked.
      if (info.type == V4L2_CTRL_TYPE_BOOLEAN) {
        v = v != 0;
      } else if (info.type == V4L2_CTRL_TYPE_MENU) {
        if (v < info.minimum || v > info.maximum) return -ERANGE;
        const bool present = std::any_of(info.menu.begin(), info.menu.end(),
                                         [v](const auto& item) { return item.first == v; });
        if (!present) return -EINVAL;
      } else {
        v = std::clamp(v, info.minimum, info.maximum);
        const int64_t step = static_cast<int64_t>(std::max<uint64_t>(info.step, 1));
        v = info.minimum + (v - info.minimum + step / 2) / step * step;
        if (v > info.maximum) v -= step;
      }
      control.value = static_cast<int32_t>(v);
      ctl->value = control.value;
      return 0;
    }
    case VIDIOC_REQBUFS: {
      auto* req = static_cast<v4l2_requestbuffers*>(arg);
      if (req->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || req->memory != V4L2_MEMORY_MMAP)
        return -EINVAL;
      if (node.owner_fd >= 0 && node.owner_fd != fd) return -EBUSY;
      if (node.streaming) return -EBUSY;
      if (!node.buffers.empty() && node.Mapped(mappings_)) return -EBUSY;
      node.buffers.clear();
      node.queued.clear();
      node.done.clear();
      if (req->count == 0) {
        node.owner_fd = -1;
        return 0;
      }
      req->count = std::clamp<uint32_t>(req->count, 2, spec.max_buffers);
      node.buffers.resize(req->count);
      for (Node::Buffer& b : node.buffers) {
        b.length = node.format.size_image;
        b.storage = std::shared_ptr<uint8_t[]>(new uint8_t[b.length]);
      }
      node.owner_fd = fd;
      return 0;
    }
    case VIDIOC_QUERYBUF:
    case VIDIOC_QBUF:
    case VIDIOC_DQBUF: {
      auto* b = static_cast<v4l2_buffer*>(arg);
      if (b->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || b->memory != V4L2_MEMORY_MMAP) return -EINVAL;
      if (request != VIDIOC_QUERYBUF && node.owner_fd != fd) return -EBUSY;
      uint32_t index = b->index;
      if (request == VIDIOC_DQBUF) {
        if (!node.streaming) return -EINVAL;
        if (node.queue_error) return -EIO;
        if (node.done.empty()) return -EAGAIN;
        index = node.done.front();
        node.done.pop_front();
        node.buffers[index].state = State::kUser;
      } else if (index >= node.buffers.size()) {
        return -EINVAL;
      }
      Node::Buffer& buffer = node.buffers[index];
      if (request == VIDIOC_QBUF) {
        if (buffer.state != State::kUser) return -EINVAL;  // already queued
        buffer.state = State::kQueued;
        node.queued.push_back(index);
      }
      std::memset(b, 0, sizeof(*b));
      b->index = index;
      b->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b->memory = V4L2_MEMORY_MMAP;
      b->length = static_cast<uint32_t>(buffer.length);
      b->m.offset = BufferOffset(index);
      b->bytesused = buffer.bytes_used;
      b->sequence = buffer.sequence;
      b->field = V4L2_FIELD_NONE;
      b->flags = buffer.flags & ~static_cast<uint32_t>(V4L2_BUF_FLAG_QUEUED | V4L2_BUF_FLAG_DONE |
                                                       V4L2_BUF_FLAG_MAPPED);
      if (buffer.state == State::kQueued) b->flags |= V4L2_BUF_FLAG_QUEUED;
      if (buffer.state == State::kDone) b->flags |= V4L2_BUF_FLAG_DONE;
      if (mappings_.count(buffer.storage.get())) b->flags |= V4L2_BUF_FLAG_MAPPED;
      b->timestamp.tv_sec = buffer.timestamp_ns / 1'000'000'000;
      b->timestamp.tv_usec = (buffer.timestamp_ns % 1'000'000'000) / 1000;
      return 0;
    }
    case VIDIOC_STREAMON:
    case VIDIOC_STREAMOFF: {
      if (*static_cast<int*>(arg) != V4L2_BUF_TYPE_VIDEO_CAPTURE) return -EINVAL;
      if (node.owner_fd != fd) return node.owner_fd < 0 && request == VIDIOC_STREAMOFF ? 0 : -EBUSY;
      if (request == VIDIOC_STREAMON) {
        if (node.buffers.empty()) return -EINVAL;
        if (node.streaming) return 0;
        node.streaming = true;
        node.queue_error = false;
        node.sequence = 0;
        node.next_frame_ns = MonotonicNowNs() +
                             static_cast<int64_t>(cameras_[size_t(node.camera)]->period_ns(node)) +
                             spec.phase_ns;
        return 0;
      }
      node.streaming = false;
      node.queue_error = false;
      node.queued.clear();
      node.done.clear();
      for (Node::Buffer& b : node.buffers) b.state = State::kUser;
      return 0;
    }
    default:
      return -ENOTTY;
  }
}

short MockV4l2Io::Readiness(const OpenFile& file) {
  const Node& node = *file.node;
  if (!node.alive) return POLLERR | POLLHUP | POLLPRI;
  if (!node.streaming || node.queue_error) return POLLERR;
  return node.done.empty() ? 0 : (POLLIN | POLLRDNORM);
}

int MockV4l2Io::Poll(pollfd* fds, nfds_t count, int timeout_ms) {
  const int64_t start = MonotonicNowNs();
  const int64_t deadline = timeout_ms < 0 ? INT64_MAX : start + int64_t{timeout_ms} * 1'000'000;
  for (;;) {
    const int64_t now = MonotonicNowNs();
    CatchUp(now);
    int ready = 0;
    int64_t next_frame = INT64_MAX;
    for (nfds_t i = 0; i < count; ++i) {
      fds[i].revents = 0;
      if (fds[i].fd < 0) continue;
      const auto it = fds_.find(fds[i].fd);
      if (it == fds_.end()) {
        fds[i].revents = POLLNVAL;
      } else {
        fds[i].revents =
            short(Readiness(it->second) & (fds[i].events | POLLERR | POLLHUP | POLLNVAL));
        const Node& node = *it->second.node;
        if (node.alive && node.streaming && !node.queue_error) {
          next_frame = std::min(next_frame, node.next_frame_ns);
        }
      }
      ready += fds[i].revents != 0;
    }
    if (ready > 0) return ready;
    const int64_t wake = std::min(next_frame, deadline);
    if (wake == INT64_MAX) return 0;  // nothing can ever happen: report a timeout
    if (clock_ == Clock::kVirtual) {
      virtual_now_ns_ = std::max(virtual_now_ns_, wake);
    } else {
      SleepUntilNs(wake);
    }
    if (wake >= deadline) {
      CatchUp(MonotonicNowNs());
      // One last look, as poll() reports what is ready when it times out.
      int late = 0;
      for (nfds_t i = 0; i < count; ++i) {
        const auto it = fds_.find(fds[i].fd);
        if (fds[i].fd < 0 || it == fds_.end()) continue;
        fds[i].revents = short(Readiness(it->second) & (fds[i].events | POLLERR | POLLHUP));
        late += fds[i].revents != 0;
      }
      return late;
    }
  }
}

}  // namespace rigcal::capture
