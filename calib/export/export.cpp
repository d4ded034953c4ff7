// SPDX-License-Identifier: Apache-2.0
#include "calib/export/export.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <regex>
#include <set>

#include "calib/model/frames.h"
#include "calib/model/lens_models.h"
#include "calib/model/rig.h"
#include "calib/quality/coverage.h"
#include "util/atomic_directory.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;

std::string CamName(int index) { return fmt::format("cam{}", index); }

// Shortest text that reads back as the same double (and 0, not -0).
std::string Num(double v) { return fmt::format("{}", v == 0.0 ? 0.0 : v); }

std::string NumList(std::span<const double> values) {
  std::string text;
  for (size_t i = 0; i < values.size(); ++i) text += (i ? ", " : "") + Num(values[i]);
  return text;
}

std::vector<double> RowMajor(const Eigen::MatrixXd& m) {
  std::vector<double> v;
  for (int r = 0; r < m.rows(); ++r) {
    for (int c = 0; c < m.cols(); ++c) v.push_back(m(r, c));
  }
  return v;
}

Eigen::Matrix3d CameraMatrix(const PinholeCamera& c) {
  Eigen::Matrix3d k;
  k << c.fx(), 0.0, c.cx(), 0.0, c.fy(), c.cy(), 0.0, 0.0, 1.0;
  return k;
}

// The distortion coefficients a format writes: the pinhole's, or a
// kannala-brandt camera's k1-k4 (OpenCV fisheye's, ROS and Kalibr
// equidistant's, COLMAP OPENCV_FISHEYE's, in that order).
std::span<const double> Coefficients(const ExportCamera& camera) {
  if (camera.exact_lens) return std::span<const double>(camera.exact_lens->params).subspan(4, 4);
  return camera.fit.camera.distortion();
}

std::string FitLine(const ExportCamera& camera) {
  if (camera.exact_lens) {
    return fmt::format("{}: rigcal's {} lens written exactly (no fit, error 0 px)",
                       CamName(camera.index), LensModelName(camera.exact_lens->model));
  }
  return fmt::format(
      "{}: OpenCV pinhole ({}) fitted to rigcal's model over the whole image ({} px): RMS "
      "{:.4f} px, max {:.4f} px",
      CamName(camera.index), DistortionModelName(camera.fit.camera.model), camera.fit.points,
      camera.fit.rms_px, camera.fit.max_px);
}

// A ROS / camera_info style matrix: rows, cols, data (row-major).
std::string YamlMatrix(const Eigen::MatrixXd& m, std::string_view indent) {
  return fmt::format("{0}rows: {1}\n{0}cols: {2}\n{0}data: [{3}]\n", indent, m.rows(), m.cols(),
                     NumList(RowMajor(m)));
}

Expected<std::vector<ExportFile>> FormatOpenCv(const ExportRig& rig) {
  try {
    cv::FileStorage fs(
        ".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    fs.writeComment(
        " rigcal calibration for OpenCV: camera_<i> holds camera i's camera_matrix and\n"
        " distortion_coefficients (k1 k2 p1 p2 k3 [k4 k5 k6]; distortion_model fisheye:\n"
        " cv::fisheye's k1 k2 k3 k4) and R, T (mm) with x_i = R x_0 + T from the\n"
        " master's camera frame (stereoCalibrate's R, T).");
    fs << "format"
       << "rigcal.opencv/1";
    fs << "num_cameras" << static_cast<int>(rig.cameras.size());
    fs << "master" << rig.master;
    for (const ExportCamera& camera : rig.cameras) {
      const PinholeCamera& p = camera.fit.camera;
      cv::Mat k(3, 3, CV_64F), r(3, 3, CV_64F), t(3, 1, CV_64F);
      const Eigen::Matrix3d km = CameraMatrix(p);
      for (int i = 0; i < 3; ++i) {
        t.at<double>(i) = camera.cam_from_master.translation(i);
        for (int j = 0; j < 3; ++j) {
          k.at<double>(i, j) = km(i, j);
          r.at<double>(i, j) = camera.cam_from_master.rotation(i, j);
        }
      }
      const std::span<const double> d = Coefficients(camera);
      cv::Mat dist(1, static_cast<int>(d.size()), CV_64F);
      std::copy(d.begin(), d.end(), dist.ptr<double>());
      fs << fmt::format("camera_{}", camera.index) << "{";
      fs << "image_width" << camera.width << "image_height" << camera.height;
      fs << "camera_matrix" << k << "distortion_coefficients" << dist;
      fs << "distortion_model"
         << (camera.exact_lens                        ? "fisheye"
             : p.model == DistortionModel::kRational8 ? "rational_polynomial"
                                                      : "plumb_bob");
      fs << "R" << r << "T" << t;
      fs << "fit_rms_px" << camera.fit.rms_px << "fit_max_px" << camera.fit.max_px;
      fs << "}";
    }
    return std::vector<ExportFile>{{"opencv.yaml", fs.releaseAndGetString()}};
  } catch (const cv::Exception& e) {
    return MakeError(std::string("opencv export: ") + e.what());
  }
}

