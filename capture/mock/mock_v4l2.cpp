// SPDX-License-Identifier: Apache-2.0
#include "capture/mock/mock_v4l2.h"

#include <fcntl.h>
#include <linux/videodev2.h>

#include <algorithm>
#include <cerrno>
#include <ctime>

#include "capture/mock/mock_v4l2_node.h"

namespace rigcal::capture {
namespace mock_internal {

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

}  // namespace mock_internal

namespace {

using mock_internal::BufferOffset;
using mock_internal::MakeFormat;
using mock_internal::MockControl;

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

}  // namespace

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