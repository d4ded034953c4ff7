// SPDX-License-Identifier: Apache-2.0
#include "calib/model/lens_models.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <random>
#include <vector>

#include "tests/calib/model/test_cameras.h"

namespace rigcal {
namespace {

using rigcal::testing::StronglyDistortedWebcam;
using rigcal::testing::WebcamGeometry;

constexpr double kDeg = M_PI / 180.0;

// Cameras of every model with the parameters of real lenses of their kind.
CameraInterior Camera(LensModelId id) {
  CameraInterior c;
  c.model = id;
  const auto set = [&](std::initializer_list<double> values) {
    int k = 0;
    for (const double v : values) c[k++] = v;
  };
  switch (id) {
    case LensModelId::kFraser:
      return StronglyDistortedWebcam();
    case LensModelId::kFraserK3:
      c = StronglyDistortedWebcam();
      c.model = id;
      c[kK3] = -2.0e-5;
      return c;
    case LensModelId::kOpenCv:  // a 90 deg webcam
      set({960.3, 958.1, 963.2, 541.7, -0.28, 0.09, 4e-4, -3e-4, 0.001});
      return c;
    case LensModelId::kOpenCvRational:  // a 120 deg lens (OpenCV's rational model)
      set({610.2, 611.0, 958.4, 538.9, 0.1, 0.002, 2e-4, -1e-4, 0.0, 0.4, 0.003, 0.0});
      return c;
    case LensModelId::kKannalaBrandt:  // a 190 deg fisheye
      set({520.1, 519.7, 961.0, 540.5, 0.021, -0.006, 0.0012, -0.0002});
      return c;
    case LensModelId::kDoubleSphere:  // the double-sphere paper's BF2M2020S23 lens
      set({313.2, 313.3, 959.6, 539.8, -0.18, 0.59});
      return c;
  }
  return c;
}

std::vector<LensModelId> AllModels() {
  std::vector<LensModelId> ids;
  ForEachLensModel([&]<typename M>(LensTag<M>) { ids.push_back(M::kId); });
  return ids;
}

TEST(LensModelTable, NamesParseBackAndCountsAgree) {
  for (const LensModelId id : AllModels()) {
    const auto parsed = ParseLensModel(LensModelName(id));
    ASSERT_TRUE(parsed.has_value()) << LensModelName(id);
    EXPECT_EQ(*parsed, id);
    EXPECT_EQ(static_cast<int>(InteriorParamNames(id).size()), NumInteriorParams(id));
  }
  EXPECT_FALSE(ParseLensModel("pinhole").has_value());
  EXPECT_EQ(LensModelNames(),
            "fraser, fraser-k3, opencv, opencv-rational, kannala-brandt, "
            "double-sphere");
  EXPECT_EQ(InteriorParamIndex(LensModelId::kKannalaBrandt, "k4"), 7);
  EXPECT_EQ(InteriorParamIndex(LensModelId::kKannalaBrandt, "p1"), -1);
}

// fraser behind the table is camera_model.h's model, to the bit.
TEST(LensModelTable, FraserIsTheCameraModel) {
  const ImageGeometry g = WebcamGeometry();
  const CameraInterior c = StronglyDistortedWebcam();
  for (const Eigen::Vector3d& p :
       {Eigen::Vector3d(100, -200, -2000), Eigen::Vector3d(900, 500, -1500),
        Eigen::Vector3d(-3, 2, -4000)}) {
    Eigen::Vector2d pixel;
    ASSERT_TRUE(ProjectCameraPoint(c, g, p, &pixel));
    double x, y, col, row;
    ASSERT_TRUE(MeasuredFromCamera(c.data(), p, &x, &y));
    PixelFromImagePlane(g, x, y, &col, &row);
    EXPECT_EQ(pixel.x(), col);
    EXPECT_EQ(pixel.y(), row);
    Eigen::Vector3d ray;
    ASSERT_TRUE(UnprojectPixel(c, g, pixel, &ray));
    EXPECT_LT((ray - RayFromMeasured(c.data(), x, y)).norm(), 1e-15);
  }
}

// Every pixel of the image back to itself through its ray, to 1e-9 px.
TEST(LensModels, RoundTripOverTheWholeImage) {
  const ImageGeometry g = WebcamGeometry();
  for (const LensModelId id : AllModels()) {
    const CameraInterior c = Camera(id);
    double worst = 0.0;
    int tested = 0;
    for (double col = 0.0; col <= g.width - 1; col += 47.9) {
      for (double row = 0.0; row <= g.height - 1; row += 31.7) {
        const Eigen::Vector2d pixel(col, row);
        Eigen::Vector3d ray;
        if (!UnprojectPixel(c, g, pixel, &ray)) {
          // Only a circular fisheye has pixels outside its image circle.
          EXPECT_TRUE(id == LensModelId::kDoubleSphere || id == LensModelId::kKannalaBrandt)
              << LensModelName(id) << " at " << col << ", " << row;
          continue;
        }
        EXPECT_NEAR(ray.norm(), 1.0, 1e-12);
        Eigen::Vector2d back;
        ASSERT_TRUE(ProjectCameraPoint(c, g, 3000.0 * ray, &back))
            << LensModelName(id) << " at " << col << ", " << row;
        worst = std::max(worst, (back - pixel).norm());
        ++tested;
      }
    }
    EXPECT_LT(worst, 1e-9) << LensModelName(id);
    EXPECT_GT(tested, 800) << LensModelName(id);
  }
}

// The OpenCV frame: x right, y down, z forward; rigcal's image space y up, z
// towards the viewer.
std::vector<cv::Point3d> OpenCvPoints(const std::vector<Eigen::Vector3d>& rigcal_points) {
  std::vector<cv::Point3d> out;
  for (const auto& p : rigcal_points) out.emplace_back(p.x(), -p.y(), -p.z());
  return out;
}

// Points of rigcal's image space within `max_angle` of the axis, 1-5 m away.
std::vector<Eigen::Vector3d> PointsWithin(double max_angle, int count) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < count; ++i) {
    const double theta = max_angle * std::sqrt(u(rng));
    const double azimuth = 2.0 * M_PI * u(rng);
    const double distance = 1000.0 + 4000.0 * u(rng);
    points.emplace_back(distance * std::sin(theta) * std::cos(azimuth),
                        distance * std::sin(theta) * std::sin(azimuth),
                        -distance * std::cos(theta));
  }
  return points;
}

