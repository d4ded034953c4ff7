// SPDX-License-Identifier: Apache-2.0
// Frames to luma: good frames decode exactly (raw) or closely (JPEG); damaged
// MJPEG is rejected with a reason.
#include "capture/luma.h"

#include <gtest/gtest.h>

#include "capture/frame_generator.h"

namespace rigcal::capture {
namespace {

constexpr FourCc kMjpg = MakeFourCc('M', 'J', 'P', 'G');
constexpr FourCc kGrey = MakeFourCc('G', 'R', 'E', 'Y');
constexpr FourCc kYuyv = MakeFourCc('Y', 'U', 'Y', 'V');

std::vector<uint8_t> Pattern(uint32_t w, uint32_t h) {
  std::vector<uint8_t> p(static_cast<size_t>(w) * h);
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x)
      p[static_cast<size_t>(y) * w + x] = TestPatternLuma(1, 0, x, y);
  return p;
}

TEST(LumaDecoder, GreyAndYuyvWithLinePadding) {
  LumaDecoder decoder;
  LumaImage image;
  const Format grey{kGrey, 3, 2, 4, 8};
  const std::vector<uint8_t> g = {1, 2, 3, 0, 4, 5, 6};  // the last row needs no padding
  ASSERT_TRUE(decoder.Decode(grey, g, &image).ok());
  EXPECT_EQ(image.pixels, (std::vector<uint8_t>{1, 2, 3, 4, 5, 6}));
  const Format yuyv{kYuyv, 2, 2, 4, 8};
  const std::vector<uint8_t> y = {10, 128, 20, 128, 30, 128, 40, 128};
  ASSERT_TRUE(decoder.Decode(yuyv, y, &image).ok());
  EXPECT_EQ(image.pixels, (std::vector<uint8_t>{10, 20, 30, 40}));
  const auto short_frame = decoder.Decode(yuyv, std::span(y).first(6), &image);
  ASSERT_FALSE(short_frame.ok());
  EXPECT_NE(short_frame.error().find("truncated"), std::string::npos) << short_frame.error();
}

TEST(LumaDecoder, PackedRgbAndBgrGiveRec601Luma) {
  LumaDecoder decoder;
  LumaImage image;
  const Format rgb_format{MakeFourCc('R', 'G', 'B', '3'), 2, 2, 7, 14};
  const Format bgr_format{MakeFourCc('B', 'G', 'R', '3'), 2, 2, 7, 14};
  // Two pixels a row, one byte of line padding: white, red / green, blue.
  const std::vector<uint8_t> rgb = {255, 255, 255, 255, 0, 0, 9, 0, 255, 0, 0, 0, 255};
  ASSERT_TRUE(decoder.Decode(rgb_format, rgb, &image).ok());
  EXPECT_EQ(image.pixels, (std::vector<uint8_t>{255, 77, 149, 29}));
  std::vector<uint8_t> bgr = rgb;
  for (size_t pixel : {0, 3, 7, 10}) std::swap(bgr[pixel], bgr[pixel + 2]);
  ASSERT_TRUE(decoder.Decode(bgr_format, bgr, &image).ok());
  EXPECT_EQ(image.pixels, (std::vector<uint8_t>{255, 77, 149, 29}));
  const auto short_frame = decoder.Decode(rgb_format, std::span(rgb).first(12), &image);
  ASSERT_FALSE(short_frame.ok());
  EXPECT_NE(short_frame.error().find("truncated"), std::string::npos) << short_frame.error();
}

TEST(LumaDecoder, MjpegDecodesToTheLumaOfTheColourJpeg) {
  const uint32_t w = 64, h = 48;
  const auto pixels = Pattern(w, h);
  for (JpegLayout layout : {JpegLayout::kGrey, JpegLayout::kYcbcr422}) {
    auto jpeg = EncodeGreyJpeg(pixels, w, h, 95, layout);
    ASSERT_TRUE(jpeg.ok());
    LumaDecoder decoder;
    LumaImage image;
    ASSERT_TRUE(decoder.Decode({kMjpg, w, h, 0, 0}, *jpeg, &image).ok());
    double worst = 0;
    for (size_t i = 0; i < pixels.size(); ++i)
      worst = std::max(worst, std::abs(static_cast<double>(image.pixels[i]) - pixels[i]));
    EXPECT_LT(worst, 12) << static_cast<int>(layout);
    // Zero padding after EOI, as some webcams send, is fine.
    std::vector<uint8_t> padded = *jpeg;
    padded.resize(padded.size() + 100, 0);
    EXPECT_TRUE(decoder.Decode({kMjpg, w, h, 0, 0}, padded, &image).ok());
  }
}

TEST(LumaDecoder, RejectsDamagedMjpeg) {
  // Big and busy enough that half the file is entropy-coded data, not headers.
  const uint32_t w = 320, h = 240;
  std::vector<uint8_t> noise(static_cast<size_t>(w) * h);
  for (size_t i = 0; i < noise.size(); ++i)
    noise[i] = static_cast<uint8_t>((i * 2654435761u) >> 13);
  auto jpeg = EncodeGreyJpeg(noise, w, h, 90, JpegLayout::kYcbcr422);
  ASSERT_TRUE(jpeg.ok());
  LumaDecoder decoder;
  LumaImage image;
  const Format format{kMjpg, w, h, 0, 0};

  const auto truncated = decoder.Decode(format, std::span(*jpeg).first(jpeg->size() / 2), &image);
  ASSERT_FALSE(truncated.ok());
  EXPECT_NE(truncated.error().find("EOI"), std::string::npos) << truncated.error();

  std::vector<uint8_t> not_jpeg(200, 0x55);
  const auto garbage = decoder.Decode(format, not_jpeg, &image);
  ASSERT_FALSE(garbage.ok());
  EXPECT_NE(garbage.error().find("SOI"), std::string::npos) << garbage.error();

  // Cut in the middle but ending in EOI: libjpeg warns about premature end of data.
  std::vector<uint8_t> cut(jpeg->begin(), jpeg->begin() + static_cast<long>(jpeg->size() / 2));
  cut.push_back(0xff);
  cut.push_back(0xd9);
  const auto warned = decoder.Decode(format, cut, &image);
  ASSERT_FALSE(warned.ok());
  EXPECT_NE(warned.error().find("MJPG frame: JPEG decode warning"), std::string::npos)
      << warned.error();

  const auto wrong_size = decoder.Decode({kMjpg, 640, 480, 0, 0}, *jpeg, &image);
  ASSERT_FALSE(wrong_size.ok());
  EXPECT_NE(wrong_size.error().find("320x240 in a 640x480"), std::string::npos)
      << wrong_size.error();
}

TEST(JpegFileGenerator, ServesFilesInTurnAndOnlyAsMjpeg) {
  JpegFileGenerator generator({{0xff, 0xd8, 1, 0xff, 0xd9}, {0xff, 0xd8, 2, 2, 0xff, 0xd9}});
  std::vector<uint8_t> buffer(16);
  FrameRequest request;
  request.format = {kMjpg, 8, 8, 0, 64};
  EXPECT_EQ(generator.Generate(request, buffer), 5);
  request.frame_number = 1;
  EXPECT_EQ(generator.Generate(request, buffer), 6);
  EXPECT_EQ(generator.Generate(request, std::span(buffer).first(3)), -ENOSPC);
  request.format.pixel_format = kGrey;
  EXPECT_EQ(generator.Generate(request, buffer), -EINVAL);
}

}  // namespace
}  // namespace rigcal::capture
