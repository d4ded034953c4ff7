// SPDX-License-Identifier: Apache-2.0
// Strict decoding of stored camera images: whole files decode to grey; files
// cut short or damaged are rejected with a line naming them and the problem
// (OpenCV alone would decode a truncated JPEG with a grey band, silently).

#include "image/image_file.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <zlib.h>

#include <fstream>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "image/jpeg.h"
#include "tests/testing/test_directory.h"

namespace rigcal {
namespace {

cv::Mat Pattern(int width = 64, int height = 48) {
  cv::Mat m(height, width, CV_8U);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x)
      m.at<uint8_t>(y, x) = static_cast<uint8_t>(((x / 8 + y / 8) % 2) ? 220 : 30);
  }
  return m;
}

std::vector<uint8_t> Encode(const cv::Mat& m, const std::string& ext) {
  std::vector<uint8_t> bytes;
  cv::imencode(ext, m, bytes);
  return bytes;
}

std::string Error(const std::vector<uint8_t>& bytes) {
  const auto r = DecodeGreyImage(bytes, "s1/e0003/cam2.x");
  return r.ok() ? std::string("decoded") : r.error();
}

TEST(DecodeGreyImage, WholeFilesOfEachFormatDecodeToGrey) {
  const cv::Mat pattern = Pattern();
  for (const std::string ext : {".png", ".pgm"}) {
    const auto r = DecodeGreyImage(Encode(pattern, ext), "cam0" + ext);
    ASSERT_TRUE(r.ok()) << r.error();
    EXPECT_EQ(cv::norm(*r, pattern, cv::NORM_INF), 0.0) << ext;
  }
  const auto jpeg =
      EncodeGreyJpeg({pattern.data, pattern.total()}, 64, 48, 95, JpegLayout::kYcbcr422);
  ASSERT_TRUE(jpeg.ok());
  const auto r = DecodeGreyImage(*jpeg, "cam0.jpg");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->cols, 64);
  EXPECT_EQ(r->rows, 48);
  EXPECT_LT(cv::norm(*r, pattern, cv::NORM_L1) / pattern.total(), 4.0);

  cv::Mat colour;
  cv::cvtColor(pattern, colour, cv::COLOR_GRAY2BGR);
  const auto from_colour = DecodeGreyImage(Encode(colour, ".png"), "colour.png");
  ASSERT_TRUE(from_colour.ok()) << from_colour.error();
  EXPECT_EQ(from_colour->type(), CV_8U);
  EXPECT_LE(cv::norm(*from_colour, pattern, cv::NORM_INF), 1.0);
}

TEST(DecodeGreyImage, JpegCutShortOrCorruptIsRejected) {
  const cv::Mat pattern = Pattern(256, 192);
  auto jpeg = EncodeGreyJpeg({pattern.data, pattern.total()}, 256, 192, 90).value();
  std::vector<uint8_t> half(jpeg.begin(), jpeg.begin() + static_cast<long>(jpeg.size() / 2));
  EXPECT_EQ(Error(half), "s1/e0003/cam2.x: cannot decode the image: JPEG of " +
                             std::to_string(half.size()) +
                             " bytes does not end with an EOI marker (truncated)");
  // The same with an EOI glued on: the entropy data ends early.
  half.push_back(0xff);
  half.push_back(0xd9);
  EXPECT_NE(Error(half).find("JPEG decode warning"), std::string::npos) << Error(half);
  // Issue 29, 10: only the SOI marker ("does not start with an SOI marker" was said).
  EXPECT_EQ(Error({0xff, 0xd8}),
            "s1/e0003/cam2.x: cannot decode the image: JPEG of 2 bytes is cut short: nothing "
            "after its SOI marker");
  // Trailing zero padding after EOI, as some webcams send, is fine.
  jpeg.insert(jpeg.end(), 16, 0);
  EXPECT_EQ(Error(jpeg), "decoded");
}

