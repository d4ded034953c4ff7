// SPDX-License-Identifier: Apache-2.0
#include "engine/live_status.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

namespace rigcal::engine {
namespace {

constexpr uint16_t kCodedCode = 1000;  // a surveyed coded marker: not a control point
constexpr uint16_t kNotInTheField = 2000;

// Common markers with codes 1..300 surveyed (control points), and one coded.
const Field& TestField() {
  static const Field field = [] {
    Field f;
    for (uint16_t code = 1; code <= 300; ++code) {
      FieldMarker m;
      m.code = code;
      m.position = Eigen::Vector3d(code, 0, 0);
      f.markers.push_back(m);
    }
    FieldMarker coded;
    coded.code = kCodedCode;
    coded.kind = MarkerKind::kCoded;
    coded.internal = 5;
    coded.position = Eigen::Vector3d(0, 1, 0);
    f.markers.push_back(coded);
    f.Reindex();
    return f;
  }();
  return field;
}

MarkerDetection At(double col, double row, MarkerKind kind = MarkerKind::kCommon,
                   uint16_t code = 1) {
  MarkerDetection m;
  m.kind = kind;
  m.code = code;
  m.pixel = {col, row};
  return m;
}

// `n` labelled control points spread along the diagonal of a 800x600 image,
// and one coded marker read (labelled, not a control point).
ImageDetections Labelled(int n) {
  ImageDetections d;
  for (int i = 0; i < n; ++i) {
    d.markers.push_back(At(800.0 * (i + 0.5) / n, 600.0 * (i + 0.5) / n, MarkerKind::kCommon,
                           static_cast<uint16_t>(i + 1)));
  }
  d.markers.push_back(At(10, 590, MarkerKind::kCoded, kCodedCode));
  return d;
}

capture::LumaImage Gray(uint32_t w, uint32_t h, uint8_t value) {
  capture::LumaImage luma;
  luma.width = w;
  luma.height = h;
  luma.pixels.assign(static_cast<size_t>(w) * h, value);
  return luma;
}

TEST(MeasureClippingTest, SharesOfDarkAndBrightPixels) {
  capture::LumaImage luma = Gray(64, 64, 128);
  for (uint32_t y = 0; y < 16; ++y) {  // the top quarter blown out
    for (uint32_t x = 0; x < 64; ++x) luma.pixels[y * 64 + x] = 255;
  }
  for (uint32_t y = 56; y < 64; ++y) {  // the bottom eighth black
    for (uint32_t x = 0; x < 64; ++x) luma.pixels[y * 64 + x] = 0;
  }
  double over = 0, under = 0;
  MeasureClipping(luma, 5, 250, &over, &under);
  EXPECT_DOUBLE_EQ(over, 0.25);
  EXPECT_DOUBLE_EQ(under, 0.125);
}

TEST(CameraLiveTest, VerdictGoesFromAimThroughOkToEnough) {
  LiveOptions options;  // 6 points, 5 epochs, 50 % of 16 x 9
  CameraLive cam(options);
  EXPECT_EQ(cam.Verdict(), "aim");
  // A preview with 5 labelled points: still aim; with 6: ok.
  cam.SetPreview(MakePreview(Gray(800, 600, 100), Labelled(5), TestField(), options));
  EXPECT_EQ(cam.Verdict(), "aim");
  cam.SetPreview(MakePreview(Gray(800, 600, 100), Labelled(6), TestField(), options));
  EXPECT_EQ(cam.Verdict(), "ok");
  // Five usable epochs on the diagonal: enough epochs, too little coverage.
  for (int i = 0; i < 5; ++i) cam.AddStored(Labelled(8), TestField(), 800, 600);
  EXPECT_LT(cam.ToJson()["coverage"].get<double>(), 0.5);
  EXPECT_EQ(cam.Verdict(), "ok");
  // Observations over every cell.
  ImageDetections everywhere;
  for (int r = 0; r < kCoverageRows; ++r) {
    for (int c = 0; c < kCoverageCols; ++c) {
      everywhere.markers.push_back(At((c + 0.5) * 800 / kCoverageCols,
                                      (r + 0.5) * 600 / kCoverageRows, MarkerKind::kCommon,
                                      static_cast<uint16_t>(1 + r * kCoverageCols + c)));
    }
  }
  cam.AddStored(everywhere, TestField(), 800, 600);
  EXPECT_TRUE(cam.CountsEnough());
  // The counts are enough; the precision waits for a calibration.
  EXPECT_EQ(cam.Verdict(), "ok");
  EXPECT_NE(cam.Advice().find("judged by a calibration once every camera"), std::string::npos)
      << cam.Advice();
  cam.StartJudging(6);
  EXPECT_EQ(cam.Verdict(), "ok");
  EXPECT_NE(cam.Advice().find("being judged by a calibration over 6 epochs"), std::string::npos)
      << cam.Advice();
  EXPECT_EQ(cam.ToJson()["precision"]["state"], "judging");
  // Too uncertain: what, where, and what to do.
  cam.SetJudged(CameraPrecision{0, 0.55, 0.91, "bottom left"}, 6);
  EXPECT_EQ(cam.Verdict(), "ok");
  EXPECT_NE(cam.Advice().find("its projection σ at 2 m is 0.55 px over most of its image (0.4 px "
                              "wanted), 0.91 px in the bottom left: take more epochs"),
            std::string::npos)
      << cam.Advice();
  cam.SetJudgingFailed("no consistent solution");
  EXPECT_EQ(cam.Verdict(), "ok");
  EXPECT_NE(cam.Advice().find("failed (no consistent solution)"), std::string::npos)
      << cam.Advice();
  cam.SetJudged(CameraPrecision{0, 0.31, 0.62, "top right"}, 7);
  EXPECT_EQ(cam.Verdict(), "enough");
  EXPECT_EQ(cam.Advice(), "");
  const auto j = cam.ToJson();
  EXPECT_EQ(j["precision"]["state"], "judged");
  EXPECT_EQ(j["precision"]["epochs"], 7);
  EXPECT_DOUBLE_EQ(j["precision"]["median_px"].get<double>(), 0.31);
  // A calibration without a figure for the camera leaves the counts to judge.
  CameraLive no_figure(options);
  no_figure.AddStored(everywhere, TestField(), 800, 600);
  for (int i = 0; i < 4; ++i) no_figure.AddStored(Labelled(8), TestField(), 800, 600);
  EXPECT_EQ(no_figure.Verdict(), "ok");
  no_figure.SetJudged(std::nullopt, 5);
  EXPECT_EQ(no_figure.Verdict(), "enough");
  // Without judge_precision the counts alone decide.
  LiveOptions counts_only = options;
  counts_only.judge_precision = false;
  CameraLive by_counts(counts_only);
  by_counts.AddStored(everywhere, TestField(), 800, 600);
  for (int i = 0; i < 4; ++i) by_counts.AddStored(Labelled(8), TestField(), 800, 600);
  EXPECT_EQ(by_counts.Verdict(), "enough");
  EXPECT_FALSE(by_counts.ToJson().contains("precision"));
  EXPECT_EQ(j["usable_epochs"], 6);
  EXPECT_DOUBLE_EQ(j["coverage"].get<double>(), 1.0);
  EXPECT_EQ(j["coverage_grid"]["counts"].size(), 144u);
  EXPECT_EQ(j["labelled"], 6);                    // the preview's
  EXPECT_EQ(j["preview"]["markers"].size(), 7u);  // the coded marker is drawn too
}

// The live figures count what the adjustment will use: a coded marker of a
// surveyed field, or a code the field lacks, is read but is no control
// point, so it neither fills a cell nor makes an epoch usable.
TEST(CameraLiveTest, OnlyControlPointsCountAsInTheCalibration) {
  LiveOptions options;
  options.judge_precision = false;  // the counts are under test
  options.enough_epochs = 1;
  options.enough_coverage = 0.0;
  CameraLive cam(options);
  ImageDetections not_control;
  for (int i = 0; i < 40; ++i) {
    not_control.markers.push_back(At(20.0 * i + 5, 15.0 * i + 5, MarkerKind::kCoded, kCodedCode));
    not_control.markers.push_back(
        At(20.0 * i + 5, 590 - 15.0 * i, MarkerKind::kCommon, kNotInTheField));
  }
  cam.AddStored(not_control, TestField(), 800, 600);
  nlohmann::json j = cam.ToJson();
  EXPECT_EQ(j["usable_epochs"], 0);
  EXPECT_EQ(j["coverage"], 0.0);
  EXPECT_EQ(j["stored_labelled"], 0);
  EXPECT_EQ(j["stored_coded"], 40);
  EXPECT_EQ(cam.Verdict(), "aim");
  EXPECT_NE(cam.Advice().find("1 more epoch in which it sees at least 6 labelled points"),
            std::string::npos)
      << cam.Advice();
  cam.AddStored(Labelled(6), TestField(), 800, 600);
  EXPECT_EQ(cam.ToJson()["usable_epochs"], 1);
  EXPECT_EQ(cam.Verdict(), "enough");
  EXPECT_EQ(cam.Advice(), "");
}

TEST(CameraLiveTest, EpochsWithTooFewPointsDoNotCount) {
  LiveOptions options;
  options.judge_precision = false;  // the counts are under test
  options.enough_epochs = 2;
  options.enough_coverage = 0.0;
  CameraLive cam(options);
  for (int i = 0; i < 4; ++i) cam.AddStored(Labelled(5), TestField(), 800, 600);
  EXPECT_EQ(cam.ToJson()["usable_epochs"], 0);
  EXPECT_EQ(cam.Verdict(), "aim");  // no preview: the last stored epoch's 5 points
  cam.AddStored(Labelled(6), TestField(), 800, 600);
  cam.AddStored(Labelled(7), TestField(), 800, 600);
  EXPECT_EQ(cam.Verdict(), "enough");
}

TEST(MakePreviewTest, ThumbnailIsAJpegOfTheAskedWidthWithDetectionsDrawn) {
  LiveOptions options;
  options.thumbnail_width = 400;
  ImageDetections d = Labelled(3);
  d.unlabelled.push_back(At(100, 500));
  d.rejected.push_back(At(700, 100));
  const CameraPreview p = MakePreview(Gray(800, 600, 128), d, TestField(), options);
  EXPECT_EQ(p.labelled, 3);  // the coded marker is read, not a control point
  EXPECT_EQ(p.coded, 1);
  EXPECT_EQ(p.unlabelled, 1);
  EXPECT_EQ(p.rejected, 1);
  ASSERT_TRUE(p.jpeg);
  const std::vector<uchar> bytes(p.jpeg->begin(), p.jpeg->end());
  const cv::Mat image = cv::imdecode(bytes, cv::IMREAD_COLOR);
  ASSERT_EQ(image.cols, 400);
  ASSERT_EQ(image.rows, 300);
  // Something coloured was drawn on the gray image (JPEG keeps gray gray).
  int coloured = 0;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b px = image.at<cv::Vec3b>(y, x);
      coloured += std::abs(px[1] - px[2]) > 60;
    }
  }
  EXPECT_GT(coloured, 20);
}

