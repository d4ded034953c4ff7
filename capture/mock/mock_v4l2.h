// SPDX-License-Identifier: Apache-2.0
#pragma once
// A V4L2 kernel in a box: MockV4l2Io implements the V4l2Io seam for any
// number of mock webcams with the kernel's semantics for the calls rigcal
// makes (vb2 buffer ownership, -EAGAIN, -EINVAL/-EBUSY in the wrong state,
// -ENODEV after an unplug, poll readiness), serves each frame from a
// FrameGenerator as its time comes due, and injects faults on command.
//
// Time: with Clock::kVirtual (tests, benchmarks) nothing sleeps — Poll jumps
// the clock to the next frame or to its timeout; with Clock::kRealTime (the
// CLI's --mock) Poll sleeps on CLOCK_MONOTONIC like the kernel would.
// Single-threaded: one capture loop drives it.

#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "capture/frame_generator.h"
#include "capture/v4l2_device.h"
#include "capture/v4l2_io.h"

namespace rigcal::capture {

struct MockCameraSpec {
  std::string card = "Mock Webcam";
  std::string bus_info = "usb-0000:00:14.0-1";
  std::vector<FourCc> formats = {MakeFourCc('M', 'J', 'P', 'G'), MakeFourCc('Y', 'U', 'Y', 'V'),
                                 MakeFourCc('G', 'R', 'E', 'Y')};
  std::vector<FrameSize> sizes = {{640, 480}, {1280, 720}, {1920, 1080}};
  std::vector<Fraction> intervals = {{1, 30}, {1, 15}, {1, 5}};
  // The first frame comes one frame period plus this after STREAMON (the
  // camera's free-running phase).
  int64_t phase_ns = 0;
  // The camera's actual frame period is the nominal one times this (clock drift).
  double period_scale = 1.0;
  // VIDIOC_QUERYCAP device_caps (a UVC camera's second node is metadata).
  uint32_t device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
  // Largest buffer count REQBUFS grants.
  uint32_t max_buffers = 32;
};

class MockV4l2Io final : public V4l2Io {
 public:
  enum class Clock { kVirtual, kRealTime };

  explicit MockV4l2Io(std::shared_ptr<FrameGenerator> generator, Clock clock = Clock::kVirtual);
  ~MockV4l2Io() override;

  // Registers a camera whose node appears at `path`; returns its index.
  int AddCamera(const std::string& path, MockCameraSpec spec = {});
  int camera_count() const { return static_cast<int>(cameras_.size()); }
  const std::string& path(int camera) const;

  // --- faults -----------------------------------------------------------
  // The node disappears: open() gives -ENOENT, every call on an fd opened
  // before gives -ENODEV, poll gives POLLERR|POLLHUP. Mappings stay valid
  // until unmapped, as in the kernel.
  void Unplug(int camera);
  // The camera comes back as a fresh device at `path` (empty: the old one),
  // with default format, controls and no buffers.
  void Replug(int camera, const std::string& path = "");
  // The next `times` calls of ioctl `request` on the camera fail with -error
  // (e.g. VIDIOC_STREAMON, ENOSPC: a USB bandwidth limit).
  void FailIoctl(int camera, unsigned long request, int error, int times = 1);
  // Like vb2_queue_error(): DQBUF gives -EIO and poll POLLERR until STREAMOFF.
  void InjectQueueError(int camera);
  // The next `count` frames carry V4L2_BUF_FLAG_ERROR.
  void FlagErrorFrames(int camera, int count);
  // The next `count` frames are lost on the bus (their sequence numbers too).
  void DropFrames(int camera, int count);
  // The next `count` frames are cut to at most `keep_bytes` bytes.
  void TruncateFrames(int camera, int count, size_t keep_bytes);
  // From now on the camera's timestamps are off by a further `delta_ns`.
  void JumpTimestamps(int camera, int64_t delta_ns);

  // --- time -------------------------------------------------------------
  // Virtual clock only: moves time forward.
  void AdvanceTime(int64_t ns);

  // --- inspection (for tests) ------------------------------------------
  int open_fd_count() const { return static_cast<int>(fds_.size()); }
  int mapping_count() const { return static_cast<int>(mappings_.size()); }
  uint64_t frames_produced(int camera) const;
  int32_t control_value(int camera, uint32_t id) const;

  // --- V4l2Io -------------------------------------------------------------
  int Open(const char* path, int flags) override;
  int Close(int fd) override;
  int Ioctl(int fd, unsigned long request, void* arg) override;
  int Mmap(int fd, size_t length, off_t offset, void** address) override;
  int Munmap(void* address, size_t length) override;
  int Poll(pollfd* fds, nfds_t count, int timeout_ms) override;
  int64_t MonotonicNowNs() override;

 private:
  struct Node;
  struct Camera;
  struct OpenFile {
    std::shared_ptr<Node> node;
    bool nonblocking = false;
  };
  struct Mapping {
    std::shared_ptr<uint8_t[]> storage;
    size_t length = 0;
  };

  std::shared_ptr<Node> MakeNode(int camera);
  int DeviceIoctl(int fd, Node& node, unsigned long request, void* arg);
  // One handler per ioctl family (mock_v4l2_ioctl.cpp): each answers the
  // requests of its family as the kernel would for `node` opened as `fd`.
  int QueryCapIoctl(const Node& node, void* arg) const;
  int EnumFormatIoctl(const Node& node, void* arg) const;
  int EnumFrameSizesIoctl(const Node& node, void* arg) const;
  int EnumFrameIntervalsIoctl(const Node& node, void* arg) const;
  int FormatIoctl(Node& node, unsigned long request, void* arg);
  int ParmIoctl(Node& node, unsigned long request, void* arg);
  int QueryCtrlIoctl(const Node& node, void* arg) const;
  int QueryMenuIoctl(const Node& node, void* arg) const;
  int CtrlIoctl(Node& node, unsigned long request, void* arg);
  int ReqBufsIoctl(int fd, Node& node, void* arg);
  int BufferIoctl(int fd, Node& node, unsigned long request, void* arg);
  int StreamIoctl(int fd, Node& node, unsigned long request, void* arg);
  const MockCameraSpec& SpecOf(const Node& node) const;
  void Produce(Node& node, int64_t now_ns);
  void CatchUp(int64_t now_ns);
  int64_t NextFrameNs() const;
  short Readiness(const OpenFile& file);

  std::shared_ptr<FrameGenerator> generator_;
  Clock clock_;
  int64_t virtual_now_ns_ = 1'000'000'000'000;  // 1000 s: no timestamp is ever near zero
  std::vector<std::unique_ptr<Camera>> cameras_;
  std::map<int, OpenFile> fds_;
  int next_fd_ = 1000;
  std::map<void*, Mapping> mappings_;
};

}  // namespace rigcal::capture
