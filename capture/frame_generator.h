// SPDX-License-Identifier: Apache-2.0
#pragma once
// Where a mock camera's pictures come from. The mock V4L2 device asks its
// generator for each frame as the frame's exposure time comes due; test
// patterns and JPEG files live here, and the simulator (tools/) plugs in its
// own rendering of the field through the same interface — capture/ itself
// knows nothing about what is in the picture.

#include <cstdint>
#include <filesystem>
#include <map>
#include <mutex>
#include <span>
#include <string>
#include <vector>

#include "capture/v4l2_device.h"
#include "util/expected.h"

namespace rigcal::capture {

struct FrameRequest {
  int camera = 0;             // the mock camera's index
  uint64_t frame_number = 0;  // counts from 0 at each STREAMON (= the V4L2 sequence)
  int64_t timestamp_ns = 0;   // the time the frame is stamped with (CLOCK_MONOTONIC)
  Format format;              // the negotiated format; the buffer holds size_image bytes
};

class FrameGenerator {
 public:
  virtual ~FrameGenerator() = default;
  // Writes one frame for `request` into `buffer`. Returns the number of bytes
  // written (bytesused), or -errno: -EINVAL when the format is not one the
  // generator can make, -ENOSPC when `buffer` is too small.
  virtual int64_t Generate(const FrameRequest& request, std::span<uint8_t> buffer) = 0;
};

// Luma of the test pattern: a diagonal ramp shifted by camera and frame
// number, so tests can tell cameras and frames apart by pixel values.
uint8_t TestPatternLuma(int camera, uint64_t frame_number, uint32_t x, uint32_t y);

// Test patterns in GREY, YUYV (chroma 128) and MJPG. For MJPG the pattern of
// frame 0 is JPEG-encoded once per camera and format and then served as is,
// so serving costs a copy (like a camera's DMA), not an encode.
class TestPatternGenerator final : public FrameGenerator {
 public:
  int64_t Generate(const FrameRequest& request, std::span<uint8_t> buffer) override;

 private:
  std::mutex mutex_;
  std::map<std::tuple<int, uint32_t, uint32_t>, std::vector<uint8_t>> jpeg_cache_;
};

// Serves JPEG files in turn (MJPG only). Size is not checked against the
// negotiated format: a camera sends what it sends, and the decoder says so.
class JpegFileGenerator final : public FrameGenerator {
 public:
  static Expected<std::unique_ptr<JpegFileGenerator>> Load(
      const std::vector<std::filesystem::path>& files);
  explicit JpegFileGenerator(std::vector<std::vector<uint8_t>> jpegs) : jpegs_(std::move(jpegs)) {}
  int64_t Generate(const FrameRequest& request, std::span<uint8_t> buffer) override;

 private:
  std::vector<std::vector<uint8_t>> jpegs_;
};

}  // namespace rigcal::capture