TEST(RigVerdictTest, EnoughOnlyWhenEveryCameraIs) {
  EXPECT_EQ(RigVerdict({"enough", "enough"}), "enough");
  EXPECT_EQ(RigVerdict({"enough", "ok"}), "ok");
  EXPECT_EQ(RigVerdict({"enough", "ok", "aim"}), "aim");
  EXPECT_EQ(RigVerdict({}), "aim");
}

TEST(LiveOptionsTest, Validate) {
  EXPECT_TRUE(LiveOptions{}.Validate().ok());
  LiveOptions bad;
  bad.enough_coverage = 1.5;
  EXPECT_FALSE(bad.Validate().ok());
  bad = LiveOptions{};
  bad.enough_epochs = 0;
  EXPECT_FALSE(bad.Validate().ok());
}

// Markers the decoder saw but could not read (calib/decode/too_small.h) are
// counted, drawn and listed as 's' marks; before any preview, the last
// stored epoch's count stands. Such a camera labels nothing: it is `aim`.
TEST(MakePreviewTest, MarkersTooSmallToReadAreCountedAndMarked) {
  LiveOptions options;
  options.thumbnail_width = 400;
  ImageDetections d;
  for (int i = 0; i < 5; ++i) {
    d.too_small.push_back({MarkerKind::kCoded, {100.0 + 120 * i, 300.0}, 17.0});
  }
  const CameraPreview p = MakePreview(Gray(800, 600, 128), d, TestField(), options);
  EXPECT_EQ(p.too_small, 5);
  EXPECT_EQ(p.labelled, 0);
  ASSERT_EQ(p.marks.size(), 5u);
  for (const PreviewMark& m : p.marks) EXPECT_EQ(m.kind, 's');
  ASSERT_TRUE(p.jpeg);
  const std::vector<uchar> bytes(p.jpeg->begin(), p.jpeg->end());
  const cv::Mat image = cv::imdecode(bytes, cv::IMREAD_COLOR);
  int magenta = 0;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const cv::Vec3b px = image.at<cv::Vec3b>(y, x);  // BGR
      magenta += px[0] - px[1] > 60 && px[2] - px[1] > 60;
    }
  }
  EXPECT_GT(magenta, 20);

  CameraLive cam(options);
  cam.AddStored(d, TestField(), 800, 600);
  nlohmann::json j = cam.ToJson();
  EXPECT_EQ(j["too_small"], 5);  // no preview yet: the stored epoch's
  EXPECT_EQ(j["stored_too_small"], 5);
  EXPECT_EQ(j["labelled"], 0);
  EXPECT_EQ(j["verdict"], "aim");
  // Its advice says how small, what the decoder reads, and what to do.
  const std::string advice = j["advice"].get<std::string>();
  EXPECT_NE(advice.find("5 markers seen but too small to read: 17 px across (median); coded "
                        "markers are read from 32 px"),
            std::string::npos)
      << advice;
  EXPECT_NE(advice.find("bring the rig closer or print larger markers"), std::string::npos)
      << advice;
  cam.SetPreview(p);
  EXPECT_NE(cam.Advice().find("bring the rig closer"), std::string::npos) << cam.Advice();
  j = cam.ToJson();
  EXPECT_EQ(j["too_small"], 5);
  ASSERT_EQ(j["preview"]["markers"].size(), 5u);
  EXPECT_EQ(j["preview"]["markers"][0][2], "s");
  EXPECT_EQ(j["verdict"], "aim");
  // However many such epochs are stored, and with no coverage asked for.
  LiveOptions lax = options;
  lax.enough_epochs = 1;
  lax.enough_coverage = 0.0;
  CameraLive far(lax);
  for (int i = 0; i < 10; ++i) far.AddStored(d, TestField(), 800, 600);
  EXPECT_EQ(far.ToJson()["usable_epochs"], 0);
  EXPECT_EQ(far.Verdict(), "aim");
}

}  // namespace
}  // namespace rigcal::engine