TEST(LensModels, OpenCvModelsAreProjectPoints) {
  const ImageGeometry g = WebcamGeometry();
  for (const LensModelId id : {LensModelId::kOpenCv, LensModelId::kOpenCvRational}) {
    const CameraInterior c = Camera(id);
    const auto points = PointsWithin((id == LensModelId::kOpenCv ? 45.0 : 58.0) * kDeg, 500);
    const cv::Matx33d k(c[0], 0, c[2], 0, c[1], c[3], 0, 0, 1);
    std::vector<double> dist = {c[4], c[5], c[6], c[7], c[8]};
    if (id == LensModelId::kOpenCvRational) dist.insert(dist.end(), {c[9], c[10], c[11]});
    std::vector<cv::Point2d> expected;
    cv::projectPoints(OpenCvPoints(points), cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, dist,
                      expected);
    for (size_t i = 0; i < points.size(); ++i) {
      Eigen::Vector2d pixel;
      ASSERT_TRUE(ProjectCameraPoint(c, g, points[i], &pixel)) << LensModelName(id) << " " << i;
      EXPECT_NEAR(pixel.x(), expected[i].x, 1e-9) << LensModelName(id);
      EXPECT_NEAR(pixel.y(), expected[i].y, 1e-9) << LensModelName(id);
    }
  }
}

TEST(LensModels, KannalaBrandtIsOpenCvFisheye) {
  const ImageGeometry g = WebcamGeometry();
  const CameraInterior c = Camera(LensModelId::kKannalaBrandt);
  // OpenCV's fisheye takes rays within 90 deg of the axis (z > 0).
  const auto points = PointsWithin(89.0 * kDeg, 500);
  const cv::Matx33d k(c[0], 0, c[2], 0, c[1], c[3], 0, 0, 1);
  const cv::Vec4d dist(c[4], c[5], c[6], c[7]);
  std::vector<cv::Point2d> expected;
  cv::fisheye::projectPoints(OpenCvPoints(points), expected, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0),
                             k, dist);
  for (size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector2d pixel;
    ASSERT_TRUE(ProjectCameraPoint(c, g, points[i], &pixel)) << i;
    EXPECT_NEAR(pixel.x(), expected[i].x, 1e-9);
    EXPECT_NEAR(pixel.y(), expected[i].y, 1e-9);
  }
}

