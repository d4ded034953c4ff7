// SPDX-License-Identifier: Apache-2.0
#include "capture/v4l2_device.h"

#include <fcntl.h>

#include <cerrno>
#include <cstring>

namespace rigcal::capture {
namespace {

template <size_t N>
std::string FromCString(const uint8_t (&chars)[N]) {
  return std::string(reinterpret_cast<const char*>(chars),
                     strnlen(reinterpret_cast<const char*>(chars), N));
}

template <size_t N>
std::string FromCString(const char (&chars)[N]) {
  return std::string(chars, strnlen(chars, N));
}

}  // namespace

std::string FourCcToString(FourCc code) {
  std::string s(4, ' ');
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((code >> (8 * i)) & 0xff);
    s[static_cast<size_t>(i)] = (c >= 32 && c < 127) ? c : '?';
  }
  return s;
}

FourCc FourCcFromString(const std::string& text) {
  if (text.size() != 4) return 0;
  return MakeFourCc(text[0], text[1], text[2], text[3]);
}

V4l2Device::~V4l2Device() { Close(); }

int V4l2Device::Open(const std::string& path) {
  Close();
  const int fd = io_->Open(path.c_str(), O_RDWR | O_NONBLOCK);
  if (fd < 0) return fd;
  fd_ = fd;
  path_ = path;
  if (const int r = QueryCapabilities(&caps_); r < 0) {
    Close();
    return r;
  }
  if (!caps_.IsVideoCapture()) {
    Close();
    return -ENOTTY;
  }
  return 0;
}

void V4l2Device::Close() {
  if (fd_ < 0) return;
  StopStreaming();
  io_->Close(fd_);
  fd_ = -1;
}