Expected<std::vector<ExportFile>> FormatRos(const ExportRig& rig) {
  std::vector<ExportFile> files;
  std::string extrinsics =
      "# rigcal calibration: camera i's frame from the master's, x_i = R x_0 + T\n"
      "# (OpenCV axes: x right, y down, z forward), T in metres.\n";
  extrinsics += fmt::format("master: {}\n", CamName(rig.master));
  for (const ExportCamera& camera : rig.cameras) {
    const PinholeCamera& p = camera.fit.camera;
    Eigen::Matrix<double, 3, 4> projection = Eigen::Matrix<double, 3, 4>::Zero();
    projection.leftCols<3>() = CameraMatrix(p);
    std::string text = "# " + FitLine(camera) + "\n";
    text += fmt::format("image_width: {}\nimage_height: {}\ncamera_name: {}\n", camera.width,
                        camera.height, CamName(camera.index));
    text += "camera_matrix:\n" + YamlMatrix(CameraMatrix(p), "  ");
    text += camera.exact_lens                        ? "distortion_model: equidistant\n"
            : p.model == DistortionModel::kRational8 ? "distortion_model: rational_polynomial\n"
                                                     : "distortion_model: plumb_bob\n";
    const std::span<const double> d = Coefficients(camera);
    text += fmt::format("distortion_coefficients:\n  rows: 1\n  cols: {}\n  data: [{}]\n", d.size(),
                        NumList(d));
    text += "rectification_matrix:\n" + YamlMatrix(Eigen::Matrix3d::Identity(), "  ");
    text += "projection_matrix:\n" + YamlMatrix(projection, "  ");
    files.push_back({CamName(camera.index) + ".yaml", std::move(text)});
    extrinsics += CamName(camera.index) + ":\n  R:\n" +
                  YamlMatrix(camera.cam_from_master.rotation, "    ") + "  T:\n" +
                  YamlMatrix(camera.cam_from_master.translation / 1000.0, "    ");
  }
  files.push_back({"extrinsics.yaml", std::move(extrinsics)});
  // The same relative orientations as tf2 static transforms, for
  // roslaunch (ROS 1) and `ros2 launch` (ROS 2): each camera's optical
  // frame as a child of the master's, parent_from_child = master_from_cam.
  std::string ros1 =
      "<launch>\n  <!-- rigcal calibration: each camera's optical frame (x right, y "
      "down, z forward) in the master's, metres -->\n";
  std::string ros2 = ros1;
  for (const ExportCamera& camera : rig.cameras) {
    if (camera.index == rig.master) continue;
    const Rigid3d master_from_cam = camera.cam_from_master.Inverse();
    Eigen::Quaterniond q(master_from_cam.rotation);
    q.normalize();
    const Eigen::Vector3d t = master_from_cam.translation / 1000.0;
    const double pose[7] = {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()};
    const std::string name = CamName(rig.master) + "_to_" + CamName(camera.index);
    std::string args;
    for (const double v : pose) args += fmt::format("{:.17g} ", v);
    args += CamName(rig.master) + " " + CamName(camera.index);
    ros1 += fmt::format(
        "  <node pkg=\"tf2_ros\" type=\"static_transform_publisher\" name=\"{}\" args=\"{}\"/>\n",
        name, args);
    ros2 += fmt::format(
        "  <node pkg=\"tf2_ros\" exec=\"static_transform_publisher\" name=\"{}\" args=\"{}\"/>\n",
        name, args);
  }
  files.push_back({"static_transforms.launch", ros1 + "</launch>\n"});
  files.push_back({"static_transforms.launch.xml", ros2 + "</launch>\n"});
  return files;
}