// The double sphere by the paper's equations (40)-(45), written out here
// once more, on a hand-picked point.
TEST(LensModels, DoubleSphereIsThePapersClosedForm) {
  const ImageGeometry g = WebcamGeometry();
  const CameraInterior c = Camera(LensModelId::kDoubleSphere);
  const double fx = c[0], fy = c[1], cx = c[2], cy = c[3], xi = c[4], alpha = c[5];
  const double x = 700.0, y = -400.0, z = 300.0;  // OpenCV frame, 72 deg off the axis
  const double d1 = std::sqrt(x * x + y * y + z * z);
  const double d2 = std::sqrt(x * x + y * y + (xi * d1 + z) * (xi * d1 + z));
  const double m = alpha * d2 + (1 - alpha) * (xi * d1 + z);
  Eigen::Vector2d pixel;
  ASSERT_TRUE(ProjectCameraPoint(c, g, Eigen::Vector3d(x, -y, -z), &pixel));
  EXPECT_NEAR(pixel.x(), fx * x / m + cx, 1e-9);
  EXPECT_NEAR(pixel.y(), fy * y / m + cy, 1e-9);
  Eigen::Vector3d ray;
  ASSERT_TRUE(UnprojectPixel(c, g, pixel, &ray));
  EXPECT_NEAR((ray - Eigen::Vector3d(x, -y, -z).normalized()).norm(), 0.0, 1e-12);
}

// Fields of view past 180 deg: rays behind the image plane still project.
TEST(LensModels, FisheyesSeeBehindThePlane) {
  const ImageGeometry g = WebcamGeometry();
  for (const LensModelId id : {LensModelId::kKannalaBrandt, LensModelId::kDoubleSphere}) {
    const CameraInterior c = Camera(id);
    const double theta = 95.0 * kDeg;
    const Eigen::Vector3d behind(std::sin(theta), 0.0, -std::cos(theta));  // z > 0 in rigcal
    Eigen::Vector2d pixel;
    ASSERT_TRUE(ProjectCameraPoint(c, g, 2000.0 * behind, &pixel)) << LensModelName(id);
    Eigen::Vector3d ray;
    ASSERT_TRUE(UnprojectPixel(c, g, pixel, &ray));
    EXPECT_NEAR((ray - behind).norm(), 0.0, 1e-10) << LensModelName(id);
  }
}

TEST(LensModels, OutsideTheDomainIsAFailureNotAPixel) {
  const ImageGeometry g = WebcamGeometry();
  Eigen::Vector2d pixel;
  // Pinhole models: a point behind the camera.
  for (const LensModelId id :
       {LensModelId::kFraser, LensModelId::kOpenCv, LensModelId::kOpenCvRational}) {
    EXPECT_FALSE(ProjectCameraPoint(Camera(id), g, Eigen::Vector3d(10, 20, 500), &pixel))
        << LensModelName(id);
  }
  // OpenCV's polynomial beyond the radius where r g(r) turns back.
  CameraInterior folding = Camera(LensModelId::kOpenCv);
  folding[4] = -0.5;
  folding[5] = 0.0;
  folding[8] = 0.0;  // r (1 - 0.5 r²) turns at r = 0.816
  EXPECT_TRUE(ProjectCameraPoint(folding, g, Eigen::Vector3d(0.8, 0, -1), &pixel));
  EXPECT_FALSE(ProjectCameraPoint(folding, g, Eigen::Vector3d(0.9, 0, -1), &pixel));
  // Kannala-Brandt straight behind the lens, and past the fold of θd.
  CameraInterior kb = Camera(LensModelId::kKannalaBrandt);
  EXPECT_FALSE(ProjectCameraPoint(kb, g, Eigen::Vector3d(0, 0, 1000), &pixel));
  kb[4] = -0.2;
  kb[5] = kb[6] = kb[7] = 0.0;  // θ (1 - 0.2 θ²) turns at θ = 1.29 rad
  EXPECT_FALSE(
      ProjectCameraPoint(kb, g, Eigen::Vector3d(std::sin(1.4), 0, -std::cos(1.4)), &pixel));
  // The double sphere outside Z > -w2 d1, and a pixel outside its image circle.
  const CameraInterior ds = Camera(LensModelId::kDoubleSphere);
  EXPECT_FALSE(ProjectCameraPoint(ds, g, Eigen::Vector3d(0.1, 0, 1), &pixel));
  Eigen::Vector3d ray;
  EXPECT_FALSE(UnprojectPixel(ds, g, Eigen::Vector2d(-5000, 540), &ray));
}

