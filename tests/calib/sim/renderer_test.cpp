// SPDX-License-Identifier: Apache-2.0
#include "calib/sim/renderer.h"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include <cmath>
#include <cstdlib>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "calib/model/rig.h"
#include "calib/sim/scene.h"
#include "calib/sim/unsurveyed.h"

namespace rigcal {
namespace {

// A quarter-size camera (480x270) with the default field of view: the pixel
// pitch grows by 4, so interior parameters in mm keep their meaning.
SceneOptions SmallImageScene(int scale = 4) {
  SceneOptions o;
  o.rig.geometry = {1920 / scale, 1080 / scale, 0.0025 * scale};
  o.network.num_batches = 1;
  o.network.min_stations = o.network.max_stations = 2;
  o.seed = 21;
  return o;
}

RenderOptions IdealRender() {
  RenderOptions r;
  r.illumination_gradient = 0.0;
  r.vignetting = 0.0;
  r.blur_sigma_px = 0.0;
  r.noise_sigma = 0.0;
  r.supersampling = 8;
  return r;
}

struct View {
  size_t epoch, camera;
};

// The view with the most visible markers.
View BusiestView(const SyntheticScene& scene) {
  View best{0, 0};
  size_t most = 0;
  for (size_t e = 0; e < scene.observations[0].size(); ++e) {
    for (size_t c = 0; c < scene.observations[0][e].size(); ++c) {
      if (scene.observations[0][e][c].size() > most) {
        most = scene.observations[0][e][c].size();
        best = {e, c};
      }
    }
  }
  return best;
}

void MaybeDump(const cv::Mat& image, const std::string& name) {
  if (const char* dir = std::getenv("RIGCAL_TEST_DUMP_DIR")) {
    cv::imwrite(std::string(dir) + "/" + name + ".png", image);
  }
}

double Bilinear(const cv::Mat& image, const Eigen::Vector2d& p) {
  const int c = static_cast<int>(std::floor(p.x())), r = static_cast<int>(std::floor(p.y()));
  const double fc = p.x() - c, fr = p.y() - r;
  auto at = [&](int rr, int cc) { return static_cast<double>(image.at<uint8_t>(rr, cc)); };
  return (1 - fr) * ((1 - fc) * at(r, c) + fc * at(r, c + 1)) +
         fr * ((1 - fc) * at(r + 1, c) + fc * at(r + 1, c + 1));
}

class RendererTest : public ::testing::Test {
 protected:
  void SetUp() override { Make(4); }
  // `room`: the markers moved, turned and lifted off their lattice cells.
  void Make(int scale, const UnsurveyedOptions* room = nullptr) {
    auto scene = MakeSyntheticScene(SmallImageScene(scale));
    ASSERT_TRUE(scene.ok()) << scene.error();
    scene_ = std::move(scene).value();
    if (room) {
      ASSERT_TRUE(MakeUnsurveyedRoom(&scene_, *room).ok());
    }
    view_ = BusiestView(scene_);
    ASSERT_GT(Points().size(), 20u);
  }
  const SimCamera& Camera() const { return scene_.rig.cameras[view_.camera]; }
  Rigid3d WorldFromCam() const { return scene_.WorldFromCam(0, view_.epoch, view_.camera); }
  const CameraPoints& Points() const { return scene_.observations[0][view_.epoch][view_.camera]; }
  Eigen::Vector2d Project(const FieldMarker& m, double u, double v) const {
    const Eigen::Vector3d x = *m.position + u * *m.u_axis + v * m.u_axis->cross(*m.normal);
    Eigen::Vector2d px;
    EXPECT_TRUE(ProjectToPixel(Camera().interior, Camera().geometry, WorldFromCam(), x, &px));
    return px;
  }
  void CheckCodedDisks();
  void CheckCommonCrosses();
  SyntheticScene scene_;
  View view_{};
};

// Markers far off their cells, turned and standing off the wall: the
// renderer must paint each where it hangs, not where the lattice puts it.
UnsurveyedOptions FarOffTheLattice() {
  UnsurveyedOptions o;
  o.sigma_in_mm = 8.0;
  o.sigma_across_mm = 4.0;
  o.sigma_turn_deg = 6.0;
  o.seed = 5;
  return o;
}

// The area centroid of a coded marker's disk (its dots filled in), with the
// anti-aliased rim weighted by coverage, against the centroid of the
// disk's exact projected outline.
TEST_F(RendererTest, CodedDiskCentroidMatchesItsProjectedOutline) { CheckCodedDisks(); }

TEST_F(RendererTest, MarkersOffTheirLatticeCellsArePaintedWhereTheyHang) {
  const UnsurveyedOptions room = FarOffTheLattice();
  Make(4, &room);
  CheckCodedDisks();
  Make(1, &room);
  CheckCommonCrosses();  // the bars along the turned u axes
}

TEST_F(RendererTest, MarkersOnTurnedSheetsArePaintedWhereTheyHang) {
  UnsurveyedOptions room = FarOffTheLattice();
  room.placement = Placement::kPrintedSheets;
  room.sigma_turn_deg = 2.0;  // moves the corner markers of a sheet by ~6 mm
  Make(4, &room);
  CheckCodedDisks();
}

void RendererTest::CheckCodedDisks() {
  const RenderOptions options = IdealRender();
  const auto image = RenderImage(scene_.field, Camera(), WorldFromCam(), options, 1);
  ASSERT_TRUE(image.ok()) << image.error();
  MaybeDump(*image, "coded_centroid");
  const double paper = options.gain * options.paper, ink = options.gain * options.ink;
  const double radius = scene_.field.options.coded_radius_mm;
  int checked = 0;
  for (const TrueImagePoint& p : Points()) {
    if (p.kind != MarkerKind::kCoded) continue;
    const FieldMarker& m = scene_.field.truth.markers[static_cast<size_t>(p.marker)];
    // Projected outline polygon and its area centroid (shoelace).
    std::vector<Eigen::Vector2d> outline;
    for (int k = 0; k < 720; ++k) {
      const double a = 2.0 * std::numbers::pi * k / 720;
      outline.push_back(Project(m, radius * std::cos(a), radius * std::sin(a)));
    }
    double area = 0.0;
    Eigen::Vector2d moment = Eigen::Vector2d::Zero();
    for (size_t k = 0; k < outline.size(); ++k) {
      const Eigen::Vector2d& a = outline[k];
      const Eigen::Vector2d& b = outline[(k + 1) % outline.size()];
      const double cross = a.x() * b.y() - b.x() * a.y();
      area += 0.5 * cross;
      moment += cross * (a + b) / 6.0;
    }
    const Eigen::Vector2d expected = moment / area;
    if (area < 120.0) continue;  // too small to measure simply
    // Window: the outline's box plus 3 px; the sheet around is paper.
    Eigen::Vector2d lo = outline[0], hi = outline[0];
    for (const auto& q : outline) {
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
    const cv::Rect box(static_cast<int>(lo.x()) - 3, static_cast<int>(lo.y()) - 3,
                       static_cast<int>(hi.x() - lo.x()) + 7,
                       static_cast<int>(hi.y() - lo.y()) + 7);
    if ((box & cv::Rect(0, 0, image->cols, image->rows)) != box) continue;
    const cv::Mat window = (*image)(box).clone();
    // Outside = the bright region connected to the window border.
    cv::Mat bright = window > 0.5 * (paper + ink);
    cv::Mat outside = cv::Mat::zeros(window.rows + 2, window.cols + 2, CV_8U);
    cv::floodFill(bright, outside, cv::Point(0, 0), 255, nullptr, 0, 0,
                  4 | cv::FLOODFILL_MASK_ONLY | (255 << 8));
    double sum = 0.0;
    Eigen::Vector2d weighted = Eigen::Vector2d::Zero();
    for (int r = 0; r < window.rows; ++r) {
      for (int c = 0; c < window.cols; ++c) {
        bool near_outside = false;
        for (int dr = -1; dr <= 1; ++dr) {
          for (int dc = -1; dc <= 1; ++dc)
            near_outside |= outside.at<uint8_t>(r + 1 + dr, c + 1 + dc) != 0;
        }
        const double coverage =
            near_outside ? std::clamp((paper - window.at<uint8_t>(r, c)) / (paper - ink), 0.0, 1.0)
                         : 1.0;
        sum += coverage;
        weighted += coverage * Eigen::Vector2d(box.x + c, box.y + r);
      }
    }
    const Eigen::Vector2d measured = weighted / sum;
    // Coverage from 8-bit grey levels on disks of 100-200 px: good to a
    // few hundredths of a pixel and a few per cent of the area (over seeds).
    EXPECT_NEAR((measured - expected).norm(), 0.0, 0.08)
        << FormatExternalCode(p.code) << " area " << area;
    EXPECT_NEAR(sum, area, 0.04 * area);
    // The projected centre itself differs by the perspective bias only.
    EXPECT_LT((measured - p.pixel).norm(), 0.5);
    ++checked;
  }
  EXPECT_GE(checked, 5);
}

// The cross of a common marker, measured simply: each bar's centre line
// from darkness centroids across it, the two lines intersected.
TEST_F(RendererTest, CommonCrossMatchesTheProjectedSurveyPoint) {
  Make(1);  // full size: the bars must be a few pixels wide to be measured
  CheckCommonCrosses();
}

void RendererTest::CheckCommonCrosses() {
  RenderOptions options = IdealRender();
  options.blur_sigma_px = 0.5;
  options.supersampling = 4;  // with the blur, enough at this size; keeps asan runs short
  const auto image = RenderImage(scene_.field, Camera(), WorldFromCam(), options, 1);
  ASSERT_TRUE(image.ok());
  const double paper = options.gain * options.paper;
  const double side = scene_.field.options.common_side_mm;
  int checked = 0;
  double worst = 0.0, sum2 = 0.0;
  for (const TrueImagePoint& p : Points()) {
    if (p.kind != MarkerKind::kCommon) continue;
    const FieldMarker& m = scene_.field.truth.markers[static_cast<size_t>(p.marker)];
    if ((Project(m, 0.1 * side, 0) - p.pixel).norm() < 4.0) continue;  // too small to measure
    // Lines as (point, direction) from points on each bar's centre line.
    std::array<std::pair<Eigen::Vector2d, Eigen::Vector2d>, 2> lines;
    for (int bar = 0; bar < 2; ++bar) {
      std::vector<Eigen::Vector2d> centres;
      for (const double s : {-0.17, -0.13, -0.09, 0.09, 0.13, 0.17}) {
        auto at = [&](double along, double across) {
          return bar == 0 ? Project(m, along * side, across * side)
                          : Project(m, across * side, along * side);
        };
        const Eigen::Vector2d a = at(s, -0.1), b = at(s, 0.1);
        double sum = 0.0, moment = 0.0;
        constexpr int kSteps = 200;
        for (int k = 0; k <= kSteps; ++k) {
          const double t = static_cast<double>(k) / kSteps;
          const double darkness = std::max(paper - Bilinear(*image, a + t * (b - a)), 0.0);
          sum += darkness;
          moment += darkness * t;
        }
        centres.push_back(a + (moment / sum) * (b - a));
      }
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (const auto& c : centres) mean += c / centres.size();
      Eigen::Matrix2d scatter = Eigen::Matrix2d::Zero();
      for (const auto& c : centres) scatter += (c - mean) * (c - mean).transpose();
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(scatter);
      lines[static_cast<size_t>(bar)] = {mean, eig.eigenvectors().col(1)};
    }
    // Intersect p0 + s d0 = p1 + t d1.
    Eigen::Matrix2d a;
    a << lines[0].second, -lines[1].second;
    const Eigen::Vector2d st = a.colPivHouseholderQr().solve(lines[1].first - lines[0].first);
    const Eigen::Vector2d cross = lines[0].first + st[0] * lines[0].second;
    const double error = (cross - p.pixel).norm();
    worst = std::max(worst, error);
    sum2 += error * error;
    // The simple measurement (bilinear samples of 8-bit pixels across
    // bars 2-3 px wide) is good to about a tenth of a pixel.
    EXPECT_LT(error, 0.15) << FormatExternalCode(p.code);
    ++checked;
  }
  ASSERT_GE(checked, 10);
  EXPECT_LT(std::sqrt(sum2 / checked), 0.04);
  RecordProperty("worst_cross_error_px", std::to_string(worst));
}

// Ink appears only where a marker in front of the camera projects, and
// every visible marker shows ink and paper.
TEST_F(RendererTest, InkOnlyWhereMarkersProjectAndEveryVisibleMarkerShows) {
  RenderOptions options;  // with gradient, vignetting, blur and noise
  for (size_t c = 0; c < scene_.rig.cameras.size(); ++c) {
    const SimCamera& cam = scene_.rig.cameras[c];
    const Rigid3d world_from_cam = scene_.WorldFromCam(0, view_.epoch, c);
    const auto image = RenderImage(scene_.field, cam, world_from_cam, options, 7);
    ASSERT_TRUE(image.ok());
    MaybeDump(*image, "coverage_cam" + std::to_string(c));
    cv::Mat allowed = cv::Mat::zeros(image->size(), CV_8U);
    const double extent = 0.5 * scene_.field.options.sheet_side_mm * std::sqrt(2.0);
    for (const FieldMarker& m : scene_.field.truth.markers) {
      if (m.normal->dot(world_from_cam.translation - *m.position) <= 0.0) continue;
      Eigen::Vector2d centre;
      if (!ProjectToPixel(cam.interior, cam.geometry, world_from_cam, *m.position, &centre))
        continue;
      const double distance = (world_from_cam.translation - *m.position).norm();
      const double radius_px =
          extent / distance * cam.interior[kF] / cam.geometry.pixel_size_mm * 1.3 + 3.0;
      cv::circle(allowed, cv::Point(static_cast<int>(centre.x()), static_cast<int>(centre.y())),
                 static_cast<int>(radius_px), 255, cv::FILLED);
    }
    // Ink is at most 0.05 * 240 * 1.125 + noise ~ 20 grey levels; the darkest
    // background 0.2 * 240 * 0.7 * 0.875 ~ 29.
    cv::Mat ink = *image < 22;
    cv::Mat stray = ink & ~allowed;
    EXPECT_EQ(cv::countNonZero(stray), 0) << "camera " << c;
    for (const TrueImagePoint& p : scene_.observations[0][view_.epoch][c]) {
      // The outline is at least min_radius_px = 4 from the centre.
      const cv::Rect box(static_cast<int>(p.pixel.x()) - 6, static_cast<int>(p.pixel.y()) - 6, 13,
                         13);
      double lo, hi;
      cv::minMaxLoc((*image)(box & cv::Rect(0, 0, image->cols, image->rows)), &lo, &hi);
      EXPECT_LT(lo, 22) << "camera " << c << " marker " << FormatExternalCode(p.code);
    }
  }
}

TEST_F(RendererTest, IsDeterministicFromTheSeed) {
  const RenderOptions options;
  const auto a = RenderImage(scene_.field, Camera(), WorldFromCam(), options, 5);
  const auto b = RenderImage(scene_.field, Camera(), WorldFromCam(), options, 5);
  const auto c = RenderImage(scene_.field, Camera(), WorldFromCam(), options, 6);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(cv::countNonZero(*a != *b), 0);
  EXPECT_GT(cv::countNonZero(*a != *c), a->total() / 4);  // the noise differs
  const auto png = EncodeImage(*a, ImageFormat::kPng);
  ASSERT_TRUE(png.ok());
  const cv::Mat decoded = cv::imdecode(*png, cv::IMREAD_GRAYSCALE);
  EXPECT_EQ(cv::countNonZero(decoded != *a), 0);
}

TEST_F(RendererTest, NoiseAndShadingHaveTheirConfiguredSize) {
  RenderOptions flat = IdealRender();
  flat.supersampling = 2;  // levels, not edges, are measured here
  RenderOptions noisy = flat;
  noisy.noise_sigma = 3.0;
  const auto a = RenderImage(scene_.field, Camera(), WorldFromCam(), flat, 1);
  const auto b = RenderImage(scene_.field, Camera(), WorldFromCam(), noisy, 1);
  ASSERT_TRUE(a.ok() && b.ok());
  cv::Mat diff;
  cv::subtract(*b, *a, diff, cv::noArray(), CV_32F);
  cv::Scalar mean, stddev;
  cv::meanStdDev(diff, mean, stddev);
  EXPECT_NEAR(stddev[0], 3.0, 0.2);
  EXPECT_NEAR(mean[0], 0.0, 0.2);

  RenderOptions vignetted = flat;
  vignetted.vignetting = 0.4;
  const auto v = RenderImage(scene_.field, Camera(), WorldFromCam(), vignetted, 1);
  ASSERT_TRUE(v.ok());
  // The corner pixels fall by 40 %, the centre keeps its level.
  const int w = v->cols, h = v->rows;
  EXPECT_NEAR(v->at<uint8_t>(0, 0), 0.6 * a->at<uint8_t>(0, 0), 1.5);
  EXPECT_NEAR(v->at<uint8_t>(h / 2, w / 2), a->at<uint8_t>(h / 2, w / 2), 1.0);
}

TEST(RenderOptions, AreValidated) {
  RenderOptions o;
  o.supersampling = 0;
  EXPECT_FALSE(o.Validate().ok());
  o = RenderOptions{};
  o.paper = 1.5;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace rigcal
