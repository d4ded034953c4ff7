// SPDX-License-Identifier: Apache-2.0
#pragma once
// One V4L2 video capture node (single-planar, MMAP streaming), over the
// V4l2Io seam. Every method returns 0 or -errno, exactly as the kernel said it;
// the caller logs with the camera's context. Nothing here throws.
//
// Lifecycle: Open -> (configure: SetFormat, SetFrameInterval, controls)
// -> StartStreaming -> {DequeueFrame, RequeueFrame}* -> StopStreaming -> Close.
// The destructor stops and closes whatever is still open.

#include <linux/videodev2.h>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "capture/v4l2_io.h"

namespace rigcal::capture {

// A V4L2 pixel format code ('MJPG', 'YUYV', 'GREY').
using FourCc = uint32_t;
constexpr FourCc MakeFourCc(char a, char b, char c, char d) {
  return static_cast<uint32_t>(uint8_t(a)) | (static_cast<uint32_t>(uint8_t(b)) << 8) |
         (static_cast<uint32_t>(uint8_t(c)) << 16) | (static_cast<uint32_t>(uint8_t(d)) << 24);
}
std::string FourCcToString(FourCc code);
// "MJPG" -> code; 0 when `text` is not four characters.
FourCc FourCcFromString(const std::string& text);

// A time per frame (seconds = numerator / denominator).
struct Fraction {
  uint32_t numerator = 0;
  uint32_t denominator = 0;
  double Seconds() const {
    return denominator ? static_cast<double>(numerator) / denominator : 0.0;
  }
  bool operator==(const Fraction&) const = default;
};

struct Capabilities {
  std::string driver;
  std::string card;
  std::string bus_info;
  uint32_t capabilities = 0;  // of the whole device
  uint32_t device_caps = 0;   // of this node
  // A node that can stream single-planar video capture.
  bool IsVideoCapture() const {
    return (device_caps & V4L2_CAP_VIDEO_CAPTURE) && (device_caps & V4L2_CAP_STREAMING);
  }
};

struct FormatDescription {
  FourCc pixel_format = 0;
  std::string description;
  bool compressed = false;
};

struct FrameSize {
  uint32_t width = 0;
  uint32_t height = 0;
  bool operator==(const FrameSize&) const = default;
};

// The negotiated image format.
struct Format {
  FourCc pixel_format = 0;
  uint32_t width = 0;
  uint32_t height = 0;
  uint32_t bytes_per_line = 0;
  uint32_t size_image = 0;
};

struct ControlInfo {
  uint32_t id = 0;
  uint32_t type = 0;  // V4L2_CTRL_TYPE_*
  std::string name;
  int64_t minimum = 0;
  int64_t maximum = 0;
  uint64_t step = 0;
  int64_t default_value = 0;
  uint32_t flags = 0;  // V4L2_CTRL_FLAG_*
  // For menu controls: (index, name) of each item the driver offers.
  std::vector<std::pair<int64_t, std::string>> menu;
};

// One dequeued buffer. `data` points into the driver's mapping and stays
// valid until the frame is requeued or streaming stops.
struct Frame {
  uint32_t index = 0;             // buffer index, to give back with RequeueFrame
  std::span<const uint8_t> data;  // bytesused bytes
  uint32_t sequence = 0;
  int64_t timestamp_ns = 0;  // CLOCK_MONOTONIC when the driver says so (see monotonic)
  bool monotonic = false;    // V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC
  bool error = false;        // V4L2_BUF_FLAG_ERROR: the data is damaged
};

class V4l2Device {
 public:
  explicit V4l2Device(V4l2Io& io) : io_(&io) {}
  ~V4l2Device();
  V4l2Device(const V4l2Device&) = delete;
  V4l2Device& operator=(const V4l2Device&) = delete;

  // Opens `path` non-blocking and checks it is a streaming video capture node
  // (-ENOTTY when it is some other kind of node).
  int Open(const std::string& path);
  void Close();
  bool is_open() const { return fd_ >= 0; }
  int fd() const { return fd_; }
  const std::string& path() const { return path_; }
  const Capabilities& capabilities() const { return caps_; }

  int QueryCapabilities(Capabilities* caps);
  int EnumerateFormats(std::vector<FormatDescription>* formats);
  // Discrete sizes; for stepwise/continuous ranges, the minimum and maximum.
  int EnumerateFrameSizes(FourCc pixel_format, std::vector<FrameSize>* sizes);
  // Discrete intervals; for stepwise/continuous ranges, the minimum and maximum.
  int EnumerateFrameIntervals(FourCc pixel_format, FrameSize size,
                              std::vector<Fraction>* intervals);

  // S_FMT then G_FMT: *format is replaced by what the driver chose, which may
  // differ from the request (the caller compares).
  int SetFormat(Format* format);
  int GetFormat(Format* format);
  // S_PARM then G_PARM: *interval is replaced by what the driver chose.
  int SetFrameInterval(Fraction* interval);
  int GetFrameInterval(Fraction* interval);

  // Controls by V4L2_CID_*. -EINVAL from QueryControl: the device lacks it.
  int QueryControl(uint32_t id, ControlInfo* info);
  // Every control the device has (V4L2_CTRL_FLAG_NEXT_CTRL walk), classes skipped.
  int EnumerateControls(std::vector<ControlInfo>* controls);
  int GetControl(uint32_t id, int32_t* value);
  // S_CTRL then G_CTRL: *value is replaced by the value read back.
  int SetControl(uint32_t id, int32_t* value);

  // REQBUFS(MMAP, buffer_count), QUERYBUF + mmap each, QBUF all, STREAMON.
  // The driver may grant more buffers than asked; fewer than asked is -ENOMEM.
  // On failure everything is undone.
  int StartStreaming(uint32_t buffer_count);
  // STREAMOFF, unmap, REQBUFS(0). Safe to call when not streaming.
  void StopStreaming();
  bool is_streaming() const { return streaming_; }
  uint32_t buffer_count() const { return static_cast<uint32_t>(buffers_.size()); }

  // DQBUF: 0 with *frame set, -EAGAIN when no buffer is ready, other -errno
  // (-ENODEV: unplugged; -EIO: the stream failed, restart it).
  int DequeueFrame(Frame* frame);
  // QBUF of a dequeued buffer.
  int RequeueFrame(uint32_t index);

 private:
  struct Buffer {
    void* address = nullptr;
    size_t length = 0;
  };
  int Xioctl(unsigned long request, void* arg) { return io_->Ioctl(fd_, request, arg); }
  void ReleaseBuffers();

  V4l2Io* io_;
  int fd_ = -1;
  std::string path_;
  Capabilities caps_;
  std::vector<Buffer> buffers_;
  bool streaming_ = false;
};

}  // namespace rigcal::capture