Expected<std::vector<ExportFile>> FormatKalibr(const ExportRig& rig) {
  std::string text =
      "# rigcal calibration for Kalibr: T_cn_cnm1 takes camera i-1's frame to camera i's "
      "(metres).\n";
  for (const ExportCamera& camera : rig.cameras) text += "# " + FitLine(camera) + "\n";
  for (size_t i = 0; i < rig.cameras.size(); ++i) {
    const ExportCamera& camera = rig.cameras[i];
    const PinholeCamera& p = camera.fit.camera;
    text += CamName(camera.index) + ":\n";
    if (i > 0) {
      const Rigid3d cn_from_cnm1 =
          camera.cam_from_master * rig.cameras[i - 1].cam_from_master.Inverse();
      Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
      t.topLeftCorner<3, 3>() = cn_from_cnm1.rotation;
      t.topRightCorner<3, 1>() = cn_from_cnm1.translation / 1000.0;
      text += "  T_cn_cnm1:\n";
      for (int r = 0; r < 4; ++r) {
        const double row[4] = {t(r, 0), t(r, 1), t(r, 2), t(r, 3)};
        text += "  - [" + NumList(row) + "]\n";
      }
    }
    const double intrinsics[4] = {p.fx(), p.fy(), p.cx(), p.cy()};
    if (camera.exact_lens && camera.exact_lens->model == LensModelId::kDoubleSphere) {
      const CameraInterior& q = *camera.exact_lens;
      const double ds[6] = {q[4], q[5], q[0], q[1], q[2], q[3]};
      text += "  camera_model: ds\n";
      text += "  intrinsics: [" + NumList(ds) + "]\n";
      text += "  distortion_model: none\n";
      text += "  distortion_coeffs: []\n";
    } else {
      text += "  camera_model: pinhole\n";
      text += "  intrinsics: [" + NumList(intrinsics) + "]\n";
      text +=
          camera.exact_lens ? "  distortion_model: equidistant\n" : "  distortion_model: radtan\n";
      text += "  distortion_coeffs: [" + NumList(Coefficients(camera)) + "]\n";
    }
    std::string overlaps;
    for (const int j : camera.overlaps)
      overlaps += (overlaps.empty() ? "" : ", ") + std::to_string(j);
    text += "  cam_overlaps: [" + overlaps + "]\n";
    text += fmt::format("  resolution: [{}, {}]\n", camera.width, camera.height);
    text += fmt::format("  rostopic: /{}/image_raw\n", CamName(camera.index));
  }
  return std::vector<ExportFile>{{"camchain.yaml", std::move(text)}};
}

Expected<std::vector<ExportFile>> FormatColmap(const ExportRig& rig) {
  nlohmann::json cameras = nlohmann::json::array();
  for (const ExportCamera& camera : rig.cameras) {
    const PinholeCamera& p = camera.fit.camera;
    nlohmann::json c;
    c["image_prefix"] = CamName(camera.index) + "/";
    if (camera.index == rig.master) {
      c["ref_sensor"] = true;
    } else {
      Eigen::Quaterniond q(camera.cam_from_master.rotation);
      q.normalize();
      if (q.w() < 0.0) q.coeffs() = -q.coeffs();
      c["cam_from_rig_rotation"] = {q.w(), q.x(), q.y(), q.z()};
      const Eigen::Vector3d t = camera.cam_from_master.translation / 1000.0;
      c["cam_from_rig_translation"] = {t.x(), t.y(), t.z()};
    }
    c["camera_model_name"] = camera.exact_lens ? "OPENCV_FISHEYE" : "OPENCV";
    // COLMAP's pixel origin is the top-left pixel's corner.
    const std::span<const double> d = Coefficients(camera);
    c["camera_params"] = {p.fx(), p.fy(), p.cx() + 0.5, p.cy() + 0.5, d[0], d[1], d[2], d[3]};
    c["fit_rms_px"] = camera.fit.rms_px;
    c["fit_max_px"] = camera.fit.max_px;
    cameras.push_back(std::move(c));
  }
  nlohmann::json rigs = nlohmann::json::array();
  rigs.push_back({{"cameras", std::move(cameras)}});
  return std::vector<ExportFile>{{"rig_config.json", rigs.dump(2) + "\n"}};
}

