// SPDX-License-Identifier: Apache-2.0
// calib/apply/undistort: the pinhole of an undistortion, its pixel maps (a
// point lands where its ray says, straight lines stay straight) and the
// rectification of a stereo pair (a point's rows agree).

#include "calib/apply/undistort.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "calib/apply/projection.h"
#include "calib/model/lens_models.h"
#include "tests/calib/apply/apply_test_support.h"

namespace rigcal {
namespace {

// Where camera `camera` images a point of its own OpenCV frame.
Eigen::Vector2d Project(const ResultCamera& camera, const Eigen::Vector3d& in_cam_cv) {
  const Eigen::Vector3d m = CamFromMaster(camera, PointFrame::kOpenCv).Inverse() * in_cam_cv;
  Eigen::Vector2d pixel;
  EXPECT_EQ(ProjectPoints(camera, PointFrame::kOpenCv, m.data(), 1, pixel.data()), 1u);
  return pixel;
}

// The map's value at the pixel nearest `target`.
Eigen::Vector2d MapPixel(const PixelMap& map, const Eigen::Vector2d& target) {
  const int col = static_cast<int>(std::lround(target.x()));
  const int row = static_cast<int>(std::lround(target.y()));
  return {map.x.at<float>(row, col), map.y.at<float>(row, col)};
}

// A point 2.5 m along the ray of the rectified pixel nearest `target`, in
// the camera's OpenCV frame (`rect_from_cam` its rectifying rotation).
Eigen::Vector3d RayPoint(const StereoRectification& rect, const Eigen::Matrix3d& rect_from_cam,
                         const Eigen::Vector2d& target) {
  const Eigen::Vector3d pixel(std::lround(target.x()), std::lround(target.y()), 1.0);
  return 2500.0 * (rect_from_cam.transpose() * (rect.pinhole.K().inverse() * pixel));
}

TEST(Undistort, ThePinholeTakesTheCamerasPrincipalDistanceOrTheFieldOfViewAsked) {
  const CalibrationResult ring = testing::ApplyRing(LensModelId::kFraser);
  const ResultCamera& camera = ring.cameras[0];
  const auto own = UndistortedPinhole(camera, {});
  ASSERT_TRUE(own.ok()) << own.error();
  EXPECT_NEAR(own->fx, camera.interior[kF] / camera.geometry.pixel_size_mm, 1e-9);
  EXPECT_EQ(own->width, 640);
  EXPECT_DOUBLE_EQ(own->cx, 319.5);
  UndistortOptions wide;
  wide.fov_deg = 90.0;
  wide.width = 800;
  wide.height = 600;
  const auto asked = UndistortedPinhole(camera, wide);
  ASSERT_TRUE(asked.ok()) << asked.error();
  EXPECT_NEAR(asked->fx, 400.0, 1e-9);  // 800/2 / tan(45 deg)
  EXPECT_EQ(asked->height, 600);
  wide.fov_deg = 180.0;
  EXPECT_FALSE(UndistortedPinhole(camera, wide).ok());
  UndistortOptions half;
  half.width = 100;
  const auto refused = UndistortedPinhole(camera, half);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error(), "--size 100x0: give both a width and a height above 0");
}

// For every model: each pixel of the pinhole is read from where the camera
// images the point its ray sees (to the maps' float precision).
TEST(Undistort, EachPinholePixelReadsWhereTheCameraImagesItsRay) {
  ForEachLensModel([&]<typename M>(LensTag<M>) {
    const CalibrationResult ring = testing::ApplyRing(M::kId);
    const ResultCamera& camera = ring.cameras[1];
    UndistortOptions options;
    if (M::kId == LensModelId::kKannalaBrandt || M::kId == LensModelId::kDoubleSphere) {
      options.fov_deg = 120.0;
    }
    const auto pinhole = UndistortedPinhole(camera, options);
    ASSERT_TRUE(pinhole.ok()) << pinhole.error();
    const PixelMap map = MakePixelMap(camera, *pinhole);
    ASSERT_EQ(map.x.size(), cv::Size(pinhole->width, pinhole->height));
    const Eigen::Matrix3d k_inverse = pinhole->K().inverse();
    double worst = 0.0;
    int read = 0;
    for (int row = 0; row < pinhole->height; row += 37) {
      for (int col = 0; col < pinhole->width; col += 41) {
        const float mx = map.x.at<float>(row, col), my = map.y.at<float>(row, col);
        if (mx < 0.0f) continue;  // beyond the lens
        const Eigen::Vector3d p = 1800.0 * (k_inverse * Eigen::Vector3d(col, row, 1.0));
        worst = std::max(worst, (Eigen::Vector2d(mx, my) - Project(camera, p)).norm());
        ++read;
      }
    }
    EXPECT_LT(worst, 2e-4) << M::kName;
    EXPECT_GT(read, 100) << M::kName;
  });
}

TEST(Undistort, RemapBlackensWhatTheLensDoesNotSee) {
  const CalibrationResult ring = testing::ApplyRing(LensModelId::kOpenCv);
  const ResultCamera& camera = ring.cameras[0];
  UndistortOptions options;
  options.fov_deg = 120.0;  // far wider than the 70 deg lens
  const auto pinhole = UndistortedPinhole(camera, options);
  ASSERT_TRUE(pinhole.ok());
  const PixelMap map = MakePixelMap(camera, *pinhole);
  const cv::Mat white(camera.geometry.height, camera.geometry.width, CV_8UC1, cv::Scalar(255));
  const cv::Mat out = RemapImage(white, map);
  EXPECT_EQ(out.at<uint8_t>(pinhole->height / 2, pinhole->width / 2), 255);
  EXPECT_EQ(out.at<uint8_t>(0, 0), 0);
  const double seen = cv::countNonZero(out) / static_cast<double>(out.total());
  EXPECT_GT(seen, 0.05);
  EXPECT_LT(seen, 0.4);
}

TEST(Undistort, ARectifiedPairImagesEveryPointOnOneRow) {
  for (const LensModelId id : {LensModelId::kFraser, LensModelId::kKannalaBrandt}) {
    const CalibrationResult ring = testing::ApplyRing(id);
    // Neighbours of the ring of 4 (90 deg apart): cameras 0 and 1.
    const ResultCamera& a = ring.cameras[0];
    const ResultCamera& b = ring.cameras[1];
    UndistortOptions options;
    options.fov_deg = 120.0;
    const auto rect = RectifyStereoPair(a, b, options);
    ASSERT_TRUE(rect.ok()) << rect.error();
    const Rigid3d b_from_a =
        CamFromMaster(b, PointFrame::kOpenCv) * CamFromMaster(a, PointFrame::kOpenCv).Inverse();
    EXPECT_NEAR(rect->baseline_mm, b_from_a.translation.norm(), 1e-9);
    // The rectified images are the pinhole asked for.
    EXPECT_NEAR(rect->p_a(0, 0), 0.5 * 640 / std::tan(M_PI / 3.0), 1e-9);
    int seen_by_both = 0;
    for (int i = 0; i < 40; ++i) {
      // Points between the two cameras' axes.
      const double s = i / 39.0;
      const Eigen::Vector3d ahead =
          (Eigen::Vector3d::UnitZ() + b_from_a.rotation.transpose() * Eigen::Vector3d::UnitZ())
              .normalized();
      const Eigen::Vector3d side = ahead.cross(Eigen::Vector3d::UnitY()).normalized();
      const Eigen::Vector3d in_a =
          2500.0 * ahead + (-300.0 + 600.0 * s) * side +
          (-400.0 + 800.0 * ((i * 7) % 40) / 39.0) * Eigen::Vector3d::UnitY();
      const Eigen::Vector3d in_b = b_from_a * in_a;
      if (in_a.z() <= 0 || in_b.z() <= 0) continue;
      const Eigen::Vector2d ra = (rect->p_a.leftCols<3>() * (rect->r_a * in_a)).hnormalized();
      // P_b projects points of a's rectified frame (OpenCV's convention).
      const Eigen::Vector2d rb_from_a =
          (rect->p_b * (rect->r_a * in_a).homogeneous()).hnormalized();
      // The same point in both rectified images: one row.
      EXPECT_NEAR(ra.y(), rb_from_a.y(), 1e-6) << testing::ModelName(id);
      if (ra.x() < 1 || ra.y() < 1 || ra.x() > rect->pinhole.width - 2 ||
          ra.y() > rect->pinhole.height - 2)
        continue;
      // And each rectified image's pixel there reads from where its camera
      // images the point that pixel's ray sees.
      EXPECT_LT((MapPixel(rect->map_a, ra) - Project(a, RayPoint(*rect, rect->r_a, ra))).norm(),
                2e-4)
          << testing::ModelName(id);
      if (rb_from_a.x() < 1 || rb_from_a.x() > rect->pinhole.width - 2) continue;
      EXPECT_LT(
          (MapPixel(rect->map_b, rb_from_a) - Project(b, RayPoint(*rect, rect->r_b, rb_from_a)))
              .norm(),
          2e-4)
          << testing::ModelName(id);
      ++seen_by_both;
    }
    EXPECT_GT(seen_by_both, 5) << testing::ModelName(id);
  }
}

}  // namespace
}  // namespace rigcal
