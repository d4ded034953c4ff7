// SPDX-License-Identifier: Apache-2.0
#pragma once
// The mock kernel's state, shared by mock_v4l2.cpp (files, mappings, time and
// the sensor) and mock_v4l2_ioctl.cpp (one handler per ioctl family). Private
// to capture/mock: nothing outside it includes this.

#include <linux/videodev2.h>

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "capture/mock/mock_v4l2.h"

namespace rigcal::capture {
namespace mock_internal {

inline constexpr FourCc kMjpg = MakeFourCc('M', 'J', 'P', 'G');
inline constexpr FourCc kYuyv = MakeFourCc('Y', 'U', 'Y', 'V');

// The mmap offset of buffer `index` (what QUERYBUF reports and Mmap expects).
inline uint32_t BufferOffset(uint32_t index) { return index << 12; }

struct MockControl {
  ControlInfo info;
  int32_t value = 0;
};

// The format a driver settles on for `pixel_format` at `size`.
Format MakeFormat(FourCc pixel_format, FrameSize size);

}  // namespace mock_internal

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
  std::map<uint32_t, mock_internal::MockControl> controls;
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

}  // namespace rigcal::capture