// The derivatives the adjustment uses: Jets against central differences.
TEST(LensModels, JetDerivativesAreTheProjections) {
  for (const LensModelId id : AllModels()) {
    VisitLensModel(id, [&]<typename M>(LensTag<M>) {
      const CameraInterior c = Camera(id);
      constexpr int n = M::kNumParams;
      using J = ceres::Jet<double, n + 3>;
      J q[n];
      for (int k = 0; k < n; ++k) q[k] = J(c[k], k);
      const Eigen::Vector3d p(400.0, -300.0, -1800.0);
      Eigen::Matrix<J, 3, 1> pj;
      for (int i = 0; i < 3; ++i) pj(i) = J(p(i), n + i);
      J u, v;
      ASSERT_TRUE(M::Project(q, pj, &u, &v)) << M::kName;
      for (int k = 0; k < n + 3; ++k) {
        double plus[n], minus[n];
        for (int j = 0; j < n; ++j) plus[j] = minus[j] = c[j];
        Eigen::Vector3d pp = p, pm = p;
        const double h = k < n ? 1e-6 * std::max(1.0, std::abs(c[k])) : 1e-3;
        if (k < n) {
          plus[k] += h;
          minus[k] -= h;
        } else {
          pp(k - n) += h;
          pm(k - n) -= h;
        }
        double u1, v1, u2, v2;
        ASSERT_TRUE(M::Project(plus, pp, &u1, &v1));
        ASSERT_TRUE(M::Project(minus, pm, &u2, &v2));
        const double scale = std::max(1.0, std::abs(u.v[k]));
        EXPECT_NEAR(u.v[k], (u1 - u2) / (2 * h), 1e-5 * scale) << M::kName << " d/d" << k;
        EXPECT_NEAR(v.v[k], (v1 - v2) / (2 * h), 1e-5 * std::max(1.0, std::abs(v.v[k])))
            << M::kName << " d/d" << k;
      }
    });
  }
}

// A pinhole start of any model images like the ideal Fraser camera.
TEST(LensModels, PinholeStartsAgree) {
  const ImageGeometry g = WebcamGeometry();
  const PinholeInterior pinhole{4.2, 0.02, -0.01};
  const CameraInterior ideal = InteriorFromPinhole(LensModelId::kFraser, g, pinhole);
  for (const LensModelId id : AllModels()) {
    const CameraInterior c = InteriorFromPinhole(id, g, pinhole);
    EXPECT_EQ(c.model, id);
    const PinholeInterior back = PinholeOf(c, g);
    EXPECT_NEAR(back.f, pinhole.f, 1e-12);
    EXPECT_NEAR(back.x0, pinhole.x0, 1e-12);
    EXPECT_NEAR(back.y0, pinhole.y0, 1e-12);
    if (id == LensModelId::kKannalaBrandt || id == LensModelId::kDoubleSphere) continue;
    Eigen::Vector2d a, b;
    const Eigen::Vector3d p(300, 200, -2500);
    ASSERT_TRUE(ProjectCameraPoint(c, g, p, &a));
    ASSERT_TRUE(ProjectCameraPoint(ideal, g, p, &b));
    EXPECT_NEAR((a - b).norm(), 0.0, 1e-9) << LensModelName(id);
  }
}

}  // namespace
}  // namespace rigcal
