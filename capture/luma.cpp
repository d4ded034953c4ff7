#include "capture/luma.h"

#include <cstring>

namespace rigcal::capture {
namespace {

constexpr FourCc kMjpg = MakeFourCc('M', 'J', 'P', 'G');
constexpr FourCc kJpeg = MakeFourCc('J', 'P', 'E', 'G');
constexpr FourCc kYuyv = MakeFourCc('Y', 'U', 'Y', 'V');
constexpr FourCc kGrey = MakeFourCc('G', 'R', 'E', 'Y');

std::string SizeText(uint32_t w, uint32_t h) { return std::to_string(w) + "x" + std::to_string(h); }

}  // namespace

Status LumaDecoder::Decode(const Format& format, std::span<const uint8_t> data, LumaImage* image) {
  const uint32_t w = format.width;
  const uint32_t h = format.height;
  if (format.pixel_format == kYuyv || format.pixel_format == kGrey) {
    const uint32_t bytes_per_pixel = format.pixel_format == kYuyv ? 2 : 1;
    const size_t stride = std::max<size_t>(format.bytes_per_line, size_t(w) * bytes_per_pixel);
    // The last row need not carry the line padding.
    const size_t needed = h == 0 ? 0 : stride * (h - 1) + size_t(w) * bytes_per_pixel;
    if (data.size() < needed) {
      return MakeError(FourCcToString(format.pixel_format) + " frame truncated: " +
                       std::to_string(data.size()) + " of " + std::to_string(needed) + " bytes");
    }
    image->width = w;
    image->height = h;
    image->pixels.resize(size_t(w) * h);
    for (uint32_t y = 0; y < h; ++y) {
      const uint8_t* row = data.data() + stride * y;
      uint8_t* out = image->pixels.data() + size_t(w) * y;
      if (bytes_per_pixel == 1) {
        std::memcpy(out, row, w);
      } else {
        for (uint32_t x = 0; x < w; ++x) out[x] = row[2 * x];
      }
    }
    return OkStatus();
  }
  if (format.pixel_format != kMjpg && format.pixel_format != kJpeg) {
    return MakeError("pixel format " + FourCcToString(format.pixel_format) +
                     " is not supported (MJPG, YUYV, GREY are)");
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
