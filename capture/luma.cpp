#include "capture/luma.h"

#include <turbojpeg.h>

#include <cstring>

namespace rigcal::capture {
namespace {

constexpr FourCc kMjpg = MakeFourCc('M', 'J', 'P', 'G');
constexpr FourCc kJpeg = MakeFourCc('J', 'P', 'E', 'G');
constexpr FourCc kYuyv = MakeFourCc('Y', 'U', 'Y', 'V');
constexpr FourCc kGrey = MakeFourCc('G', 'R', 'E', 'Y');

std::string SizeText(uint32_t w, uint32_t h) { return std::to_string(w) + "x" + std::to_string(h); }

}  // namespace

LumaDecoder::LumaDecoder() : handle_(tjInitDecompress()) {}
LumaDecoder::~LumaDecoder() {
  if (handle_) tjDestroy(static_cast<tjhandle>(handle_));
}

// libturbojpeg 2.1 leaves a decompressor that failed mid-header in a state
// where the next header read fails too; a fresh one costs little and failures
// are rare.
void LumaDecoder::ResetHandle() {
  if (handle_) tjDestroy(static_cast<tjhandle>(handle_));
  handle_ = tjInitDecompress();
}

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
  if (!handle_) return MakeError("libturbojpeg: cannot create a decompressor");
  if (data.size() < 4 || data[0] != 0xff || data[1] != 0xd8) {
    return MakeError("MJPG frame of " + std::to_string(data.size()) +
                     " bytes does not start with a JPEG SOI marker");
  }
  // Some webcams pad the payload with zeros after EOI; anything else after
  // the last marker means the frame was cut short.
  size_t end = data.size();
  while (end > 2 && data[end - 1] == 0) --end;
  if (data[end - 2] != 0xff || data[end - 1] != 0xd9) {
    return MakeError("MJPG frame of " + std::to_string(data.size()) +
                     " bytes does not end with EOI (truncated)");
  }
  auto* tj = static_cast<tjhandle>(handle_);
  int jw = 0, jh = 0, subsampling = 0, colorspace = 0;
  if (tjDecompressHeader3(tj, data.data(), static_cast<unsigned long>(end), &jw, &jh, &subsampling,
                          &colorspace) != 0) {
    Status error = MakeError(std::string("MJPG header: ") + tjGetErrorStr2(tj));
    ResetHandle();
    return error;
  }
  if (uint32_t(jw) != w || uint32_t(jh) != h) {
    return MakeError("MJPG frame is " + SizeText(uint32_t(jw), uint32_t(jh)) + " in a " +
                     SizeText(w, h) + " stream");
  }
  image->width = w;
  image->height = h;
  image->pixels.resize(size_t(w) * h);
  if (tjDecompress2(tj, data.data(), static_cast<unsigned long>(end), image->pixels.data(), jw, jw,
                    jh, TJPF_GRAY, TJFLAG_STOPONWARNING) != 0) {
    const bool warning = tjGetErrorCode(tj) == TJERR_WARNING;
    Status error = MakeError(std::string("MJPG decode ") + (warning ? "warning" : "error") + ": " +
                             tjGetErrorStr2(tj));
    ResetHandle();
    return error;
  }
  return OkStatus();
}

Expected<std::vector<uint8_t>> EncodeGreyJpeg(std::span<const uint8_t> pixels, uint32_t width,
                                              uint32_t height, int quality, JpegLayout layout) {
  if (pixels.size() < size_t(width) * height) return MakeError("EncodeGreyJpeg: too few pixels");
  tjhandle tj = tjInitCompress();
  if (!tj) return MakeError("libturbojpeg: cannot create a compressor");
  std::vector<uint8_t> rgb;
  const uint8_t* source = pixels.data();
  int pixel_format = TJPF_GRAY;
  int subsampling = TJSAMP_GRAY;
  if (layout == JpegLayout::kYcbcr422) {
    rgb.resize(size_t(width) * height * 3);
    for (size_t i = 0; i < size_t(width) * height; ++i) {
      rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = pixels[i];
    }
    source = rgb.data();
    pixel_format = TJPF_RGB;
    subsampling = TJSAMP_422;
  }
  unsigned char* out = nullptr;
  unsigned long size = 0;
  const int r = tjCompress2(tj, source, int(width), 0, int(height), pixel_format, &out, &size,
                            subsampling, quality, 0);
  Expected<std::vector<uint8_t>> result =
      r == 0 ? Expected<std::vector<uint8_t>>(std::vector<uint8_t>(out, out + size))
             : Expected<std::vector<uint8_t>>(
                   MakeError(std::string("JPEG encode: ") + tjGetErrorStr2(tj)));
  tjFree(out);
  tjDestroy(tj);
  return result;
}

}  // namespace rigcal::capture