Expected<std::vector<ExportFile>> FormatMrcal(const ExportRig& rig) {
  std::vector<ExportFile> files;
  for (const ExportCamera& camera : rig.cameras) {
    const PinholeCamera& p = camera.fit.camera;
    const Eigen::AngleAxisd aa(camera.cam_from_master.rotation);
    const Eigen::Vector3d r = aa.angle() * aa.axis();
    const Eigen::Vector3d& t = camera.cam_from_master.translation;
    const double rt[6] = {r.x(), r.y(), r.z(), t.x(), t.y(), t.z()};
    std::string text = "# rigcal calibration, " + FitLine(camera) + "\n";
    text += fmt::format(
        "# extrinsics are rt_cam_ref with the master ({}) as reference, translation in mm\n",
        CamName(rig.master));
    text += "{\n    'lensmodel':  'LENSMODEL_OPENCV8',\n";
    text += "    # intrinsics are fx,fy,cx,cy,k1,k2,p1,p2,k3,k4,k5,k6\n";
    text += "    'intrinsics': [" + NumList(p.params) + "],\n";
    text += "    'extrinsics': [" + NumList(rt) + "],\n";
    text += fmt::format("    'imagersize': [{}, {}],\n}}\n", camera.width, camera.height);
    files.push_back({CamName(camera.index) + ".cameramodel", std::move(text)});
  }
  return files;
}

// The files an export of `format` may leave in its folder.
bool IsExportFileName(ExportFormat format, const std::string& name) {
  static const std::regex ros(
      R"(cam[0-9]+\.yaml|extrinsics\.yaml|static_transforms\.launch|static_transforms\.launch\.xml)");
  static const std::regex mrcal(R"(cam[0-9]+\.cameramodel)");
  return std::regex_match(name, format == ExportFormat::kRos ? ros : mrcal);
}

}  // namespace

DistortionModel ExportDistortionModel(const ExportOptions& options) {
  switch (options.format) {
    case ExportFormat::kOpenCv:
      return options.opencv_rational ? DistortionModel::kRational8 : DistortionModel::kPlumbBob5;
    case ExportFormat::kRos:
      return DistortionModel::kPlumbBob5;
    case ExportFormat::kKalibr:
    case ExportFormat::kColmap:
      return DistortionModel::kRadTan4;
    case ExportFormat::kMrcal:
      return DistortionModel::kRational8;
  }
  return DistortionModel::kPlumbBob5;
}

bool HoldsLensExactly(ExportFormat format, LensModelId model) {
  switch (model) {
    case LensModelId::kKannalaBrandt:
      return format != ExportFormat::kMrcal;
    case LensModelId::kDoubleSphere:
      return format == ExportFormat::kKalibr;
    default:
      return false;
  }
}

namespace {

// A lens whose image holds rays past 90° off its axis over a tenth of it: no
// pinhole can carry it.
constexpr double kMaxUnrepresentableShare = 0.1;

std::string FormatsHolding(LensModelId model) {
  std::string names;
  for (const ExportFormat f : {ExportFormat::kOpenCv, ExportFormat::kRos, ExportFormat::kKalibr,
                               ExportFormat::kColmap, ExportFormat::kMrcal}) {
    if (HoldsLensExactly(f, model))
      names += (names.empty() ? "" : ", ") + std::string(ExportFormatName(f));
  }
  return names;
}

}  // namespace

namespace {

// Whether a point seen at a cell centre of `a`'s image (the coverage grid),
// at one of a few distances, lands in `b`'s image: the two views overlap.
bool SeesIntoImageOf(const ResultCamera& a, const ResultCamera& b) {
  const Rigid3d master_from_a{a.r, a.t_mm}, master_from_b{b.r, b.t_mm};
  if (!master_from_a.rotation.allFinite() || !master_from_b.rotation.allFinite()) return false;
  const ImageGeometry& ga = a.geometry;
  const ImageGeometry& gb = b.geometry;
  for (int r = 0; r < kCoverageRows; ++r) {
    for (int c = 0; c < kCoverageCols; ++c) {
      Eigen::Vector2d pixel;
      CellCentre(ga.width, ga.height, kCoverageCols, kCoverageRows, c, r, &pixel.x(), &pixel.y());
      Eigen::Vector3d ray;
      if (!UnprojectPixel(a.interior, ga, pixel, &ray)) continue;
      for (const double distance_mm : {1000.0, 2000.0, 5000.0, 20000.0}) {
        const Eigen::Vector3d x_master = master_from_a * (distance_mm * ray.normalized());
        Eigen::Vector2d in_b;
        if (!ProjectToPixel(b.interior, gb, master_from_b, x_master, &in_b)) continue;
        // A pinhole-like model also images points behind it (its image
        // space looks along -z); a fisheye's domain says for itself.
        const bool fisheye = b.interior.model == LensModelId::kKannalaBrandt ||
                             b.interior.model == LensModelId::kDoubleSphere;
        if (!fisheye && (master_from_b.Inverse() * x_master).z() >= 0.0) continue;
        if (in_b.x() >= -0.5 && in_b.x() <= gb.width - 0.5 && in_b.y() >= -0.5 &&
            in_b.y() <= gb.height - 0.5)
          return true;
      }
    }
  }
  return false;
}

}  // namespace

