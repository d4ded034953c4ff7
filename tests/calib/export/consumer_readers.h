// SPDX-License-Identifier: Apache-2.0
#pragma once
// The consumers' own readers of the exports (docs/formats.md, "Exports"):
// cv::FileStorage (opencv), yaml-cpp (ros, kalibr) and nlohmann (colmap),
// each returning what the consumer read per camera, and Measure, which
// projects rigcal's probes through what was read (cv::projectPoints) and maps
// master-frame points with its R, t. Shared by the export tests and the
// daemon's, which read the exports written beside its result.json.

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "calib/model/rigid3.h"
#include "calib/result/result.h"
#include "tests/calib/export/export_test_support.h"

namespace rigcal::testing {

// What a consumer read from an export, per camera.
struct ConsumerCamera {
  int index = 0;
  int width = 0, height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // OpenCV's pixel convention
  std::vector<double> distortion;         // OpenCV's order
  Rigid3d cam_from_master;                // OpenCV frames, mm
  double stated_max_px = -1;              // the fit's maximum as the export states it, if it does
};

struct CameraErrors {
  double max_px = 0;  // exported projection against rigcal's, over the probes
  double rms_px = 0;  // the same, RMS over the probes
  double max_mm = 0;  // exported master->camera mapping against rigcal's
};

inline const ResultCamera& CameraOf(const CalibrationResult& result, int index) {
  for (const ResultCamera& c : result.cameras) {
    if (c.index == index) return c;
  }
  throw std::runtime_error("no camera " + std::to_string(index));
}

// Projects through the consumer's model with cv::projectPoints and maps with
// its R, t.
inline std::vector<CameraErrors> Measure(const CalibrationResult& result,
                                         const std::vector<ConsumerCamera>& consumer) {
  std::vector<CameraErrors> errors;
  const std::vector<Eigen::Vector3d> master_points = MasterProbes();
  for (const ConsumerCamera& c : consumer) {
    const ResultCamera& camera = CameraOf(result, c.index);
    const ProjectionProbes probes = MakeProjectionProbes(camera);
    std::vector<cv::Point3d> object;
    for (const Eigen::Vector3d& p : probes.points_cv) object.emplace_back(p.x(), p.y(), p.z());
    const cv::Matx33d k(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
    std::vector<cv::Point2d> image;
    cv::projectPoints(object, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, c.distortion, image);
    CameraErrors e;
    for (size_t i = 0; i < image.size(); ++i) {
      const double d =
          std::hypot(image[i].x - probes.pixels[i].x(), image[i].y - probes.pixels[i].y());
      e.max_px = std::max(e.max_px, d);
      e.rms_px += d * d;
    }
    if (!image.empty()) e.rms_px = std::sqrt(e.rms_px / static_cast<double>(image.size()));
    for (const Eigen::Vector3d& x0 : master_points) {
      e.max_mm =
          std::max(e.max_mm, (c.cam_from_master * x0 - RigcalCamFromMaster(camera, x0)).norm());
    }
    errors.push_back(e);
  }
  return errors;
}

inline cv::Mat ReadMat(const cv::FileNode& node) {
  cv::Mat m;
  node >> m;
  return m;
}

inline std::vector<ConsumerCamera> ReadOpenCv(const std::filesystem::path& path) {
  cv::FileStorage fs(path.string(), cv::FileStorage::READ);
  EXPECT_TRUE(fs.isOpened());
  EXPECT_EQ(static_cast<std::string>(fs["format"]), "rigcal.opencv/1");
  const int n = static_cast<int>(fs["num_cameras"]);
  std::vector<ConsumerCamera> cameras;
  for (const cv::FileNode& node : fs.root()) {
    const std::string name = node.name();
    if (name.rfind("camera_", 0) != 0) continue;
    ConsumerCamera c;
    c.index = std::stoi(name.substr(7));
    c.width = static_cast<int>(node["image_width"]);
    c.height = static_cast<int>(node["image_height"]);
    const cv::Mat k = ReadMat(node["camera_matrix"]);
    c.fx = k.at<double>(0, 0), c.fy = k.at<double>(1, 1);
    c.cx = k.at<double>(0, 2), c.cy = k.at<double>(1, 2);
    const cv::Mat d = ReadMat(node["distortion_coefficients"]);
    c.distortion.assign(d.ptr<double>(), d.ptr<double>() + d.total());
    const cv::Mat r = ReadMat(node["R"]), t = ReadMat(node["T"]);
    for (int i = 0; i < 3; ++i) {
      c.cam_from_master.translation(i) = t.at<double>(i);
      for (int j = 0; j < 3; ++j) c.cam_from_master.rotation(i, j) = r.at<double>(i, j);
    }
    c.stated_max_px = static_cast<double>(node["fit_max_px"]);
    cameras.push_back(c);
  }
  EXPECT_EQ(static_cast<int>(cameras.size()), n);
  return cameras;
}

inline Eigen::MatrixXd YamlMatrix(const YAML::Node& node) {
  const int rows = node["rows"].as<int>(), cols = node["cols"].as<int>();
  const auto data = node["data"].as<std::vector<double>>();
  EXPECT_EQ(data.size(), static_cast<size_t>(rows * cols));
  Eigen::MatrixXd m(rows, cols);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) m(r, c) = data[static_cast<size_t>(r * cols + c)];
  }
  return m;
}