TEST(DecodeGreyImage, PngCutShortOrCorruptIsRejected) {
  const std::vector<uint8_t> png = Encode(Pattern(), ".png");
  const std::vector<uint8_t> cut(png.begin(), png.end() - 20);
  EXPECT_NE(Error(cut).find("s1/e0003/cam2.x: cannot decode the image: PNG cut short"),
            std::string::npos)
      << Error(cut);
  const std::vector<uint8_t> no_end(png.begin(), png.end() - 12);  // whole chunks, no IEND
  EXPECT_NE(Error(no_end).find("PNG cut short"), std::string::npos) << Error(no_end);
  std::vector<uint8_t> flipped = png;
  flipped[flipped.size() / 2] ^= 0x40;
  // Inside the compressed data zlib's check fires before the chunk's CRC.
  EXPECT_NE(Error(flipped).find("PNG: IDAT: incorrect data check"), std::string::npos)
      << Error(flipped);
  std::vector<uint8_t> bad_crc = png;
  bad_crc[bad_crc.size() - 13] ^= 0x01;  // the last byte of IDAT's CRC
  EXPECT_NE(Error(bad_crc).find("PNG: IDAT: CRC error"), std::string::npos) << Error(bad_crc);
}

TEST(DecodeGreyImage, PgmCutShortIsRejected) {
  const std::vector<uint8_t> pgm = Encode(Pattern(), ".pgm");
  const std::vector<uint8_t> cut(pgm.begin(), pgm.end() - 100);
  EXPECT_NE(Error(cut).find("PGM cut short: 2972 of 3072 bytes of pixel data for 64x48"),
            std::string::npos)
      << Error(cut);
}

TEST(DecodeGreyImage, SixteenBitSamplesAreRefusedNotShifted) {
  EXPECT_EQ(
      Error(Encode(cv::Mat(8, 8, CV_16U, cv::Scalar(4000)), ".png")),
      "s1/e0003/cam2.x: cannot decode the image: 16-bit samples; only 8-bit images are supported");
}

TEST(DecodeGreyImage, OtherBytesAreNotAnImage) {
  EXPECT_EQ(Error({'h', 'e', 'l', 'l', 'o'}),
            "s1/e0003/cam2.x: cannot decode the image: not a JPEG, PNG or PGM file");
  EXPECT_EQ(Error({}), "s1/e0003/cam2.x: cannot decode the image: not a JPEG, PNG or PGM file");
}

// A PNG whose IHDR declares width x height (CRC recomputed), with the
// small image's data after it.
std::vector<uint8_t> PngDeclaring(uint32_t width, uint32_t height) {
  std::vector<uint8_t> png = Encode(Pattern(), ".png");
  // Signature (8), IHDR length (4), "IHDR" (4), then width and height.
  for (int k = 0; k < 4; ++k) {
    png[16 + k] = static_cast<uint8_t>(width >> (24 - 8 * k));
    png[20 + k] = static_cast<uint8_t>(height >> (24 - 8 * k));
  }
  const uint32_t crc = static_cast<uint32_t>(crc32(crc32(0L, Z_NULL, 0), png.data() + 12, 17));
  for (int k = 0; k < 4; ++k) png[29 + k] = static_cast<uint8_t>(crc >> (24 - 8 * k));
  return png;
}

// A baseline JPEG whose SOF0 declares width x height.
std::vector<uint8_t> JpegDeclaring(uint16_t width, uint16_t height) {
  const cv::Mat pattern = Pattern();
  std::vector<uint8_t> jpeg = EncodeGreyJpeg({pattern.data, pattern.total()}, 64, 48, 90).value();
  for (size_t i = 2; i + 9 < jpeg.size(); ++i) {
    if (jpeg[i] == 0xff && jpeg[i + 1] == 0xc0) {
      jpeg[i + 5] = static_cast<uint8_t>(height >> 8);
      jpeg[i + 6] = static_cast<uint8_t>(height);
      jpeg[i + 7] = static_cast<uint8_t>(width >> 8);
      jpeg[i + 8] = static_cast<uint8_t>(width);
      return jpeg;
    }
  }
  ADD_FAILURE() << "no SOF0 marker";
  return jpeg;
}