Expected<ExportRig> MakeExportRig(const CalibrationResult& result, DistortionModel model,
                                  const PinholeFitOptions& fit,
                                  std::optional<ExportFormat> format) {
  if (result.cameras.empty()) return MakeError("the calibration has no cameras");
  ExportRig rig;
  rig.master = result.master;
  std::set<int> indices;
  for (const ResultCamera& camera : result.cameras) {
    if (!indices.insert(camera.index).second) {
      return MakeError(fmt::format("camera {} appears twice", camera.index));
    }
    ExportCamera e;
    if (format && HoldsLensExactly(*format, camera.interior.model)) {
      const CameraInterior& q = camera.interior;
      e.exact_lens = q;
      e.fit.camera.model = model;
      for (int k = 0; k < 4; ++k) e.fit.camera.params[static_cast<size_t>(k)] = q[k];
      e.fit.termination = "EXACT";
      e.index = camera.index;
      e.width = camera.geometry.width;
      e.height = camera.geometry.height;
      e.cam_from_master = CvCamFromCvMaster(Rigid3d{camera.r, camera.t_mm});
      rig.cameras.push_back(std::move(e));
      continue;
    }
    // An opencv-rational camera goes to the formats that hold OpenCV's
    // rational model in it, exactly (ROS rational_polynomial, the opencv
    // YAML's 8 coefficients).
    const DistortionModel camera_model =
        camera.interior.model == LensModelId::kOpenCvRational &&
                (format == ExportFormat::kRos || format == ExportFormat::kOpenCv)
            ? DistortionModel::kRational8
            : model;
    auto fitted = FitPinhole(camera.interior, camera.geometry, camera_model, fit);
    if (!fitted.ok()) return MakeError(fmt::format("camera {}: {}", camera.index, fitted.error()));
    const int checked = fitted->points + fitted->folded_points;
    if (!MeasuresImagePlane(camera.interior.model) && checked > 0 &&
        fitted->folded_points > kMaxUnrepresentableShare * checked) {
      const std::string holding = FormatsHolding(camera.interior.model);
      return MakeError(fmt::format(
          "camera {}: its {} lens images rays that no pinhole model holds (past 90° off the "
          "axis) over {:.0f} % of the image; {}",
          camera.index, LensModelName(camera.interior.model),
          100.0 * fitted->folded_points / checked,
          holding.empty() ? std::string("no export format holds it")
                          : "export it as " + holding + ", which hold the model exactly"));
    }
    for (double v : fitted->camera.params) {
      if (!std::isfinite(v)) {
        return MakeError(fmt::format("camera {}: the pinhole fit diverged", camera.index));
      }
    }
    e.index = camera.index;
    e.width = camera.geometry.width;
    e.height = camera.geometry.height;
    e.fit = *fitted;
    e.cam_from_master = CvCamFromCvMaster(Rigid3d{camera.r, camera.t_mm});
    rig.cameras.push_back(std::move(e));
  }
  if (!indices.count(result.master)) {
    return MakeError(fmt::format("master {} is not one of the cameras", result.master));
  }
  std::sort(rig.cameras.begin(), rig.cameras.end(),
            [](const ExportCamera& a, const ExportCamera& b) { return a.index < b.index; });
  for (const ResultCamera& a : result.cameras) {
    for (const ResultCamera& b : result.cameras) {
      if (a.index >= b.index || !(SeesIntoImageOf(a, b) || SeesIntoImageOf(b, a))) continue;
      for (ExportCamera& e : rig.cameras) {
        if (e.index == a.index) e.overlaps.push_back(b.index);
        if (e.index == b.index) e.overlaps.push_back(a.index);
      }
    }
  }
  for (ExportCamera& e : rig.cameras) std::sort(e.overlaps.begin(), e.overlaps.end());
  return rig;
}

Expected<std::vector<ExportFile>> FormatExport(const ExportRig& rig, ExportFormat format) {
  switch (format) {
    case ExportFormat::kOpenCv:
      return FormatOpenCv(rig);
    case ExportFormat::kRos:
      return FormatRos(rig);
    case ExportFormat::kKalibr:
      return FormatKalibr(rig);
    case ExportFormat::kColmap:
      return FormatColmap(rig);
    case ExportFormat::kMrcal:
      return FormatMrcal(rig);
  }
  return MakeError("unknown export format");
}

