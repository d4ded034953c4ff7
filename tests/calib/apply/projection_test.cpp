// SPDX-License-Identifier: Apache-2.0
// calib/apply/projection: points of the master's frame into a camera and
// pixels back to rays, for every lens model, in both frames, against the
// model table and OpenCV's own projection.

#include "calib/apply/projection.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>

#include "calib/model/frames.h"
#include "calib/model/lens_models.h"
#include "tests/calib/apply/apply_test_support.h"

namespace rigcal {
namespace {

std::vector<LensModelId> AllModels() {
  std::vector<LensModelId> ids;
  ForEachLensModel([&]<typename M>(LensTag<M>) { ids.push_back(M::kId); });
  return ids;
}

// Pixels all over the image, corners included.
std::vector<double> PixelGrid(const ImageGeometry& g) {
  std::vector<double> pixels;
  for (int j = 0; j <= 12; ++j) {
    for (int i = 0; i <= 16; ++i) {
      pixels.push_back((g.width - 1.0) * i / 16.0);
      pixels.push_back((g.height - 1.0) * j / 12.0);
    }
  }
  return pixels;
}

TEST(Projection, UnprojectThenProjectReturnsEveryPixelOfEveryModel) {
  for (const LensModelId id : AllModels()) {
    const CalibrationResult result = testing::ApplyRing(id);
    for (const ResultCamera& camera : result.cameras) {
      const std::vector<double> pixels = PixelGrid(camera.geometry);
      const size_t n = pixels.size() / 2;
      for (const PointFrame frame : {PointFrame::kOpenCv, PointFrame::kRigcal}) {
        std::vector<double> rays(3 * n), back(2 * n);
        ASSERT_EQ(UnprojectPixels(camera, frame, pixels.data(), n, rays.data()), n)
            << testing::ModelName(id);
        // Rays of the camera's frame at 1.5 m, taken to the master's frame.
        const Rigid3d master_from_cam = CamFromMaster(camera, frame).Inverse();
        std::vector<double> points(3 * n);
        for (size_t k = 0; k < n; ++k) {
          const Eigen::Vector3d ray(rays[3 * k], rays[3 * k + 1], rays[3 * k + 2]);
          EXPECT_NEAR(ray.norm(), 1.0, 1e-12);
          const Eigen::Vector3d p = master_from_cam * (1500.0 * ray);
          for (int c = 0; c < 3; ++c) points[3 * k + c] = p[c];
        }
        ASSERT_EQ(ProjectPoints(camera, frame, points.data(), n, back.data()), n)
            << testing::ModelName(id);
        for (size_t k = 0; k < 2 * n; ++k) {
          EXPECT_NEAR(back[k], pixels[k], 1e-6)
              << testing::ModelName(id) << " camera " << camera.index << " value " << k;
        }
      }
    }
  }
}

TEST(Projection, TheTwoFramesAreOneRigidTurnApart) {
  const CalibrationResult result = testing::ApplyRing(LensModelId::kFraser);
  const ResultCamera& camera = result.cameras[2];
  // A point in front of camera 2 (its rigcal frame), given in the master's
  // rigcal frame and in the master's OpenCV frame (F = diag(1, -1, -1)),
  // lands on the pixel the model table's projection gives it.
  const Eigen::Vector3d in_rigcal(400.0, -200.0, -3000.0);
  const Eigen::Vector3d p_master = camera.r * in_rigcal + camera.t_mm;
  const Eigen::Vector3d p_master_cv = CvFromRigcalAxes() * p_master;
  double a[2], b[2];
  ASSERT_EQ(ProjectPoints(camera, PointFrame::kRigcal, p_master.data(), 1, a), 1u);
  ASSERT_EQ(ProjectPoints(camera, PointFrame::kOpenCv, p_master_cv.data(), 1, b), 1u);
  Eigen::Vector2d direct;
  ASSERT_TRUE(ProjectCameraPoint(camera.interior, camera.geometry, in_rigcal, &direct));
  EXPECT_NEAR(a[0], direct.x(), 1e-9);
  EXPECT_NEAR(a[1], direct.y(), 1e-9);
  EXPECT_NEAR(b[0], direct.x(), 1e-9);
  EXPECT_NEAR(b[1], direct.y(), 1e-9);
}

TEST(Projection, APointBehindTheCameraIsNaNAndNotCounted) {
  const CalibrationResult result = testing::ApplyRing(LensModelId::kOpenCv);
  const ResultCamera& master = result.cameras[0];
  const double points[] = {0.0, 0.0, 2000.0, 0.0, 0.0, -2000.0};  // OpenCV: z forward
  double pixels[4];
  EXPECT_EQ(ProjectPoints(master, PointFrame::kOpenCv, points, 2, pixels), 1u);
  EXPECT_TRUE(std::isfinite(pixels[0]) && std::isfinite(pixels[1]));
  EXPECT_TRUE(std::isnan(pixels[2]) && std::isnan(pixels[3]));
}

// The opencv models against OpenCV's projectPoints, kannala-brandt against
// fisheye::projectPoints, on the same parameters.
TEST(Projection, MatchesOpenCvsOwnProjectionToANanopixel) {
  for (const LensModelId id :
       {LensModelId::kOpenCv, LensModelId::kOpenCvRational, LensModelId::kKannalaBrandt}) {
    const CalibrationResult result = testing::ApplyRing(id);
    const ResultCamera& camera = result.cameras[1];
    const double* q = camera.interior.data();
    // Points in front of camera 1, in the master's OpenCV frame.
    const Rigid3d master_from_cam = CamFromMaster(camera, PointFrame::kOpenCv).Inverse();
    std::vector<cv::Point3d> in_cam;
    std::vector<double> points;
    for (int k = 0; k < 200; ++k) {
      const double x = -0.8 + 1.6 * ((k * 37) % 97) / 96.0;
      const double y = -0.6 + 1.2 * ((k * 53) % 89) / 88.0;
      const Eigen::Vector3d p(x * 2000.0, y * 2000.0, 2000.0 + 10.0 * k);
      in_cam.emplace_back(p.x(), p.y(), p.z());
      const Eigen::Vector3d m = master_from_cam * p;
      points.insert(points.end(), {m.x(), m.y(), m.z()});
    }
    std::vector<double> ours(2 * in_cam.size());
    ProjectPoints(camera, PointFrame::kOpenCv, points.data(), in_cam.size(), ours.data());
    const cv::Matx33d k(q[0], 0, q[2], 0, q[1], q[3], 0, 0, 1);
    std::vector<cv::Point2d> theirs;
    if (id == LensModelId::kKannalaBrandt) {
      const std::vector<double> d(q + 4, q + 8);
      cv::fisheye::projectPoints(in_cam, theirs, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, d);
    } else {
      // rigcal's order: k1 k2 p1 p2 k3 [k4 k5 k6], OpenCV's too.
      const std::vector<double> d(q + 4, q + NumInteriorParams(id));
      cv::projectPoints(in_cam, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, d, theirs);
    }
    for (size_t p = 0; p < theirs.size(); ++p) {
      if (std::isnan(ours[2 * p])) continue;  // beyond a fold of the distortion
      EXPECT_NEAR(ours[2 * p], theirs[p].x, 1e-8) << testing::ModelName(id) << " point " << p;
      EXPECT_NEAR(ours[2 * p + 1], theirs[p].y, 1e-8) << testing::ModelName(id) << " point " << p;
    }
  }
}

TEST(Projection, FrameNamesAreParsed) {
  EXPECT_EQ(ParsePointFrame("opencv"), PointFrame::kOpenCv);
  EXPECT_EQ(ParsePointFrame("rigcal"), PointFrame::kRigcal);
  EXPECT_FALSE(ParsePointFrame("ros").has_value());
}

}  // namespace
}  // namespace rigcal
