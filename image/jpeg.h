// SPDX-License-Identifier: Apache-2.0
#pragma once
// JPEG to and from 8-bit grey through libturbojpeg: the one JPEG codec of
// rigcal, for webcam MJPEG frames (capture/luma.h) and stored epoch images
// (calib/epoch). Decoding is strict: a JPEG that is cut short or corrupt is
// rejected with a message, never returned half-decoded, because calibration
// must not see grey blocks where markers were.

#include <cstdint>
#include <functional>
#include <span>
#include <vector>

#include "util/expected.h"

namespace rigcal {

// Owns a libturbojpeg decompressor; one per thread (not thread-safe).
class JpegDecoder {
 public:
  JpegDecoder();
  ~JpegDecoder();
  JpegDecoder(const JpegDecoder&) = delete;
  JpegDecoder& operator=(const JpegDecoder&) = delete;

  // Decodes a whole JPEG to grey, row-major with stride = width, into
  // *pixels (its storage is reused); *width, *height get the image size.
  // Rejected: data that does not start with SOI or has no EOI (truncated),
  // a header libjpeg cannot read, a header declaring more than `max_pixels`
  // (checked before anything is allocated), or any libjpeg warning while
  // decoding (corrupt or truncated entropy data). Bytes after the EOI
  // (zero padding some webcams add, or anything else appended) are not part
  // of the image and are ignored. Colour JPEGs are decoded to their luma.
  Status DecodeGrey(std::span<const uint8_t> data, std::vector<uint8_t>* pixels, uint32_t* width,
                    uint32_t* height, uint64_t max_pixels = kMaxJpegPixels);
  // The same, into the width * height bytes that `allocate(width, height)`
  // returns once the header is read (e.g. a cv::Mat's, with no copy after).
  Status DecodeGrey(std::span<const uint8_t> data,
                    const std::function<uint8_t*(uint32_t width, uint32_t height)>& allocate,
                    uint64_t max_pixels = kMaxJpegPixels);

  // The default pixel limit (image/image_file.h's kDefaultMaxImagePixels).
  static constexpr uint64_t kMaxJpegPixels = 100'000'000;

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

}  // namespace rigcal
