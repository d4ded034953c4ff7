// SPDX-License-Identifier: Apache-2.0
#include "capture/luma.h"

#include <cstring>

namespace rigcal::capture {
namespace {

constexpr FourCc kMjpg = MakeFourCc('M', 'J', 'P', 'G');
constexpr FourCc kJpeg = MakeFourCc('J', 'P', 'E', 'G');
constexpr FourCc kYuyv = MakeFourCc('Y', 'U', 'Y', 'V');
constexpr FourCc kGrey = MakeFourCc('G', 'R', 'E', 'Y');
constexpr FourCc kRgb24 = MakeFourCc('R', 'G', 'B', '3');
constexpr FourCc kBgr24 = MakeFourCc('B', 'G', 'R', '3');

uint32_t RawBytesPerPixel(FourCc f) {
  if (f == kGrey) return 1;
  if (f == kYuyv) return 2;
  if (f == kRgb24 || f == kBgr24) return 3;
  return 0;
}

// Rec. 601 luma in 8-bit fixed point (weights sum to 256, so white stays 255).
uint8_t LumaOfRgb(uint32_t r, uint32_t g, uint32_t b) {
  return static_cast<uint8_t>((77 * r + 150 * g + 29 * b + 128) >> 8);
}

std::string SizeText(uint32_t w, uint32_t h) { return std::to_string(w) + "x" + std::to_string(h); }

}  // namespace

Status LumaDecoder::Decode(const Format& format, std::span<const uint8_t> data, LumaImage* image) {
  const uint32_t w = format.width;
  const uint32_t h = format.height;
  if (const uint32_t bytes_per_pixel = RawBytesPerPixel(format.pixel_format)) {
    const size_t stride =
        std::max<size_t>(format.bytes_per_line, static_cast<size_t>(w) * bytes_per_pixel);
    // The last row need not carry the line padding.
    const size_t needed = h == 0 ? 0 : stride * (h - 1) + static_cast<size_t>(w) * bytes_per_pixel;
    if (data.size() < needed) {
      return MakeError(FourCcToString(format.pixel_format) + " frame truncated: " +
                       std::to_string(data.size()) + " of " + std::to_string(needed) + " bytes");
    }
    image->width = w;
    image->height = h;
    image->pixels.resize(static_cast<size_t>(w) * h);
    for (uint32_t y = 0; y < h; ++y) {
      const uint8_t* row = data.data() + stride * y;
      uint8_t* out = image->pixels.data() + static_cast<size_t>(w) * y;
      if (format.pixel_format == kGrey) {
        std::memcpy(out, row, w);
      } else if (format.pixel_format == kYuyv) {
        for (uint32_t x = 0; x < w; ++x) out[x] = row[2 * x];
      } else if (format.pixel_format == kRgb24) {
        for (uint32_t x = 0; x < w; ++x)
          out[x] = LumaOfRgb(row[3 * x], row[3 * x + 1], row[3 * x + 2]);
      } else {
        for (uint32_t x = 0; x < w; ++x)
          out[x] = LumaOfRgb(row[3 * x + 2], row[3 * x + 1], row[3 * x]);
      }
    }
    return OkStatus();
  }
  if (format.pixel_format != kMjpg && format.pixel_format != kJpeg) {
    return MakeError("pixel format " + FourCcToString(format.pixel_format) +
                     " is not supported (MJPG, YUYV, GREY, RGB3, BGR3 are)");
  }
  uint32_t jw = 0, jh = 0;
  if (const Status s = jpeg_.DecodeGrey(data, &image->pixels, &jw, &jh); !s.ok()) {
    return MakeError("MJPG frame: " + s.error());
  }
  if (jw != w || jh != h) {
    return MakeError("MJPG frame is " + SizeText(jw, jh) + " in a " + SizeText(w, h) + " stream");
  }
  image->width = w;
  image->height = h;
  return OkStatus();
}

}  // namespace rigcal::capture
