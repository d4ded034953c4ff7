// SPDX-License-Identifier: Apache-2.0
// The mock kernel's ioctls: DeviceIoctl dispatches each request to the
// handler of its family, which answers with the kernel's semantics (vb2 for
// buffers and streaming, the control framework for controls, a driver's
// nearest-match for formats and intervals).

#include <linux/videodev2.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

#include "capture/mock/mock_v4l2.h"
#include "capture/mock/mock_v4l2_node.h"

namespace rigcal::capture {
namespace {

using mock_internal::BufferOffset;
using mock_internal::kMjpg;
using mock_internal::MakeFormat;
using mock_internal::MockControl;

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

bool HasFormat(const MockCameraSpec& spec, FourCc f) {
  return std::find(spec.formats.begin(), spec.formats.end(), f) != spec.formats.end();
}

void FillPixFormat(const Format& format, v4l2_format* f) {
  std::memset(&f->fmt.pix, 0, sizeof(f->fmt.pix));
  f->fmt.pix.pixelformat = format.pixel_format;
  f->fmt.pix.width = format.width;
  f->fmt.pix.height = format.height;
  f->fmt.pix.bytesperline = format.bytes_per_line;
  f->fmt.pix.sizeimage = format.size_image;
  f->fmt.pix.field = V4L2_FIELD_NONE;
  f->fmt.pix.colorspace = V4L2_COLORSPACE_SRGB;
}

}  // namespace

const MockCameraSpec& MockV4l2Io::SpecOf(const Node& node) const {
  return cameras_[static_cast<size_t>(node.camera)]->spec;
}

int MockV4l2Io::DeviceIoctl(int fd, Node& node, unsigned long request, void* arg) {
  switch (request) {
    case VIDIOC_QUERYCAP:
      return QueryCapIoctl(node, arg);
    case VIDIOC_ENUM_FMT:
      return EnumFormatIoctl(node, arg);
    case VIDIOC_ENUM_FRAMESIZES:
      return EnumFrameSizesIoctl(node, arg);
    case VIDIOC_ENUM_FRAMEINTERVALS:
      return EnumFrameIntervalsIoctl(node, arg);
    case VIDIOC_G_FMT:
    case VIDIOC_S_FMT:
    case VIDIOC_TRY_FMT:
      return FormatIoctl(node, request, arg);
    case VIDIOC_G_PARM:
    case VIDIOC_S_PARM:
      return ParmIoctl(node, request, arg);
    case VIDIOC_QUERYCTRL:
      return QueryCtrlIoctl(node, arg);
    case VIDIOC_QUERYMENU:
      return QueryMenuIoctl(node, arg);
    case VIDIOC_G_CTRL:
    case VIDIOC_S_CTRL:
      return CtrlIoctl(node, request, arg);
    case VIDIOC_REQBUFS:
      return ReqBufsIoctl(fd, node, arg);
    case VIDIOC_QUERYBUF:
    case VIDIOC_QBUF:
    case VIDIOC_DQBUF:
      return BufferIoctl(fd, node, request, arg);
    case VIDIOC_STREAMON:
    case VIDIOC_STREAMOFF:
      return StreamIoctl(fd, node, request, arg);
    default:
      return -ENOTTY;
  }
}

int MockV4l2Io::QueryCapIoctl(const Node& node, void* arg) const {
  const MockCameraSpec& spec = SpecOf(node);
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

int MockV4l2Io::EnumFormatIoctl(const Node& node, void* arg) const {
  const MockCameraSpec& spec = SpecOf(node);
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

int MockV4l2Io::EnumFrameSizesIoctl(const Node& node, void* arg) const {
  const MockCameraSpec& spec = SpecOf(node);
  auto* e = static_cast<v4l2_frmsizeenum*>(arg);
  if (!HasFormat(spec, e->pixel_format) || e->index >= spec.sizes.size()) return -EINVAL;
  e->type = V4L2_FRMSIZE_TYPE_DISCRETE;
  e->discrete.width = spec.sizes[e->index].width;
  e->discrete.height = spec.sizes[e->index].height;
  return 0;
}

int MockV4l2Io::EnumFrameIntervalsIoctl(const Node& node, void* arg) const {
  const MockCameraSpec& spec = SpecOf(node);
  auto* e = static_cast<v4l2_frmivalenum*>(arg);
  const FrameSize size{e->width, e->height};
  if (!HasFormat(spec, e->pixel_format) ||
      std::find(spec.sizes.begin(), spec.sizes.end(), size) == spec.sizes.end() ||
      e->index >= spec.intervals.size()) {
    return -EINVAL;
  }
  e->type = V4L2_FRMIVAL_TYPE_DISCRETE;
  e->discrete.numerator = spec.intervals[e->index].numerator;
  e->discrete.denominator = spec.intervals[e->index].denominator;
  return 0;
}

int MockV4l2Io::FormatIoctl(Node& node, unsigned long request, void* arg) {
  const MockCameraSpec& spec = SpecOf(node);
  auto* f = static_cast<v4l2_format*>(arg);
  if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return -EINVAL;
  if (request == VIDIOC_G_FMT) {
    FillPixFormat(node.format, f);
    return 0;
  }
  // Like a driver: an unknown pixel format becomes the default one and
  // the size the nearest the camera has; never -EINVAL.
  const FourCc pf =
      HasFormat(spec, f->fmt.pix.pixelformat) ? f->fmt.pix.pixelformat : spec.formats[0];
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
  FillPixFormat(chosen, f);
  return 0;
}

int MockV4l2Io::ParmIoctl(Node& node, unsigned long request, void* arg) {
  const MockCameraSpec& spec = SpecOf(node);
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

int MockV4l2Io::QueryCtrlIoctl(const Node& node, void* arg) const {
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
      (info.id == V4L2_CID_WHITE_BALANCE_TEMPERATURE && value_of(V4L2_CID_AUTO_WHITE_BALANCE))) {
    q->flags |= V4L2_CTRL_FLAG_INACTIVE;
  }
  return 0;
}

int MockV4l2Io::QueryMenuIoctl(const Node& node, void* arg) const {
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

int MockV4l2Io::CtrlIoctl(Node& node, unsigned long request, void* arg) {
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

int MockV4l2Io::ReqBufsIoctl(int fd, Node& node, void* arg) {
  const MockCameraSpec& spec = SpecOf(node);
  auto* req = static_cast<v4l2_requestbuffers*>(arg);
  if (req->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || req->memory != V4L2_MEMORY_MMAP) return -EINVAL;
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

int MockV4l2Io::BufferIoctl(int fd, Node& node, unsigned long request, void* arg) {
  using State = Node::Buffer::State;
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

int MockV4l2Io::StreamIoctl(int fd, Node& node, unsigned long request, void* arg) {
  using State = Node::Buffer::State;
  const MockCameraSpec& spec = SpecOf(node);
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

}  // namespace rigcal::capture
