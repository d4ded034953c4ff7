// SPDX-License-Identifier: Apache-2.0
#include "calib/decode/detect.h"

#include <gtest/gtest.h>

#include <Eigen/SVD>
#include <cmath>
#include <map>
#include <opencv2/imgcodecs.hpp>

#include "tests/calib/decode/synthetic.h"

namespace rigcal {
namespace {

using testing::GridField;
using testing::LookAtPlane;
using testing::PlaneScene;
using testing::Render;
using testing::TruePixel;

struct Score {
  int found = 0, wrong = 0, unlabelled = 0, rejected = 0;
  double sum_sq_common = 0, sum_sq_coded = 0;
  int n_common = 0, n_coded = 0;
  double RmsCommon() const { return n_common ? std::sqrt(sum_sq_common / n_common) : 0; }
  double RmsCoded() const { return n_coded ? std::sqrt(sum_sq_coded / n_coded) : 0; }
};

// Markers wholly inside the image, with a small margin.
int CountVisible(const PlaneScene& s) {
  int n = 0;
  for (const auto& m : s.markers) {
    const double r = m.kind == MarkerKind::kCoded ? s.coded_radius_mm : 0.75 * s.common_side_mm;
    // Code dots (0.18 R across) at least 5 px across in every direction.
    const double eps = 0.01;
    Eigen::Matrix2d j;
    j.col(0) = (testing::ApplyH(s.image_from_plane, m.centre_mm + Eigen::Vector2d(eps, 0)) -
                testing::ApplyH(s.image_from_plane, m.centre_mm)) /
               eps;
    j.col(1) = (testing::ApplyH(s.image_from_plane, m.centre_mm + Eigen::Vector2d(0, eps)) -
                testing::ApplyH(s.image_from_plane, m.centre_mm)) /
               eps;
    const double smallest = Eigen::JacobiSVD<Eigen::Matrix2d>(j).singularValues()(1);
    if (smallest * 0.18 * s.coded_radius_mm < 5.0) continue;
    bool inside = true;
    for (int k = 0; k < 16; ++k) {
      const double t = 2 * M_PI * k / 16;
      const Eigen::Vector2d p = testing::ApplyH(
          s.image_from_plane, m.centre_mm + r * Eigen::Vector2d(std::cos(t), std::sin(t)));
      inside = inside && p.x() > 3 && p.y() > 3 && p.x() < s.width - 4 && p.y() < s.height - 4;
    }
    n += inside;
  }
  return n;
}

Score Evaluate(const PlaneScene& s, const ImageDetections& d) {
  Score score;
  std::map<uint16_t, const testing::DrawnMarker*> truth;
  for (const auto& m : s.markers) truth[m.code] = &m;
  for (const auto& m : d.markers) {
    const auto it = truth.find(*m.code);
    const Eigen::Vector2d p = TruePixel(s, *it->second);
    if ((m.pixel - p).norm() > 2.0) {
      ++score.wrong;
      continue;
    }
    ++score.found;
    if (m.kind == MarkerKind::kCommon) {
      score.sum_sq_common += (m.pixel - p).squaredNorm();
      ++score.n_common;
    } else {
      score.sum_sq_coded += (m.pixel - p).squaredNorm();
      ++score.n_coded;
    }
  }
  score.unlabelled = static_cast<int>(d.unlabelled.size());
  score.rejected = static_cast<int>(d.rejected.size());
  return score;
}

TEST(DetectMarkers, ReadsEveryInternalCodeFrontoParallel) {
  PlaneScene s;
  s.width = s.height = 1040;
  s.pitch_mm = 40;
  s.coded_radius_mm = 10;
  std::vector<std::array<int, 3>> coded;
  for (int i = 0; i < 64; ++i) coded.push_back({i % 8, i / 8, i});
  const Field field = GridField(&s, 8, 8, coded);
  s.image_from_plane << 3.0, 0, 100, 0, 3.0, 100, 0, 0, 1;  // R = 30 px
  const cv::Mat img = Render(s);
  const auto d = DetectMarkers(img, field);
  ASSERT_TRUE(d.ok()) << d.error();
  const Score score = Evaluate(s, *d);
  EXPECT_EQ(score.found, 64);
  EXPECT_EQ(score.wrong, 0);
  EXPECT_EQ(score.rejected, 0);
  EXPECT_LT(score.RmsCoded(), 0.1);
}

TEST(DetectMarkers, LabelsTiltedGridOfCommonAndCodedMarkers) {
  for (const double tilt : {0.0, 30.0, 50.0, 60.0}) {
    PlaneScene s;
    s.width = 1280;
    s.height = 960;
    s.coded_radius_mm = 12;
    s.common_side_mm = 24;
    s.pitch_mm = 48;
    const Field field = GridField(&s, 8, 6, {{2, 2, 5}, {6, 4, 42}, {4, 5, 17}});
    s.image_from_plane = LookAtPlane(1400, s.width, s.height, {168, 120}, 600, 8.0, tilt, 12.0);
    s.seed = static_cast<unsigned>(tilt) + 3;
    const cv::Mat img = Render(s);
    const auto d = DetectMarkers(img, field);
    ASSERT_TRUE(d.ok()) << d.error();
    const Score score = Evaluate(s, *d);
    SCOPED_TRACE("tilt " + std::to_string(tilt));
    EXPECT_EQ(score.wrong, 0);
    EXPECT_GE(score.found, CountVisible(s));
    EXPECT_EQ(score.unlabelled, 0);
    EXPECT_EQ(score.rejected, 0);
    EXPECT_LT(score.RmsCommon(), 0.05);
    EXPECT_LT(score.RmsCoded(), 0.1);
    std::cout << "tilt " << tilt << ": found " << score.found << " of " << CountVisible(s)
              << " unlabelled " << score.unlabelled << " rejected " << score.rejected
              << " rms common " << score.RmsCommon() << " coded " << score.RmsCoded() << "\n";
  }
}

}  // namespace
}  // namespace rigcal