int V4l2Device::QueryCapabilities(Capabilities* caps) {
  v4l2_capability cap{};
  if (const int r = Xioctl(VIDIOC_QUERYCAP, &cap); r < 0) return r;
  caps->driver = FromCString(cap.driver);
  caps->card = FromCString(cap.card);
  caps->bus_info = FromCString(cap.bus_info);
  caps->capabilities = cap.capabilities;
  // Drivers without per-node caps describe the node with the device's caps.
  caps->device_caps =
      (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
  return 0;
}

int V4l2Device::EnumerateFormats(std::vector<FormatDescription>* formats) {
  formats->clear();
  for (uint32_t i = 0;; ++i) {
    v4l2_fmtdesc d{};
    d.index = i;
    d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    const int r = Xioctl(VIDIOC_ENUM_FMT, &d);
    if (r == -EINVAL) return 0;  // the end of the list
    if (r < 0) return r;
    formats->push_back(
        {d.pixelformat, FromCString(d.description), (d.flags & V4L2_FMT_FLAG_COMPRESSED) != 0});
  }
}

int V4l2Device::EnumerateFrameSizes(FourCc pixel_format, std::vector<FrameSize>* sizes) {
  sizes->clear();
  for (uint32_t i = 0;; ++i) {
    v4l2_frmsizeenum e{};
    e.index = i;
    e.pixel_format = pixel_format;
    const int r = Xioctl(VIDIOC_ENUM_FRAMESIZES, &e);
    if (r == -EINVAL) return 0;
    if (r < 0) return r;
    if (e.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
      sizes->push_back({e.discrete.width, e.discrete.height});
    } else {
      sizes->push_back({e.stepwise.min_width, e.stepwise.min_height});
      sizes->push_back({e.stepwise.max_width, e.stepwise.max_height});
      return 0;
    }
  }
}

int V4l2Device::EnumerateFrameIntervals(FourCc pixel_format, FrameSize size,
                                        std::vector<Fraction>* intervals) {
  intervals->clear();
  for (uint32_t i = 0;; ++i) {
    v4l2_frmivalenum e{};
    e.index = i;
    e.pixel_format = pixel_format;
    e.width = size.width;
    e.height = size.height;
    const int r = Xioctl(VIDIOC_ENUM_FRAMEINTERVALS, &e);
    if (r == -EINVAL) return 0;
    if (r < 0) return r;
    if (e.type == V4L2_FRMIVAL_TYPE_DISCRETE) {
      intervals->push_back({e.discrete.numerator, e.discrete.denominator});
    } else {
      intervals->push_back({e.stepwise.min.numerator, e.stepwise.min.denominator});
      intervals->push_back({e.stepwise.max.numerator, e.stepwise.max.denominator});
      return 0;
    }
  }
}

int V4l2Device::SetFormat(Format* format) {
  v4l2_format f{};
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  f.fmt.pix.pixelformat = format->pixel_format;
  f.fmt.pix.width = format->width;
  f.fmt.pix.height = format->height;
  f.fmt.pix.field = V4L2_FIELD_NONE;
  if (const int r = Xioctl(VIDIOC_S_FMT, &f); r < 0) return r;
  return GetFormat(format);
}

int V4l2Device::GetFormat(Format* format) {
  v4l2_format f{};
  f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (const int r = Xioctl(VIDIOC_G_FMT, &f); r < 0) return r;
  format->pixel_format = f.fmt.pix.pixelformat;
  format->width = f.fmt.pix.width;
  format->height = f.fmt.pix.height;
  format->bytes_per_line = f.fmt.pix.bytesperline;
  format->size_image = f.fmt.pix.sizeimage;
  return 0;
}

int V4l2Device::SetFrameInterval(Fraction* interval) {
  v4l2_streamparm p{};
  p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  p.parm.capture.timeperframe.numerator = interval->numerator;
  p.parm.capture.timeperframe.denominator = interval->denominator;
  if (const int r = Xioctl(VIDIOC_S_PARM, &p); r < 0) return r;
  return GetFrameInterval(interval);
}

int V4l2Device::GetFrameInterval(Fraction* interval) {
  v4l2_streamparm p{};
  p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (const int r = Xioctl(VIDIOC_G_PARM, &p); r < 0) return r;
  if (!(p.parm.capture.capability & V4L2_CAP_TIMEPERFRAME)) return -ENOTTY;
  interval->numerator = p.parm.capture.timeperframe.numerator;
  interval->denominator = p.parm.capture.timeperframe.denominator;
  return 0;
}

int V4l2Device::QueryControl(uint32_t id, ControlInfo* info) {
  v4l2_queryctrl q{};
  q.id = id;
  if (const int r = Xioctl(VIDIOC_QUERYCTRL, &q); r < 0) return r;
  if (q.flags & V4L2_CTRL_FLAG_DISABLED) return -EINVAL;
  info->id = q.id;
  info->type = q.type;
  info->name = FromCString(q.name);
  info->minimum = q.minimum;
  info->maximum = q.maximum;
  info->step = static_cast<uint64_t>(q.step);
  info->default_value = q.default_value;
  info->flags = q.flags;
  info->menu.clear();
  if (q.type == V4L2_CTRL_TYPE_MENU || q.type == V4L2_CTRL_TYPE_INTEGER_MENU) {
    for (int64_t i = q.minimum; i <= q.maximum; ++i) {
      v4l2_querymenu m{};
      m.id = q.id;
      m.index = static_cast<uint32_t>(i);
      if (Xioctl(VIDIOC_QUERYMENU, &m) < 0) continue;  // a hole in the menu
      info->menu.emplace_back(i, q.type == V4L2_CTRL_TYPE_MENU
                                     ? FromCString(m.name)
                                     : std::to_string(static_cast<long long>(m.value)));
    }
  }
  return 0;
}

int V4l2Device::EnumerateControls(std::vector<ControlInfo>* controls) {
  controls->clear();
  uint32_t next = V4L2_CTRL_FLAG_NEXT_CTRL;
  for (;;) {
    v4l2_queryctrl q{};
    q.id = next;
    const int r = Xioctl(VIDIOC_QUERYCTRL, &q);
    if (r == -EINVAL) return 0;
    if (r < 0) return r;
    next = q.id | V4L2_CTRL_FLAG_NEXT_CTRL;
    if (q.type == V4L2_CTRL_TYPE_CTRL_CLASS || (q.flags & V4L2_CTRL_FLAG_DISABLED)) continue;
    ControlInfo info;
    if (QueryControl(q.id, &info) == 0) controls->push_back(std::move(info));
  }
}

int V4l2Device::GetControl(uint32_t id, int32_t* value) {
  v4l2_control c{};
  c.id = id;
  if (const int r = Xioctl(VIDIOC_G_CTRL, &c); r < 0) return r;
  *value = c.value;
  return 0;
}

int V4l2Device::SetControl(uint32_t id, int32_t* value) {
  v4l2_control c{};
  c.id = id;
  c.value = *value;
  if (const int r = Xioctl(VIDIOC_S_CTRL, &c); r < 0) return r;
  const int r = GetControl(id, value);
  // Buttons and other write-only controls cannot be read back.
  return r == -EACCES ? 0 : r;
}

int V4l2Device::StartStreaming(uint32_t buffer_count) {
  if (streaming_) return -EBUSY;
  v4l2_requestbuffers req{};
  req.count = buffer_count;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  if (const int r = Xioctl(VIDIOC_REQBUFS, &req); r < 0) return r;
  buffers_.assign(req.count, Buffer{});
  int result = req.count < buffer_count ? -ENOMEM : 0;
  for (uint32_t i = 0; result == 0 && i < req.count; ++i) {
    v4l2_buffer b{};
    b.index = i;
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    result = Xioctl(VIDIOC_QUERYBUF, &b);
    if (result == 0)
      result = io_->Mmap(fd_, b.length, static_cast<off_t>(b.m.offset), &buffers_[i].address);
    if (result == 0) buffers_[i].length = b.length;
  }
  for (uint32_t i = 0; result == 0 && i < req.count; ++i) result = RequeueFrame(i);
  if (result == 0) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    result = Xioctl(VIDIOC_STREAMON, &type);
  }
  if (result < 0) {
    ReleaseBuffers();
    return result;
  }
  streaming_ = true;
  return 0;
}