TEST(DecodeGreyImage, HeadersDeclaringTooManyPixelsAreRefusedBeforeDecoding) {
  const std::string limit = "more than the limit of 100000000 (--max-image-pixels)";
  EXPECT_EQ(
      Error(PngDeclaring(40000, 30000)),
      "s1/e0003/cam2.x: cannot decode the image: header declares 40000x30000 pixels, " + limit);
  EXPECT_EQ(
      Error(JpegDeclaring(60000, 50000)),
      "s1/e0003/cam2.x: cannot decode the image: header declares 60000x50000 pixels, " + limit);
  const std::string pgm = "P5\n40000 30000\n255\n0123456789";
  EXPECT_EQ(
      Error({pgm.begin(), pgm.end()}),
      "s1/e0003/cam2.x: cannot decode the image: header declares 40000x30000 pixels, " + limit);

  // The JPEG decoder allocates nothing for such a header.
  JpegDecoder decoder;
  bool allocated = false;
  const Status s = decoder.DecodeGrey(JpegDeclaring(60000, 50000), [&](uint32_t, uint32_t) {
    allocated = true;
    return static_cast<uint8_t*>(nullptr);
  });
  EXPECT_FALSE(s.ok());
  EXPECT_FALSE(allocated);

  // A lower limit refuses a real image; a higher one lets a big header
  // through to the decoder, which finds too little data.
  const auto small = DecodeGreyImage(Encode(Pattern(), ".png"), "cam0.png", ImageLimits{1000});
  ASSERT_FALSE(small.ok());
  EXPECT_NE(small.error().find("header declares 64x48 pixels, more than the limit of 1000"),
            std::string::npos)
      << small.error();
  const auto raised =
      DecodeGreyImage(PngDeclaring(12000, 10000), "cam0.png", ImageLimits{200'000'000});
  ASSERT_FALSE(raised.ok());
  EXPECT_EQ(raised.error().find("limit"), std::string::npos) << raised.error();
}

TEST(DecodeGreyImage, DataAfterTheEoiIsNotTruncation) {
  const cv::Mat pattern = Pattern();
  auto jpeg = EncodeGreyJpeg({pattern.data, pattern.total()}, 64, 48, 95).value();
  const std::string appended = "trailing bytes some tool appended";
  jpeg.insert(jpeg.end(), appended.begin(), appended.end());
  const auto r = DecodeGreyImage(jpeg, "cam0.jpg");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->cols, 64);
}

TEST(DecodeGreyImage, PlainPgmDecodes) {
  const std::string pgm = "P2\n# comment\n3 2\n15\n0 15 5\n10 15 0\n";
  const auto r =
      DecodeGreyImage({reinterpret_cast<const uint8_t*>(pgm.data()), pgm.size()}, "cam0.pgm");
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->at<uint8_t>(0, 1), 255);
  EXPECT_EQ(r->at<uint8_t>(0, 2), 85);
  EXPECT_EQ(r->at<uint8_t>(1, 0), 170);
  const std::string cut = "P2\n3 2\n255\n0 1 2 3\n";
  EXPECT_EQ(Error({cut.begin(), cut.end()}),
            "s1/e0003/cam2.x: cannot decode the image: PGM cut short: 4 of 6 samples for 3x2");
}

TEST(ReadGreyImage, OnlyRegularFilesOfBoundedSizeAreRead) {
  const testing::TestDirectory dir("image");
  const std::filesystem::path fifo = dir.path() / "cam0.png";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  // Opened with nobody writing, a FIFO would block forever.
  const auto from_fifo = ReadGreyImage(fifo);
  ASSERT_FALSE(from_fifo.ok());
  EXPECT_EQ(from_fifo.error(), fifo.string() + ": not a regular file (a device, FIFO or socket)");
  const auto from_device = ReadGreyImage("/dev/zero");
  ASSERT_FALSE(from_device.ok());
  EXPECT_EQ(from_device.error(), "/dev/zero: not a regular file (a device, FIFO or socket)");
  const auto from_dir = ReadGreyImage(dir.path());
  ASSERT_FALSE(from_dir.ok());
  EXPECT_EQ(from_dir.error(), dir.path().string() + ": is a directory, not a file");

  // The size cap follows the pixel limit: 4 bytes a pixel and 1 MiB.
  const std::filesystem::path big = dir.path() / "cam1.pgm";
  { std::ofstream(big) << "P5\n10 10\n255\n"; }
  std::filesystem::resize_file(big, (1u << 20) + 4 * 1000 + 1);
  const auto too_big = ReadGreyImage(big, ImageLimits{1000});
  ASSERT_FALSE(too_big.ok());
  EXPECT_EQ(too_big.error(), big.string() + ": file of 1052577 bytes is larger than the limit of " +
                                 "1052576 bytes");
  EXPECT_TRUE(ReadGreyImage(big).ok());
}

TEST(ReadGreyImage, AMissingFileNamesThePath) {
  const auto r = ReadGreyImage("/nonexistent/cam0.png");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("/nonexistent/cam0.png"), std::string::npos) << r.error();
}

}  // namespace
}  // namespace rigcal
