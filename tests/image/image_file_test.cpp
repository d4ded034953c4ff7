// Strict decoding of stored camera images: whole files decode to grey; files
// cut short or damaged are rejected with a line naming them and the problem
// (OpenCV alone would decode a truncated JPEG with a grey band, silently).

#include "image/image_file.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "image/jpeg.h"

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
  EXPECT_NE(Error(no_end).find("no IEND chunk"), std::string::npos) << Error(no_end);
  std::vector<uint8_t> flipped = png;
  flipped[flipped.size() / 2] ^= 0x40;
  EXPECT_NE(Error(flipped).find("is corrupt (CRC mismatch)"), std::string::npos) << Error(flipped);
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

TEST(ReadGreyImage, AMissingFileNamesThePath) {
  const auto r = ReadGreyImage("/nonexistent/cam0.png");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("/nonexistent/cam0.png"), std::string::npos) << r.error();
}

}  // namespace
}  // namespace rigcal