void V4l2Device::StopStreaming() {
  if (streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    Xioctl(VIDIOC_STREAMOFF, &type);  // fails after an unplug; the buffers go anyway
    streaming_ = false;
  }
  ReleaseBuffers();
}

void V4l2Device::ReleaseBuffers() {
  if (buffers_.empty()) return;
  {
    // STREAMOFF also returns every queued buffer; needed when STREAMON failed.
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    Xioctl(VIDIOC_STREAMOFF, &type);
  }
  for (Buffer& b : buffers_) {
    if (b.address) io_->Munmap(b.address, b.length);
  }
  buffers_.clear();
  v4l2_requestbuffers req{};
  req.count = 0;
  req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  req.memory = V4L2_MEMORY_MMAP;
  Xioctl(VIDIOC_REQBUFS, &req);
}

int V4l2Device::DequeueFrame(Frame* frame) {
  v4l2_buffer b{};
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  if (const int r = Xioctl(VIDIOC_DQBUF, &b); r < 0) return r;
  if (b.index >= buffers_.size()) return -EIO;  // a driver bug; never trust it with memory
  const Buffer& buffer = buffers_[b.index];
  frame->index = b.index;
  frame->data = {static_cast<const uint8_t*>(buffer.address),
                 std::min<size_t>(b.bytesused, buffer.length)};
  frame->sequence = b.sequence;
  frame->timestamp_ns =
      int64_t{b.timestamp.tv_sec} * 1'000'000'000 + int64_t{b.timestamp.tv_usec} * 1000;
  frame->monotonic = (b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC;
  frame->error = (b.flags & V4L2_BUF_FLAG_ERROR) != 0;
  return 0;
}

int V4l2Device::RequeueFrame(uint32_t index) {
  v4l2_buffer b{};
  b.index = index;
  b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  b.memory = V4L2_MEMORY_MMAP;
  return Xioctl(VIDIOC_QBUF, &b);
}

}  // namespace rigcal::capture