namespace rigcal {
namespace {

Field SmallField(testing::PlaneScene* s) { return testing::GridField(s, 4, 3, {{1, 1, 9}}); }

TEST(DetectMarkers, BadInputGivesErrorOrEmptyResult) {
  testing::PlaneScene s;
  const Field field = SmallField(&s);
  EXPECT_FALSE(DetectMarkers(cv::Mat(), field).ok());
  const auto tiny = DetectMarkers(cv::Mat(5, 7, CV_8U, cv::Scalar(128)), field);
  ASSERT_TRUE(tiny.ok());
  EXPECT_TRUE(tiny->markers.empty() && tiny->unlabelled.empty());
  const auto deep = DetectMarkers(cv::Mat(480, 640, CV_16U, cv::Scalar(1000)), field);
  ASSERT_FALSE(deep.ok());
  EXPECT_NE(deep.error().find("16-bit"), std::string::npos) << deep.error();
  EXPECT_FALSE(DetectMarkers(cv::Mat(480, 640, CV_32F, cv::Scalar(0.5)), field).ok());
  // Noise, a flat image, a saturated one: no markers, no crash.
  cv::Mat noise(480, 640, CV_8U);
  cv::randu(noise, 0, 255);
  for (const cv::Mat& img : {noise, cv::Mat(480, 640, CV_8U, cv::Scalar(0)),
                             cv::Mat(480, 640, CV_8U, cv::Scalar(255))}) {
    const auto d = DetectMarkers(img, field);
    ASSERT_TRUE(d.ok());
    EXPECT_TRUE(d->markers.empty());
  }
  DecodeOptions bad;
  bad.downscale = 3;
  EXPECT_FALSE(DetectMarkers(noise, field, bad).ok());
}

TEST(DetectMarkers, DropsMarkersCutByTheBorder) {
  testing::PlaneScene s;
  s.width = 400;
  s.height = 400;
  const Field field = SmallField(&s);
  // Pitch 40 mm at 3 px/mm; the first column half outside the image.
  s.image_from_plane << 3.0, 0, -10, 0, 3.0, 60, 0, 0, 1;
  const auto d = DetectMarkers(testing::Render(s), field);
  ASSERT_TRUE(d.ok());
  for (const auto& m : d->markers) EXPECT_GT(m.pixel.x(), 40) << FormatExternalCode(*m.code);
  for (const auto& m : d->unlabelled) EXPECT_GT(m.pixel.x(), 40);
  EXPECT_EQ(d->markers.size(), 9u);
}

TEST(DetectMarkers, IgnoresClutterAndRejectsAForeignCodedMarker) {
  testing::PlaneScene s;
  s.width = 640;
  s.height = 480;
  Field field = SmallField(&s);
  s.image_from_plane << 3.0, 0, 100, 0, 3.0, 100, 0, 0, 1;
  // Clutter: a filled square, a ring, bars like text.
  std::vector<std::vector<Eigen::Vector2d>> clutter = {
      {{-25, -25}, {-15, -25}, {-15, -15}, {-25, -15}},
      {{-25, 108}, {5, 108}, {5, 110}, {-25, 110}},
      {{-25, 112}, {-23, 112}, {-23, 125}, {-25, 125}}};
  // A coded marker whose internal code (33) the field does not have.
  testing::DrawnMarker foreign;
  foreign.kind = MarkerKind::kCoded;
  foreign.internal = 33;
  foreign.centre_mm = {60, 100};
  s.markers.push_back(foreign);
  const auto d = DetectMarkers(testing::Render(s, clutter), field);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->markers.size(), 12u);
  ASSERT_EQ(d->rejected.size(), 1u);
  EXPECT_EQ(d->rejected[0].internal, 33);
  EXPECT_NE(d->rejected[0].why.find("not in the field"), std::string::npos);
}

TEST(DetectMarkers, RejectsACodedMarkerThatDisagrees) {
  // Two coded markers; the field maps the drawn code 9 to (1, 1) and 20 to
  // (3, 2), but 20 is drawn at (2, 2): its grid contradicts the others.
  testing::PlaneScene s;
  s.width = 800;
  s.height = 600;
  Field field = testing::GridField(&s, 6, 4, {{1, 1, 9}, {4, 2, 20}, {4, 0, 7}});
  s.image_from_plane << 3.0, 0, 60, 0, 3.0, 80, 0, 0, 1;
  for (auto& m : s.markers) {
    if (m.internal == 20) m.centre_mm = {2 * 40.0, 2 * 40.0 + 200};  // moved out of the way
    if (m.code == MakeExternalCode(2, 2)) {
      m.kind = MarkerKind::kCoded;  // printed coded 20 where the field has a common
      m.internal = 20;
    }
  }
  const auto d = DetectMarkers(testing::Render(s), field);
  ASSERT_TRUE(d.ok());
  ASSERT_EQ(d->rejected.size(), 1u);
  EXPECT_EQ(d->rejected[0].internal, 20);
  for (const auto& m : d->markers) {
    const auto truth = std::find_if(s.markers.begin(), s.markers.end(),
                                    [&](const auto& t) { return t.code == *m.code; });
    ASSERT_NE(truth, s.markers.end());
    EXPECT_LT((m.pixel - testing::TruePixel(s, *truth)).norm(), 0.5) << FormatExternalCode(*m.code);
  }
}

TEST(DetectMarkers, TwoStepBaselineLabelsAFrontoParallelGrid) {
  testing::PlaneScene s;
  s.width = 640;
  s.height = 480;
  const Field field = SmallField(&s);
  s.image_from_plane << 3.0, 0, 100, 0, 3.0, 100, 0, 0, 1;
  DecodeOptions options;
  options.label_mode = LabelMode::kTwoStep;
  const auto d = DetectMarkers(testing::Render(s), field, options);
  ASSERT_TRUE(d.ok());
  EXPECT_EQ(d->markers.size(), 12u);
  for (const auto& m : d->markers) {
    const int col = ExternalCodeColumn(*m.code), row = ExternalCodeRow(*m.code);
    EXPECT_NEAR(m.pixel.x(), 100 + 120 * col, 0.3);
    EXPECT_NEAR(m.pixel.y(), 100 + 120 * row, 0.3);
  }
}

TEST(Detections, JsonRoundTrips) {
  Detections d;
  ImageDetections image;
  image.image = "s1/e0007/cam3.png";
  image.width = 1920;
  image.height = 1080;
  MarkerDetection a;
  a.code = 0x0A03;
  a.pixel = {812.43, 377.91};
  MarkerDetection b;
  b.kind = MarkerKind::kCoded;
  b.internal = 17;
  b.code = 0x0C05;
  b.pixel = {1020.2, 410.7};
  image.markers = {a, b};
  MarkerDetection u;
  u.pixel = {15.2, 1001.9};
  image.unlabelled = {u};
  MarkerDetection r = b;
  r.code.reset();
  r.internal = 9;
  r.why = "disagrees with 4 other coded markers";
  image.rejected = {r};
  d.images = {image};
  const std::string text = FormatDetections(d);
  EXPECT_NE(text.find("\"code\": \"0A03\""), std::string::npos) << text;
  const auto back = ParseDetections(text, "d.json");
  ASSERT_TRUE(back.ok()) << back.error();
  ASSERT_EQ(back->images.size(), 1u);
  const ImageDetections& i = back->images[0];
  EXPECT_EQ(i.image, image.image);
  ASSERT_EQ(i.markers.size(), 2u);
  EXPECT_EQ(*i.markers[1].code, 0x0C05);
  EXPECT_EQ(i.markers[1].internal, 17);
  EXPECT_DOUBLE_EQ(i.markers[0].pixel.x(), 812.43);
  ASSERT_EQ(i.rejected.size(), 1u);
  EXPECT_EQ(i.rejected[0].why, r.why);
  EXPECT_EQ(i.unlabelled.size(), 1u);

  for (const char* bad : {"", "[]", "{\"format\": \"x\"}",
                          "{\"format\": \"rigcal.detections/1\", \"images\": [{\"image\": \"a\", "
                          "\"width\": 1, \"height\": 1, \"markers\": [{\"kind\": \"coded\", "
                          "\"col\": 1, \"row\": 2, \"code\": \"0101\"}]}]}"}) {
    const auto parsed = ParseDetections(bad, "bad.json");
    EXPECT_FALSE(parsed.ok()) << bad;
    if (!parsed.ok()) {
      EXPECT_EQ(parsed.error().rfind("bad.json", 0), 0u) << parsed.error();
    }
  }
}

}  // namespace
}  // namespace rigcal
