// SPDX-License-Identifier: Apache-2.0
#include "image/image_file.h"

#include <png.h>

#include <cctype>
#include <csetjmp>
#include <cstring>
#include <vector>

#include "image/jpeg.h"
#include "util/atomic_file.h"
#include "util/checked_file.h"

namespace rigcal {
namespace {

constexpr uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

// Memory an ancillary chunk (text, ICC profile) may take when decompressed:
// a zTXt bomb stops here, not at the allocator.
constexpr png_alloc_size_t kPngChunkMallocMax = 8u << 20;

std::string TooManyPixels(uint64_t width, uint64_t height, const ImageLimits& limits) {
  return "header declares " + std::to_string(width) + "x" + std::to_string(height) +
         " pixels, more than the limit of " + std::to_string(limits.max_pixels) +
         " (--max-image-pixels)";
}

// What libpng's callbacks see: the bytes and the first error it raised.
struct PngInput {
  std::span<const uint8_t> bytes;
  size_t at = 0;
  char error[256] = {};
};

// libpng's error callback must not return: it records the message (libpng
// would print it on stderr otherwise) and jumps back to PngDecode's setjmp.
extern "C" void PngError(png_structp png, png_const_charp message) {
  auto* in = static_cast<PngInput*>(png_get_error_ptr(png));
  std::snprintf(in->error, sizeof(in->error), "%s", message);
  png_longjmp(png, 1);
}

// Warnings (an sRGB profile libpng knows to be off, say) do not make an image
// wrong; they are kept off stderr.
extern "C" void PngWarning(png_structp, png_const_charp) {}

extern "C" void PngRead(png_structp png, png_bytep out, size_t length) {
  auto* in = static_cast<PngInput*>(png_get_io_ptr(png));
  if (in->bytes.size() - in->at < length) {
    char message[96];
    std::snprintf(message, sizeof(message), "PNG cut short: %zu bytes needed at byte %zu of %zu",
                  length, in->at, in->bytes.size());
    png_error(png, message);
  }
  std::memcpy(out, in->bytes.data() + in->at, length);
  in->at += length;
}

// Out of line, so that no std::string lives in PngDecode's setjmp frame
// (with it inlined, gcc at -O1 warns that a longjmp may clobber it).
[[gnu::noinline]] bool RefuseHeader(uint64_t width, uint64_t height, int depth,
                                    const ImageLimits& limits, std::string* refusal) {
  if (width * height > limits.max_pixels) {
    *refusal = TooManyPixels(width, height, limits);
  } else if (depth > 8) {
    *refusal = std::to_string(depth) + "-bit samples; only 8-bit images are supported";
  }
  return !refusal->empty();
}

// The setjmp frame holds nothing with a destructor: a longjmp out of libpng
// skips no C++ cleanup. `grey` and `rows` are created by the caller.
bool PngDecode(PngInput* in, const ImageLimits& limits, cv::Mat* grey, std::vector<png_bytep>* rows,
               std::string* refusal) {
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, in, &PngError, &PngWarning);
  if (png == nullptr) {
    std::snprintf(in->error, sizeof(in->error), "libpng: cannot create a reader");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    std::snprintf(in->error, sizeof(in->error), "libpng: cannot create a reader");
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_set_read_fn(png, in, &PngRead);
  // Every CRC error is an error, in ancillary chunks too: the file is damaged.
  png_set_crc_action(png, PNG_CRC_ERROR_QUIT, PNG_CRC_ERROR_QUIT);
  const uint64_t side = std::min<uint64_t>(limits.max_pixels, PNG_UINT_31_MAX);
  png_set_user_limits(png, static_cast<png_uint_32>(side), static_cast<png_uint_32>(side));
  png_set_chunk_malloc_max(png, kPngChunkMallocMax);
  png_read_info(png, info);
  const png_uint_32 width = png_get_image_width(png, info);
  const png_uint_32 height = png_get_image_height(png, info);
  const int depth = png_get_bit_depth(png, info);
  const int colour = png_get_color_type(png, info);
  if (RefuseHeader(width, height, depth, limits, refusal)) {
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  if (colour == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (colour == PNG_COLOR_TYPE_GRAY && depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  png_set_strip_alpha(png);
  if (colour & PNG_COLOR_MASK_COLOR || colour == PNG_COLOR_TYPE_PALETTE) {
    // ITU-R BT.601 luma, as OpenCV's COLOR_BGR2GRAY and libjpeg's Y.
    png_set_rgb_to_gray_fixed(png, PNG_ERROR_ACTION_NONE, 29900, 58700);
  }
  png_set_interlace_handling(png);
  png_read_update_info(png, info);
  grey->create(static_cast<int>(height), static_cast<int>(width), CV_8U);
  rows->resize(height);
  for (png_uint_32 y = 0; y < height; ++y) (*rows)[y] = grey->ptr<uint8_t>(static_cast<int>(y));
  png_read_image(png, rows->data());
  png_read_end(png, nullptr);  // the chunks after the image, through IEND
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

Expected<cv::Mat> DecodePng(std::span<const uint8_t> bytes, const ImageLimits& limits) {
  PngInput in;
  in.bytes = bytes;
  cv::Mat grey;
  std::vector<png_bytep> rows;
  std::string refusal;
  if (!PngDecode(&in, limits, &grey, &rows, &refusal)) {
    if (!refusal.empty()) return MakeError(refusal);
    const std::string why = in.error;
    return MakeError(why.rfind("PNG", 0) == 0 ? why : "PNG: " + why);
  }
  return grey;
}

// The header of a PGM, "P5" (binary) or "P2" (ASCII): width, height,
// maxval, then one whitespace before the pixels.
struct PgmHeader {
  long width = 0, height = 0, maxval = 0;
  size_t pixels_at = 0;
};

Expected<PgmHeader> ReadPgmHeader(std::span<const uint8_t> bytes) {
  size_t at = 2;
  long values[3] = {0, 0, 0};
  for (long& v : values) {
    while (at < bytes.size() && (std::isspace(bytes[at]) || bytes[at] == '#')) {
      if (bytes[at] == '#') {
        while (at < bytes.size() && bytes[at] != '\n') ++at;
      } else {
        ++at;
      }
    }
    if (at >= bytes.size() || !std::isdigit(bytes[at])) return MakeError("PGM header is malformed");
    while (at < bytes.size() && std::isdigit(bytes[at])) {
      if (v > 100'000'000) return MakeError("PGM header is malformed (a number is too large)");
      v = 10 * v + (bytes[at++] - '0');
    }
  }
  if (values[0] <= 0 || values[1] <= 0 || values[2] <= 0 || values[2] > 65535) {
    return MakeError("PGM header is malformed");
  }
  return PgmHeader{values[0], values[1], values[2], at + 1};
}

// Netpbm's PGM is a header and a raster; decoding it here keeps OpenCV's
// decoder (which prints its failures on stderr) out of the way.
Expected<cv::Mat> DecodePgm(std::span<const uint8_t> bytes, const ImageLimits& limits) {
  const auto header = ReadPgmHeader(bytes);
  if (!header.ok()) return header.failure();
  const auto w = static_cast<uint64_t>(header->width), h = static_cast<uint64_t>(header->height);
  if (w * h > limits.max_pixels) return MakeError(TooManyPixels(w, h, limits));
  const int maxval = static_cast<int>(header->maxval);
  if (maxval > 255) return MakeError("16-bit samples; only 8-bit images are supported");
  const size_t count = static_cast<size_t>(w * h);
  const size_t have = header->pixels_at <= bytes.size() ? bytes.size() - header->pixels_at : 0;
  if (bytes[1] == '5' && have < count) {
    return MakeError("PGM cut short: " + std::to_string(have) + " of " + std::to_string(count) +
                     " bytes of pixel data for " + std::to_string(w) + "x" + std::to_string(h));
  }
  cv::Mat grey(static_cast<int>(h), static_cast<int>(w), CV_8U);
  uint8_t* out = grey.data;
  if (bytes[1] == '5') {
    std::memcpy(out, bytes.data() + header->pixels_at, count);
  } else {
    // Plain (ASCII) raster: decimal samples separated by whitespace.
    size_t at = header->pixels_at, read = 0;
    while (read < count) {
      while (at < bytes.size() && std::isspace(bytes[at])) ++at;
      if (at >= bytes.size()) {
        return MakeError("PGM cut short: " + std::to_string(read) + " of " + std::to_string(count) +
                         " samples for " + std::to_string(w) + "x" + std::to_string(h));
      }
      int v = 0;
      const size_t begin = at;
      while (at < bytes.size() && std::isdigit(bytes[at]) && v <= maxval)
        v = 10 * v + (bytes[at++] - '0');
      if (at == begin || v > maxval || (at < bytes.size() && !std::isspace(bytes[at]))) {
        return MakeError("PGM sample " + std::to_string(read + 1) + " at byte " +
                         std::to_string(begin) + " is not a number in 0-" + std::to_string(maxval));
      }
      out[read++] = static_cast<uint8_t>(v);
    }
  }
  if (maxval != 255) {
    for (size_t i = 0; i < count; ++i)
      out[i] = static_cast<uint8_t>((out[i] * 255 + maxval / 2) / maxval);
  }
  return grey;
}

}  // namespace

Expected<cv::Mat> DecodeGreyImage(std::span<const uint8_t> bytes, const std::string& source,
                                  const ImageLimits& limits) {
  auto fail = [&](const std::string& why) {
    return Expected<cv::Mat>(MakeError(source + ": cannot decode the image: " + why));
  };
  if (bytes.size() >= 2 && bytes[0] == 0xff && bytes[1] == 0xd8) {
    thread_local JpegDecoder decoder;
    cv::Mat grey;
    const Status s = decoder.DecodeGrey(
        bytes,
        [&](uint32_t width, uint32_t height) {
          grey.create(static_cast<int>(height), static_cast<int>(width), CV_8U);
          return grey.data;
        },
        limits.max_pixels);
    if (!s.ok()) return fail(s.error());
    return grey;
  }
  if (bytes.size() >= sizeof(kPngSignature) &&
      std::memcmp(bytes.data(), kPngSignature, sizeof(kPngSignature)) == 0) {
    auto grey = DecodePng(bytes, limits);
    if (!grey.ok()) return fail(grey.error());
    return grey;
  }
  if (bytes.size() >= 2 && bytes[0] == 'P' && (bytes[1] == '5' || bytes[1] == '2')) {
    auto grey = DecodePgm(bytes, limits);
    if (!grey.ok()) return fail(grey.error());
    return grey;
  }
  return fail("not a JPEG, PNG or PGM file");
}

Expected<cv::Mat> ReadGreyImage(const std::filesystem::path& path, const ImageLimits& limits) {
  const Expected<std::string> bytes = ReadFile(path, limits.max_file_bytes());
  if (!bytes.ok()) return bytes.failure();
  return DecodeGreyImage({reinterpret_cast<const uint8_t*>(bytes->data()), bytes->size()},
                         path.string(), limits);
}

}  // namespace rigcal
