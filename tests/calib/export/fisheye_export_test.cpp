// SPDX-License-Identifier: Apache-2.0
// Exports of fisheye cameras (docs/formats.md, "Exports"): a kannala-brandt camera
// is written exactly (no fit, error 0) as OpenCV fisheye, ROS equidistant,
// Kalibr pinhole-equi and COLMAP OPENCV_FISHEYE, a double-sphere camera as
// Kalibr ds-none; each read back by the consumer's own reader and projected
// by the consumer's own model (cv::fisheye::projectPoints; the double
// sphere's closed form as Kalibr states it) onto rigcal's pixels to 1e-6 px.
// A lens past 180° is refused in one line by the formats that hold no model
// of it.

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <vector>

#include "calib/export/export.h"
#include "calib/model/frames.h"
#include "calib/model/lens_models.h"
#include "calib/sim/rig_generator.h"
#include "tests/calib/export/export_test_support.h"

namespace rigcal {
namespace {

CalibrationResult FisheyeRingResult(LensModelId model, double hfov_deg) {
  RigOptions options;
  options.interior.model = model;
  options.interior.hfov_deg = hfov_deg;
  return testing::RingResult(options, 4);
}

// Rays (OpenCV frame) through a grid over the whole image, with their pixels.
struct Probes {
  std::vector<cv::Point3d> rays_cv;
  std::vector<Eigen::Vector2d> pixels;
};
Probes MakeProbes(const ResultCamera& camera) {
  Probes probes;
  for (int j = 0; j <= 20; ++j) {
    for (int i = 0; i <= 32; ++i) {
      const Eigen::Vector2d pixel((camera.geometry.width - 1.0) * i / 32.0,
                                  (camera.geometry.height - 1.0) * j / 20.0);
      Eigen::Vector3d ray;
      if (!UnprojectPixel(camera.interior, camera.geometry, pixel, &ray)) continue;
      Eigen::Vector2d back;
      if (!ProjectCameraPoint(camera.interior, camera.geometry, ray, &back)) continue;
      probes.rays_cv.emplace_back(ray.x(), -ray.y(), -ray.z());
      probes.pixels.push_back(back);
    }
  }
  return probes;
}

// cv::fisheye's projection of the probes through K and D as read. OpenCV
// takes the angle from the axis as atan(r) of x/z, y/z: rays in front of the
// camera only, so the probes past 90° (a 190° lens's rim) are left to the
// other readers.
double FisheyeMaxErrorPx(const ResultCamera& camera, const cv::Matx33d& k, const cv::Vec4d& d) {
  Probes probes = MakeProbes(camera);
  Probes in_front;
  for (size_t p = 0; p < probes.rays_cv.size(); ++p) {
    if (!(probes.rays_cv[p].z > 1e-3)) continue;
    in_front.rays_cv.push_back(probes.rays_cv[p]);
    in_front.pixels.push_back(probes.pixels[p]);
  }
  probes = in_front;
  EXPECT_GT(probes.rays_cv.size(), 500u);
  std::vector<cv::Point2d> projected;
  cv::fisheye::projectPoints(probes.rays_cv, projected, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k,
                             d);
  double worst = 0.0;
  for (size_t p = 0; p < projected.size(); ++p) {
    worst = std::max(worst, std::hypot(projected[p].x - probes.pixels[p].x(),
                                       projected[p].y - probes.pixels[p].y()));
  }
  return worst;
}

// Kalibr's double sphere, [xi, alpha, fu, fv, pu, pv], as its paper writes it.
double DoubleSphereMaxErrorPx(const ResultCamera& camera, const std::vector<double>& q) {
  const Probes probes = MakeProbes(camera);
  double worst = 0.0;
  for (size_t p = 0; p < probes.rays_cv.size(); ++p) {
    const cv::Point3d& x = probes.rays_cv[p];
    const double d1 = std::sqrt(x.x * x.x + x.y * x.y + x.z * x.z);
    const double zeta = q[0] * d1 + x.z;
    const double d2 = std::sqrt(x.x * x.x + x.y * x.y + zeta * zeta);
    const double m = q[1] * d2 + (1.0 - q[1]) * zeta;
    const double u = q[2] * x.x / m + q[4], v = q[3] * x.y / m + q[5];
    worst = std::max(worst, std::hypot(u - probes.pixels[p].x(), v - probes.pixels[p].y()));
  }
  return worst;
}

std::vector<ExportFile> Format(const CalibrationResult& result, ExportFormat format) {
  ExportOptions options;
  options.format = format;
  const auto rig = MakeExportRig(result, ExportDistortionModel(options), {}, format);
  EXPECT_TRUE(rig.ok()) << rig.error();
  if (!rig.ok()) return {};
  for (const ExportCamera& c : rig->cameras) {
    EXPECT_EQ(c.fit.termination, "EXACT");
    EXPECT_EQ(c.fit.max_px, 0.0);
  }
  auto files = FormatExport(*rig, format);
  EXPECT_TRUE(files.ok()) << files.error();
  return files.ok() ? *files : std::vector<ExportFile>{};
}

TEST(FisheyeExport, KannalaBrandtIsWrittenExactlyInEveryFormatThatHoldsIt) {
  const CalibrationResult result = FisheyeRingResult(LensModelId::kKannalaBrandt, 190.0);
  // OpenCV: FileStorage.
  {
    const auto files = Format(result, ExportFormat::kOpenCv);
    ASSERT_EQ(files.size(), 1u);
    cv::FileStorage fs(files[0].text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
    for (const ResultCamera& camera : result.cameras) {
      const cv::FileNode node = fs[fmt::format("camera_{}", camera.index)];
      EXPECT_EQ(static_cast<std::string>(node["distortion_model"]), "fisheye");
      cv::Mat k, d;
      node["camera_matrix"] >> k;
      node["distortion_coefficients"] >> d;
      ASSERT_EQ(d.total(), 4u);
      EXPECT_LT(FisheyeMaxErrorPx(camera, cv::Matx33d(k), cv::Vec4d(d.ptr<double>())), 1e-6);
    }
  }
  // ROS: yaml-cpp, camera_info's equidistant.
  {
    const auto files = Format(result, ExportFormat::kRos);
    for (const ResultCamera& camera : result.cameras) {
      const auto file = std::find_if(files.begin(), files.end(), [&](const ExportFile& f) {
        return f.name == fmt::format("cam{}.yaml", camera.index);
      });
      ASSERT_NE(file, files.end());
      const YAML::Node info = YAML::Load(file->text);
      EXPECT_EQ(info["distortion_model"].as<std::string>(), "equidistant");
      const auto k = info["camera_matrix"]["data"].as<std::vector<double>>();
      const auto d = info["distortion_coefficients"]["data"].as<std::vector<double>>();
      ASSERT_EQ(d.size(), 4u);
      EXPECT_LT(FisheyeMaxErrorPx(camera, cv::Matx33d(k.data()), cv::Vec4d(d.data())), 1e-6);
    }
  }
  // Kalibr: pinhole-equi.
  {
    const auto files = Format(result, ExportFormat::kKalibr);
    ASSERT_EQ(files.size(), 1u);
    const YAML::Node chain = YAML::Load(files[0].text);
    for (const ResultCamera& camera : result.cameras) {
      const YAML::Node cam = chain[fmt::format("cam{}", camera.index)];
      EXPECT_EQ(cam["camera_model"].as<std::string>(), "pinhole");
      EXPECT_EQ(cam["distortion_model"].as<std::string>(), "equidistant");
      const auto in = cam["intrinsics"].as<std::vector<double>>();
      const auto d = cam["distortion_coeffs"].as<std::vector<double>>();
      ASSERT_EQ(in.size(), 4u);
      ASSERT_EQ(d.size(), 4u);
      const cv::Matx33d k(in[0], 0, in[2], 0, in[1], in[3], 0, 0, 1);
      EXPECT_LT(FisheyeMaxErrorPx(camera, k, cv::Vec4d(d.data())), 1e-6);
    }
  }
  // COLMAP: OPENCV_FISHEYE, the pixel origin at the top-left pixel's corner.
  {
    const auto files = Format(result, ExportFormat::kColmap);
    ASSERT_EQ(files.size(), 1u);
    const nlohmann::json rigs = nlohmann::json::parse(files[0].text);
    const auto& cameras = rigs.at(0).at("cameras");
    ASSERT_EQ(cameras.size(), result.cameras.size());
    for (size_t i = 0; i < cameras.size(); ++i) {
      EXPECT_EQ(cameras[i].at("camera_model_name"), "OPENCV_FISHEYE");
      const auto p = cameras[i].at("camera_params").get<std::vector<double>>();
      ASSERT_EQ(p.size(), 8u);
      const cv::Matx33d k(p[0], 0, p[2] - 0.5, 0, p[1], p[3] - 0.5, 0, 0, 1);
      EXPECT_LT(FisheyeMaxErrorPx(result.cameras[i], k, cv::Vec4d(p[4], p[5], p[6], p[7])), 1e-6);
    }
  }
  // mrcal has no such model and no pinhole holds a 190° lens: refused.
  ExportOptions options;
  options.format = ExportFormat::kMrcal;
  const auto refused =
      MakeExportRig(result, ExportDistortionModel(options), {}, ExportFormat::kMrcal);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.error().find("no pinhole model holds"), std::string::npos) << refused.error();
  EXPECT_NE(refused.error().find("opencv, ros, kalibr, colmap"), std::string::npos)
      << refused.error();
}

TEST(FisheyeExport, DoubleSphereIsWrittenExactlyAsKalibrDsNone) {
  const CalibrationResult result = FisheyeRingResult(LensModelId::kDoubleSphere, 190.0);
  const auto files = Format(result, ExportFormat::kKalibr);
  ASSERT_EQ(files.size(), 1u);
  const YAML::Node chain = YAML::Load(files[0].text);
  for (const ResultCamera& camera : result.cameras) {
    const YAML::Node cam = chain[fmt::format("cam{}", camera.index)];
    EXPECT_EQ(cam["camera_model"].as<std::string>(), "ds");
    EXPECT_EQ(cam["distortion_model"].as<std::string>(), "none");
    const auto q = cam["intrinsics"].as<std::vector<double>>();
    ASSERT_EQ(q.size(), 6u);
    EXPECT_LT(DoubleSphereMaxErrorPx(camera, q), 1e-6);
  }
  // The frames are the pinhole exports' (the same chain code).
  const auto rig = MakeExportRig(result, DistortionModel::kRadTan4, {}, ExportFormat::kKalibr);
  ASSERT_TRUE(rig.ok());
  for (const ExportCamera& c : rig->cameras) {
    const ResultCamera& r = result.cameras[static_cast<size_t>(c.index)];
    const Rigid3d expected = CvCamFromCvMaster(Rigid3d{r.r, r.t_mm});
    EXPECT_LT((c.cam_from_master.translation - expected.translation).norm(), 1e-9);
  }
}

TEST(FisheyeExport, A120DegreeFisheyeIsFittedWhereTheFormatHasNoFisheyeModel) {
  const CalibrationResult result = FisheyeRingResult(LensModelId::kDoubleSphere, 120.0);
  ExportOptions options;
  options.format = ExportFormat::kOpenCv;
  const auto rig = MakeExportRig(result, ExportDistortionModel(options), {}, ExportFormat::kOpenCv);
  ASSERT_TRUE(rig.ok()) << rig.error();
  for (const ExportCamera& c : rig->cameras) {
    EXPECT_FALSE(c.exact_lens);
    EXPECT_NE(c.fit.termination, "EXACT");
    EXPECT_GT(c.fit.points, 1000);
  }
}

}  // namespace
}  // namespace rigcal
