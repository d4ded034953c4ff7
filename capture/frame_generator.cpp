// SPDX-License-Identifier: Apache-2.0
#include "capture/frame_generator.h"

#include <cerrno>
#include <cstring>

#include "capture/luma.h"
#include "util/atomic_file.h"

namespace rigcal::capture {
namespace {

constexpr FourCc kMjpg = MakeFourCc('M', 'J', 'P', 'G');
constexpr FourCc kYuyv = MakeFourCc('Y', 'U', 'Y', 'V');
constexpr FourCc kGrey = MakeFourCc('G', 'R', 'E', 'Y');

int64_t CopyOut(std::span<const uint8_t> bytes, std::span<uint8_t> buffer) {
  if (bytes.size() > buffer.size()) return -ENOSPC;
  std::memcpy(buffer.data(), bytes.data(), bytes.size());
  return static_cast<int64_t>(bytes.size());
}

}  // namespace

uint8_t TestPatternLuma(int camera, uint64_t frame_number, uint32_t x, uint32_t y) {
  return static_cast<uint8_t>((x / 4 + y / 4 + uint32_t(camera) * 32 + uint32_t(frame_number)) &
                              0xff);
}

int64_t TestPatternGenerator::Generate(const FrameRequest& request, std::span<uint8_t> buffer) {
  const Format& f = request.format;
  if (f.pixel_format == kGrey || f.pixel_format == kYuyv) {
    const uint32_t bpp = f.pixel_format == kYuyv ? 2 : 1;
    const size_t stride = std::max<size_t>(f.bytes_per_line, static_cast<size_t>(f.width) * bpp);
    const size_t size = stride * f.height;
    if (size > buffer.size()) return -ENOSPC;
    for (uint32_t y = 0; y < f.height; ++y) {
      uint8_t* row = buffer.data() + stride * y;
      for (uint32_t x = 0; x < f.width; ++x) {
        const uint8_t luma = TestPatternLuma(request.camera, request.frame_number, x, y);
        if (bpp == 1) {
          row[x] = luma;
        } else {
          row[2 * x] = luma;
          row[2 * x + 1] = 128;
        }
      }
    }
    return static_cast<int64_t>(size);
  }
  if (f.pixel_format != kMjpg) return -EINVAL;
  std::lock_guard lock(mutex_);
  const auto key = std::make_tuple(request.camera, f.width, f.height);
  auto it = jpeg_cache_.find(key);
  if (it == jpeg_cache_.end()) {
    std::vector<uint8_t> pixels(static_cast<size_t>(f.width) * f.height);
    for (uint32_t y = 0; y < f.height; ++y) {
      for (uint32_t x = 0; x < f.width; ++x) {
        pixels[static_cast<size_t>(y) * f.width + x] = TestPatternLuma(request.camera, 0, x, y);
      }
    }
    auto jpeg = EncodeGreyJpeg(pixels, f.width, f.height, 90, JpegLayout::kYcbcr422);
    if (!jpeg.ok()) return -EIO;
    it = jpeg_cache_.emplace(key, std::move(jpeg).value()).first;
  }
  return CopyOut(it->second, buffer);
}

Expected<std::unique_ptr<JpegFileGenerator>> JpegFileGenerator::Load(
    const std::vector<std::filesystem::path>& files) {
  if (files.empty()) return MakeError("JpegFileGenerator: no files given");
  std::vector<std::vector<uint8_t>> jpegs;
  for (const auto& path : files) {
    auto bytes = ReadFile(path);
    if (!bytes.ok()) return bytes.failure();
    jpegs.emplace_back(bytes->begin(), bytes->end());
  }
  return std::make_unique<JpegFileGenerator>(std::move(jpegs));
}

int64_t JpegFileGenerator::Generate(const FrameRequest& request, std::span<uint8_t> buffer) {
  if (request.format.pixel_format != kMjpg) return -EINVAL;
  return CopyOut(jpegs_[request.frame_number % jpegs_.size()], buffer);
}

}  // namespace rigcal::capture
