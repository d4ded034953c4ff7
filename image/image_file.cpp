#include "image/image_file.h"

#include <zlib.h>

#include <cctype>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "image/jpeg.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

constexpr uint8_t kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

uint32_t BigEndian32(const uint8_t* p) {
  return (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | uint32_t(p[3]);
}

// Walks the chunks: libpng would stop at the first bad CRC, but only after
// printing to stderr, and OpenCV returns nothing better than an empty image.
Status CheckPng(std::span<const uint8_t> bytes) {
  size_t at = sizeof(kPngSignature);
  int chunks = 0;
  while (at < bytes.size()) {
    if (bytes.size() - at < 12) {
      return MakeError("PNG cut short in chunk " + std::to_string(chunks + 1) + " (byte " +
                       std::to_string(at) + " of " + std::to_string(bytes.size()) + ")");
    }
    const uint32_t length = BigEndian32(bytes.data() + at);
    const uint8_t* type = bytes.data() + at + 4;
    if (length > bytes.size() - at - 12) {
      return MakeError("PNG cut short: chunk " +
                       std::string(reinterpret_cast<const char*>(type), 4) + " at byte " +
                       std::to_string(at) + " needs " + std::to_string(length) + " bytes, " +
                       std::to_string(bytes.size() - at - 12) + " remain");
    }
    const uint32_t stored = BigEndian32(type + 4 + length);
    const uint32_t computed = static_cast<uint32_t>(crc32(crc32(0L, Z_NULL, 0), type, 4 + length));
    if (stored != computed) {
      return MakeError("PNG chunk " + std::string(reinterpret_cast<const char*>(type), 4) +
                       " at byte " + std::to_string(at) + " is corrupt (CRC mismatch)");
    }
    ++chunks;
    at += 12 + length;
    if (std::memcmp(type, "IEND", 4) == 0) return OkStatus();
  }
  return MakeError("PNG cut short: no IEND chunk after " + std::to_string(chunks) + " chunks");
}

// Binary PGM: "P5", width, height, maxval, one whitespace, then the pixels.
Status CheckPgm(std::span<const uint8_t> bytes) {
  if (bytes[1] != '5') return OkStatus();  // ASCII P2: OpenCV's parser reports its own errors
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
    while (at < bytes.size() && std::isdigit(bytes[at]) && v < 1000000)
      v = 10 * v + (bytes[at++] - '0');
  }
  if (values[0] <= 0 || values[1] <= 0 || values[2] <= 0 || values[2] > 65535) {
    return MakeError("PGM header is malformed");
  }
  ++at;  // the single whitespace before the pixels
  const size_t needed = size_t(values[0]) * size_t(values[1]) * (values[2] > 255 ? 2 : 1);
  const size_t have = at <= bytes.size() ? bytes.size() - at : 0;
  if (have < needed) {
    return MakeError("PGM cut short: " + std::to_string(have) + " of " + std::to_string(needed) +
                     " bytes of pixel data for " + std::to_string(values[0]) + "x" +
                     std::to_string(values[1]));
  }
  return OkStatus();
}

}  // namespace

Expected<cv::Mat> DecodeGreyImage(std::span<const uint8_t> bytes, const std::string& source) {
  auto fail = [&](const std::string& why) {
    return Expected<cv::Mat>(MakeError(source + ": cannot decode the image: " + why));
  };
  if (bytes.size() >= 2 && bytes[0] == 0xff && bytes[1] == 0xd8) {
    thread_local JpegDecoder decoder;
    cv::Mat grey;
    const Status s = decoder.DecodeGrey(bytes, [&](uint32_t width, uint32_t height) {
      grey.create(int(height), int(width), CV_8U);
      return grey.data;
    });
    if (!s.ok()) return fail(s.error());
    return grey;
  }
  if (bytes.size() >= sizeof(kPngSignature) &&
      std::memcmp(bytes.data(), kPngSignature, sizeof(kPngSignature)) == 0) {
    if (const Status s = CheckPng(bytes); !s.ok()) return fail(s.error());
  } else if (bytes.size() >= 2 && bytes[0] == 'P' && (bytes[1] == '5' || bytes[1] == '2')) {
    if (const Status s = CheckPgm(bytes); !s.ok()) return fail(s.error());
  } else {
    return fail("not a JPEG, PNG or PGM file");
  }
  // Unchanged first: IMREAD_GRAYSCALE would quietly shift 16-bit data down.
  cv::Mat decoded;
  try {
    const cv::Mat buffer(1, int(bytes.size()), CV_8U, const_cast<uint8_t*>(bytes.data()));
    decoded = cv::imdecode(buffer, cv::IMREAD_UNCHANGED);
    if (decoded.empty()) return fail("the decoder rejected it");
    if (decoded.depth() != CV_8U) {
      return fail(std::to_string(8 * decoded.elemSize1()) +
                  "-bit samples; only 8-bit images are supported");
    }
    if (decoded.channels() == 3) cv::cvtColor(decoded, decoded, cv::COLOR_BGR2GRAY);
    if (decoded.channels() == 4) cv::cvtColor(decoded, decoded, cv::COLOR_BGRA2GRAY);
  } catch (const cv::Exception& e) {
    return fail(e.what());
  }
  if (decoded.channels() != 1) return fail(std::to_string(decoded.channels()) + " channels");
  return decoded;
}

Expected<cv::Mat> ReadGreyImage(const std::filesystem::path& path) {
  const Expected<std::string> bytes = ReadFile(path);
  if (!bytes.ok()) return MakeError(bytes.error());
  return DecodeGreyImage({reinterpret_cast<const uint8_t*>(bytes->data()), bytes->size()},
                         path.string());
}

}  // namespace rigcal
