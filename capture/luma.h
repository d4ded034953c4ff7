// SPDX-License-Identifier: Apache-2.0
#pragma once
// Frames to 8-bit luma, the only channel marker detection looks at.
// MJPG goes through image/jpeg.h (strict libturbojpeg decoding to grey); YUYV
// and GREY are copied out; packed RGB3 (bytes R,G,B) and BGR3 (B,G,R) give
// Rec. 601 luma, (77 R + 150 G + 29 B) / 256 rounded. A damaged frame is
// rejected with a message, never passed on half-decoded: calibration must not
// see grey blocks where markers were.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "capture/v4l2_device.h"
#include "image/jpeg.h"
#include "util/expected.h"

namespace rigcal::capture {

// Row-major, tightly packed (stride = width) 8-bit luma.
struct LumaImage {
  uint32_t width = 0;
  uint32_t height = 0;
  std::vector<uint8_t> pixels;
  uint8_t at(uint32_t x, uint32_t y) const { return pixels[static_cast<size_t>(y) * width + x]; }
};

// One per thread (holds a JPEG decompressor, not thread-safe).
class LumaDecoder {
 public:
  // Decodes one frame of `format` into *image (its storage is reused).
  // MJPG is rejected as JpegDecoder::DecodeGrey rejects it, or when its size
  // is not format's. YUYV, GREY, RGB3 and BGR3 are rejected when shorter than
  // bytes_per_line * (height - 1) + the bytes of one row.
  Status Decode(const Format& format, std::span<const uint8_t> data, LumaImage* image);

 private:
  JpegDecoder jpeg_;
};

}  // namespace rigcal::capture