Expected<fs::path> WriteExport(const fs::path& out, ExportFormat format,
                               const std::vector<ExportFile>& files) {
  std::error_code ec;
  if (!IsDirectoryExport(format)) {
    if (files.size() != 1) return MakeError("export: one file expected");
    fs::path path = out;
    if (!out.has_filename() || fs::is_directory(out, ec)) path = out / DefaultExportName(format);
    if (Status s = WriteFileAtomically(path, files[0].text); !s.ok()) return s.failure();
    return path;
  }
  fs::path dir = out;
  if (!dir.has_filename()) dir = dir.parent_path();
  if (dir.empty()) return MakeError("export: no output folder given");
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) {
      return MakeError(dir.string() + ": exists and is not a folder; not replacing it");
    }
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      const std::string name = entry.path().filename().string();
      if (!entry.is_regular_file() || !IsExportFileName(format, name)) {
        return MakeError(
            fmt::format("{}: holds '{}', which a {} export does not write; not "
                        "replacing the folder",
                        dir.string(), name, ExportFormatName(format)));
      }
    }
  }
  std::vector<NamedBytes> named;
  for (const ExportFile& f : files) {
    named.push_back({f.name, std::as_bytes(std::span(f.text.data(), f.text.size()))});
  }
  const fs::path parent = dir.has_parent_path() ? dir.parent_path() : fs::path(".");
  if (Status s = ReplaceDirectoryAtomically(parent, dir.filename().string(), named); !s.ok()) {
    return s.failure();
  }
  return dir;
}

Expected<ExportRig> ExportCalibration(const CalibrationResult& result, const ExportOptions& options,
                                      const fs::path& out) {
  auto rig = MakeExportRig(result, ExportDistortionModel(options), options.fit, options.format);
  if (!rig.ok()) return rig;
  auto files = FormatExport(*rig, options.format);
  if (!files.ok()) return files.failure();
  auto written = WriteExport(out, options.format, *files);
  if (!written.ok()) return written.failure();
  return rig;
}

std::vector<std::string> ExportFitWarnings(const ExportRig& rig, ExportFormat format) {
  std::vector<std::string> warnings;
  for (const ExportCamera& camera : rig.cameras) {
    if (camera.fit.max_px > kFitWarningPx) {
      warnings.push_back(
          fmt::format("cam{}: the {} model fits rigcal's to {:.3f} px at worst (more than {} px)",
                      camera.index, ExportFormatName(format), camera.fit.max_px, kFitWarningPx));
    }
    if (camera.fit.folded_points > 0) {
      warnings.push_back(
          fmt::format("cam{}: rigcal's distortion folds the image over at {} of the checked "
                      "pixels; the fit leaves them out",
                      camera.index, camera.fit.folded_points));
    }
  }
  return warnings;
}

Expected<std::vector<PreparedExport>> PrepareExports(const CalibrationResult& result,
                                                     const std::vector<ExportFormat>& formats) {
  std::vector<PreparedExport> prepared;
  for (const ExportFormat format : formats) {
    ExportOptions options;
    options.format = format;
    auto rig = MakeExportRig(result, ExportDistortionModel(options), options.fit, format);
    if (!rig.ok()) {
      return MakeError(fmt::format("{} export: {}", ExportFormatName(format), rig.error()));
    }
    auto files = FormatExport(*rig, format);
    if (!files.ok()) {
      return MakeError(fmt::format("{} export: {}", ExportFormatName(format), files.error()));
    }
    prepared.push_back(PreparedExport{format, std::move(*rig), std::move(*files)});
  }
  return prepared;
}

Expected<std::vector<fs::path>> WriteExportsBeside(const fs::path& result_path,
                                                   const std::vector<PreparedExport>& exports) {
  const fs::path dir = result_path.has_parent_path() ? result_path.parent_path() : fs::path(".");
  std::vector<fs::path> written;
  for (const PreparedExport& e : exports) {
    auto path = WriteExport(dir / DefaultExportName(e.format), e.format, e.files);
    if (!path.ok()) {
      return MakeError(fmt::format("{} export beside {}: {}", ExportFormatName(e.format),
                                   result_path.string(), path.error()));
    }
    written.push_back(std::move(*path));
  }
  return written;
}

}  // namespace rigcal