inline std::vector<ConsumerCamera> ReadRos(const std::filesystem::path& dir) {
  const YAML::Node extrinsics = YAML::LoadFile((dir / "extrinsics.yaml").string());
  std::vector<ConsumerCamera> cameras;
  for (int i = 0; std::filesystem::exists(dir / fmt::format("cam{}.yaml", i)); ++i) {
    const YAML::Node info = YAML::LoadFile((dir / fmt::format("cam{}.yaml", i)).string());
    ConsumerCamera c;
    c.index = i;
    c.width = info["image_width"].as<int>();
    c.height = info["image_height"].as<int>();
    EXPECT_EQ(info["camera_name"].as<std::string>(), fmt::format("cam{}", i));
    EXPECT_EQ(info["distortion_model"].as<std::string>(), "plumb_bob");
    const Eigen::MatrixXd k = YamlMatrix(info["camera_matrix"]);
    c.fx = k(0, 0), c.fy = k(1, 1), c.cx = k(0, 2), c.cy = k(1, 2);
    const Eigen::MatrixXd d = YamlMatrix(info["distortion_coefficients"]);
    EXPECT_EQ(d.size(), 5);
    c.distortion.assign(d.data(), d.data() + d.size());
    EXPECT_TRUE(YamlMatrix(info["rectification_matrix"]).isIdentity(0.0));
    const Eigen::MatrixXd p = YamlMatrix(info["projection_matrix"]);
    EXPECT_TRUE(p.leftCols(3).isApprox(k, 0.0));
    EXPECT_EQ(p.col(3).norm(), 0.0);
    const YAML::Node e = extrinsics[fmt::format("cam{}", i)];
    c.cam_from_master.rotation = YamlMatrix(e["R"]);
    c.cam_from_master.translation = YamlMatrix(e["T"]) * 1000.0;  // metres
    cameras.push_back(c);
  }
  // The launch files' tf2 static transforms, as static_transform_publisher
  // reads its args (x y z qx qy qz qw parent child: the child's pose in the
  // parent), agree with extrinsics.yaml.
  const std::string master = extrinsics["master"].as<std::string>();
  for (const char* name : {"static_transforms.launch", "static_transforms.launch.xml"}) {
    std::ifstream in(dir / name);
    const std::string text((std::istreambuf_iterator<char>(in)), {});
    EXPECT_FALSE(text.empty()) << name;
    const std::regex node(std::string("<node pkg=\"tf2_ros\" ") +
                          (std::string(name).ends_with(".xml") ? "exec" : "type") +
                          R"re(="static_transform_publisher" name="[^"]+" args="([^"]+)"/>)re");
    size_t found = 0;
    for (std::sregex_iterator it(text.begin(), text.end(), node), end; it != end; ++it) {
      std::istringstream args((*it)[1].str());
      double x, y, z, qx, qy, qz, qw;
      std::string parent, child;
      args >> x >> y >> z >> qx >> qy >> qz >> qw >> parent >> child;
      EXPECT_EQ(parent, master) << name;
      const int i = std::stoi(child.substr(3));
      if (i < 0 || static_cast<size_t>(i) >= cameras.size()) {
        ADD_FAILURE() << name << ": no camera " << child;
        continue;
      }
      const Rigid3d master_from_cam{Eigen::Quaterniond(qw, qx, qy, qz).toRotationMatrix(),
                                    Eigen::Vector3d(x, y, z) * 1000.0};
      const Rigid3d expected = cameras[static_cast<size_t>(i)].cam_from_master.Inverse();
      EXPECT_LT((master_from_cam.rotation - expected.rotation).norm(), 1e-9)
          << name << " " << child;
      EXPECT_LT((master_from_cam.translation - expected.translation).norm(), 1e-6)
          << name << " " << child;
      ++found;
    }
    EXPECT_EQ(found + 1, cameras.size()) << name << ": one transform per slave\n" << text;
  }
  return cameras;
}

