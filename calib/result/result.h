// SPDX-License-Identifier: Apache-2.0
#pragma once
// The calibration result file of docs/formats.md ("rigcal.calibration/1"):
// exactly its keys, with their units and frames (docs/camera-model.md), plus free
// extra fields kept as JSON ("extra" objects are merged into the object they
// belong to on writing and collected from unknown keys on reading).
//
// Written atomically (WriteFileAtomically): a reader sees the old file or
// the whole new one. The reader rejects a file that breaks the format, or
// holds values no calibration has (no camera, a master that is none of them,
// f <= 0, a rotation that is not one, a negative sigma or count), with one
// line naming the file, the key and the value; the writer writes only what
// the reader takes.

#include <Eigen/Core>
#include <array>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/model/camera_model.h"
#include "util/expected.h"

namespace rigcal {

inline constexpr std::string_view kCalibrationFormat = "rigcal.calibration/1";

struct ResultSpread {
  int epochs = 0;
  Eigen::Vector3d t_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d phi_omega_kappa_deg = Eigen::Vector3d::Zero();
};

struct ResultCamera {
  int index = 0;
  ImageGeometry geometry;
  CameraInterior interior;
  // In the lens model's order (interior.model); NaN = unknown (null in JSON).
  std::array<double, kMaxInteriorParams> interior_sigma{};
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();  // master_from_cam rotation R_i
  Eigen::Vector3d t_mm = Eigen::Vector3d::Zero();   // T_i
  Eigen::Vector3d phi_omega_kappa_deg = Eigen::Vector3d::Zero();
  std::optional<ResultSpread> spread;  // method A: spread over epochs
  double rms_x_px = 0.0, rms_y_px = 0.0, rms_xy_px = 0.0;
  int observations = 0;
  nlohmann::json extra = nlohmann::json::object();
};

struct ResultAdjustment {
  int observations = 0;
  int unknowns = 0;
  int dof = 0;
  double sigma0_px = 0.0;
  int iterations = 0;
  int rejected = 0;
  // Among them `termination`, the solver's outcome: a string, checked on
  // reading when present ("CONVERGENCE", or Ceres's type and message).
  nlohmann::json extra = nlohmann::json::object();
};

struct ResultCheckPoints {
  int count = 0;
  Eigen::Vector3d rms_mm = Eigen::Vector3d::Zero();  // X, Y, Z
  nlohmann::json extra = nlohmann::json::object();
};

struct CalibrationResult {
  std::string method = "rig";  // "rig" (method B) or "single" (method A)
  int master = 0;
  std::vector<ResultCamera> cameras;
  ResultAdjustment adjustment;
  ResultCheckPoints check_points;
  nlohmann::json extra = nlohmann::json::object();

  // The camera of index `index`, or null.
  const ResultCamera* FindCamera(int index) const;
};

nlohmann::json CalibrationResultToJson(const CalibrationResult& result);
// `source` names the file in error messages ("result.json: cameras[2].interior.f: ...").
Expected<CalibrationResult> CalibrationResultFromJson(const nlohmann::json& json,
                                                      const std::string& source);

// Whether `result`, written, is a file that CalibrationResultFromJson takes
// (the error is the reader's, naming `source`, the key and the value).
Status CheckCalibrationResult(const CalibrationResult& result, const std::string& source);
// Refuses (writing nothing) what CheckCalibrationResult refuses.
Status WriteCalibrationResult(const std::filesystem::path& path, const CalibrationResult& result);
Expected<CalibrationResult> ReadCalibrationResult(const std::filesystem::path& path);

}  // namespace rigcal
