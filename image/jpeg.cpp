// SPDX-License-Identifier: Apache-2.0
#include "image/jpeg.h"

#include <turbojpeg.h>

#include <string>

namespace rigcal {

JpegDecoder::JpegDecoder() : handle_(tjInitDecompress()) {}

JpegDecoder::~JpegDecoder() {
  if (handle_) tjDestroy(static_cast<tjhandle>(handle_));
}

// libturbojpeg 2.1 leaves a decompressor that failed mid-header in a state
// where the next header read fails too; a fresh one costs little and failures
// are rare.
void JpegDecoder::ResetHandle() {
  if (handle_) tjDestroy(static_cast<tjhandle>(handle_));
  handle_ = tjInitDecompress();
}

Status JpegDecoder::DecodeGrey(std::span<const uint8_t> data, std::vector<uint8_t>* pixels,
                               uint32_t* width, uint32_t* height, uint64_t max_pixels) {
  return DecodeGrey(
      data,
      [&](uint32_t w, uint32_t h) {
        pixels->resize(static_cast<size_t>(w) * static_cast<size_t>(h));
        *width = w;
        *height = h;
        return pixels->data();
      },
      max_pixels);
}

Status JpegDecoder::DecodeGrey(
    std::span<const uint8_t> data,
    const std::function<uint8_t*(uint32_t width, uint32_t height)>& allocate, uint64_t max_pixels) {
  if (!handle_) return MakeError("libturbojpeg: cannot create a decompressor");
  if (data.size() < 2 || data[0] != 0xff || data[1] != 0xd8) {
    return MakeError("JPEG of " + std::to_string(data.size()) +
                     " bytes does not start with an SOI marker");
  }
  if (data.size() < 4)
    return MakeError("JPEG of " + std::to_string(data.size()) +
                     " bytes is cut short: nothing after its SOI marker");
  // The image ends at the last EOI; bytes after it (zero padding, or data
  // some tool appended) are left out. No EOI at all means the data was cut
  // short. (In entropy-coded data 0xFF is always stuffed, so FF D9 there can
  // only be an EOI; one inside a marker segment, an Exif thumbnail's, say,
  // leaves the main image's data short, which libjpeg reports below.)
  size_t end = data.size();
  while (end > 2 && !(data[end - 2] == 0xff && data[end - 1] == 0xd9)) --end;
  if (end <= 2) {
    return MakeError("JPEG of " + std::to_string(data.size()) +
                     " bytes does not end with an EOI marker (truncated)");
  }
  auto* tj = static_cast<tjhandle>(handle_);
  int w = 0, h = 0, subsampling = 0, colorspace = 0;
  if (tjDecompressHeader3(tj, data.data(), static_cast<unsigned long>(end), &w, &h, &subsampling,
                          &colorspace) != 0) {
    Status error = MakeError(std::string("JPEG header: ") + tjGetErrorStr2(tj));
    ResetHandle();
    return error;
  }
  if (static_cast<uint64_t>(w) * static_cast<uint64_t>(h) > max_pixels) {
    return MakeError("header declares " + std::to_string(w) + "x" + std::to_string(h) +
                     " pixels, more than the limit of " + std::to_string(max_pixels) +
                     " (--max-image-pixels)");
  }
  uint8_t* const pixels = allocate(static_cast<uint32_t>(w), static_cast<uint32_t>(h));
  // Grey output: chroma is entropy-decoded, as the bitstream demands, but
  // never transformed or upsampled.
  if (tjDecompress2(tj, data.data(), static_cast<unsigned long>(end), pixels, w, w, h, TJPF_GRAY,
                    TJFLAG_STOPONWARNING) != 0) {
    const bool warning = tjGetErrorCode(tj) == TJERR_WARNING;
    Status error = MakeError(std::string("JPEG decode ") + (warning ? "warning" : "error") + ": " +
                             tjGetErrorStr2(tj));
    ResetHandle();
    return error;
  }
  return OkStatus();
}

Expected<std::vector<uint8_t>> EncodeGreyJpeg(std::span<const uint8_t> pixels, uint32_t width,
                                              uint32_t height, int quality, JpegLayout layout) {
  if (pixels.size() < static_cast<size_t>(width) * height)
    return MakeError("EncodeGreyJpeg: too few pixels");
  tjhandle tj = tjInitCompress();
  if (!tj) return MakeError("libturbojpeg: cannot create a compressor");
  std::vector<uint8_t> rgb;
  const uint8_t* source = pixels.data();
  int pixel_format = TJPF_GRAY;
  int subsampling = TJSAMP_GRAY;
  if (layout == JpegLayout::kYcbcr422) {
    rgb.resize(static_cast<size_t>(width) * height * 3);
    for (size_t i = 0; i < static_cast<size_t>(width) * height; ++i) {
      rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = pixels[i];
    }
    source = rgb.data();
    pixel_format = TJPF_RGB;
    subsampling = TJSAMP_422;
  }
  unsigned char* out = nullptr;
  unsigned long size = 0;
  const int r = tjCompress2(tj, source, static_cast<int>(width), 0, static_cast<int>(height),
                            pixel_format, &out, &size, subsampling, quality, 0);
  Expected<std::vector<uint8_t>> result =
      r == 0 ? Expected<std::vector<uint8_t>>(std::vector<uint8_t>(out, out + size))
             : Expected<std::vector<uint8_t>>(
                   MakeError(std::string("JPEG encode: ") + tjGetErrorStr2(tj)));
  tjFree(out);
  tjDestroy(tj);
  return result;
}

}  // namespace rigcal