inline std::vector<ConsumerCamera> ReadKalibr(const std::filesystem::path& path, int master) {
  const YAML::Node chain = YAML::LoadFile(path.string());
  std::vector<ConsumerCamera> cameras;
  std::vector<Rigid3d> cam_from_cam0;
  for (int i = 0; chain[fmt::format("cam{}", i)]; ++i) {
    const YAML::Node cam = chain[fmt::format("cam{}", i)];
    EXPECT_EQ(cam["camera_model"].as<std::string>(), "pinhole");
    EXPECT_EQ(cam["distortion_model"].as<std::string>(), "radtan");
    EXPECT_EQ(cam["rostopic"].as<std::string>(), fmt::format("/cam{}/image_raw", i));
    ConsumerCamera c;
    c.index = i;
    const auto resolution = cam["resolution"].as<std::vector<int>>();
    c.width = resolution.at(0), c.height = resolution.at(1);
    const auto in = cam["intrinsics"].as<std::vector<double>>();
    c.fx = in.at(0), c.fy = in.at(1), c.cx = in.at(2), c.cy = in.at(3);
    c.distortion = cam["distortion_coeffs"].as<std::vector<double>>();
    // Kalibr reads cam_overlaps as a list of camera indices.
    EXPECT_TRUE(cam["cam_overlaps"].IsSequence()) << i;
    for (const int j : cam["cam_overlaps"].as<std::vector<int>>()) EXPECT_NE(j, i);
    EXPECT_EQ(c.distortion.size(), 4u);
    Rigid3d from_cam0;
    if (i > 0) {
      const auto rows = cam["T_cn_cnm1"].as<std::vector<std::vector<double>>>();
      Rigid3d cn_from_cnm1;
      for (int r = 0; r < 3; ++r) {
        for (int k = 0; k < 3; ++k) cn_from_cnm1.rotation(r, k) = rows.at(r).at(k);
        cn_from_cnm1.translation(r) = rows.at(r).at(3) * 1000.0;  // metres
      }
      EXPECT_EQ(rows.at(3), (std::vector<double>{0, 0, 0, 1}));
      from_cam0 = cn_from_cnm1 * cam_from_cam0.back();
    } else {
      EXPECT_FALSE(cam["T_cn_cnm1"]);
    }
    cam_from_cam0.push_back(from_cam0);
    cameras.push_back(c);
  }
  const Rigid3d cam0_from_master = cam_from_cam0.at(static_cast<size_t>(master)).Inverse();
  for (size_t i = 0; i < cameras.size(); ++i) {
    cameras[i].cam_from_master = cam_from_cam0[i] * cam0_from_master;
  }
  return cameras;
}

inline std::vector<ConsumerCamera> ReadColmap(const std::filesystem::path& path,
                                              const CalibrationResult& result) {
  std::ifstream in(path);
  const nlohmann::json rigs = nlohmann::json::parse(in);
  EXPECT_EQ(rigs.size(), 1u);
  std::vector<ConsumerCamera> cameras;
  int refs = 0;
  for (const nlohmann::json& cam : rigs.at(0).at("cameras")) {
    ConsumerCamera c;
    const std::string prefix = cam.at("image_prefix");
    c.index = std::stoi(prefix.substr(3));
    EXPECT_EQ(prefix, fmt::format("cam{}/", c.index));
    // COLMAP's rig config has no image size; the camera's images give it.
    c.width = CameraOf(result, c.index).geometry.width;
    c.height = CameraOf(result, c.index).geometry.height;
    EXPECT_EQ(cam.at("camera_model_name"), "OPENCV");
    const auto p = cam.at("camera_params").get<std::vector<double>>();
    EXPECT_EQ(p.size(), 8u);
    // COLMAP's pixel origin is the top-left pixel's corner.
    c.fx = p.at(0), c.fy = p.at(1), c.cx = p.at(2) - 0.5, c.cy = p.at(3) - 0.5;
    c.distortion.assign(p.begin() + 4, p.end());
    if (cam.value("ref_sensor", false)) {
      ++refs;
      EXPECT_FALSE(cam.contains("cam_from_rig_rotation"));
    } else {
      const auto q = cam.at("cam_from_rig_rotation").get<std::vector<double>>();
      const auto t = cam.at("cam_from_rig_translation").get<std::vector<double>>();
      c.cam_from_master.rotation =
          Eigen::Quaterniond(q.at(0), q.at(1), q.at(2), q.at(3)).toRotationMatrix();
      c.cam_from_master.translation = Eigen::Vector3d(t.at(0), t.at(1), t.at(2)) * 1000.0;
    }
    c.stated_max_px = cam.at("fit_max_px");
    cameras.push_back(c);
  }
  EXPECT_EQ(refs, 1);
  return cameras;
}

}  // namespace rigcal::testing
