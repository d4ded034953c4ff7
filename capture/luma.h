#pragma once
// Frames to 8-bit luma, the only channel marker detection looks at.
// MJPG goes through libturbojpeg (grey output: chroma is entropy-decoded, as
// the bitstream demands, but never transformed or upsampled); YUYV and GREY
// are copied out. A damaged frame is rejected with a message, never passed on
// half-decoded: calibration must not see grey blocks where markers were.

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "capture/v4l2_device.h"
#include "util/expected.h"

namespace rigcal::capture {

// Row-major, tightly packed (stride = width) 8-bit luma.
struct LumaImage {
  uint32_t width = 0;
  uint32_t height = 0;
  std::vector<uint8_t> pixels;
  uint8_t at(uint32_t x, uint32_t y) const { return pixels[size_t(y) * width + x]; }
};

// Owns a libturbojpeg decompressor; one per thread (not thread-safe).
class LumaDecoder {
 public:
  LumaDecoder();
  ~LumaDecoder();
  LumaDecoder(const LumaDecoder&) = delete;
  LumaDecoder& operator=(const LumaDecoder&) = delete;

  // Decodes one frame of `format` into *image (its storage is reused).
  // MJPG is rejected when it does not start with SOI, does not end with EOI
  // (trailing zero padding aside), decodes with a libjpeg warning (corrupt or
  // truncated data) or has a size other than format's. YUYV and GREY are
  // rejected when shorter than bytes_per_line * height.
  Status Decode(const Format& format, std::span<const uint8_t> data, LumaImage* image);

 private:
  void ResetHandle();
  void* handle_;  // tjhandle
};

enum class JpegLayout {
  kGrey,      // one component
  kYcbcr422,  // three components, chroma subsampled 2x1: what UVC webcams send
};

// Encodes 8-bit grey pixels (stride = width) as a baseline JPEG, for test
// patterns, fixtures and the simulator's mock cameras. kYcbcr422 encodes the
// grey picture as colour (zero chroma) so decoding costs what a webcam's does.
Expected<std::vector<uint8_t>> EncodeGreyJpeg(std::span<const uint8_t> pixels, uint32_t width,
                                              uint32_t height, int quality,
                                              JpegLayout layout = JpegLayout::kGrey);

}  // namespace rigcal::capture
