// SPDX-License-Identifier: Apache-2.0
#pragma once
// What the calibration report needs beyond result.json, kept by `rigcal
// calibrate` in a sidecar beside the result (docs/formats.md, "Calibration
// report"): `<result>.residuals.json` for `<result>.json`, format
// "rigcal.residuals/1":
//
//   { "format": "rigcal.residuals/1", "planar_target": false,
//     "result": { "observations": n, "unknowns": h, "sigma0_px": σ0 },
//     "epochs": [ { "id": "e0000", "batch": "s1",
//                   "world_from_master": { "R": [[..]], "Xs_mm": [..] } } ],   (method B)
//     "shots":  [ { "epoch": 0, "camera": 3, "image": "s1/e0000/cam3.jpg",
//                   "world_from_cam": { "R": [[..]], "Xs_mm": [..] } } ],
//     "observations": { "columns": ["epoch", "camera", "code", "col", "row",
//                                   "vx_px", "vy_px", "weight"],
//                       "rows": [ [0, 3, "0A03", 812.43, 377.91, 0.0123, -0.0051, 1] ] },
//     "cameras": [ { "index": 0, "covariance": [[(n+6) x (n+6)]] } ],
//     "control_points": [ { "code": "0A03", "mm": [X, Y, Z] } ],
//     "check_codes": ["0B07"] }
//
// Observations: every image point of the adjustment, rejected ones included
// (weight 0; below 1 down-weighted). (vx, vy) = projected - measured in
// pixel (col, row). `epoch` indexes `epochs`. Poses are world_from_cam
// (docs/camera-model.md's R and projection centre Xs, object space mm; for a
// board the board frame of that epoch). `covariance` is σ0²·Q of the
// camera's interior (its lens model's n parameters in their order, 9 for
// fraser) then its relative orientation master_from_cam (angle-axis rad, T
// mm), null without it.
// `result` repeats result.json's adjustment figures, so a reader can tell a
// sidecar that belongs to another result (BelongsTo).

#include <Eigen/Core>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/adjust/calibrate.h"
#include "calib/model/rigid3.h"
#include "calib/result/result.h"
#include "util/expected.h"

namespace rigcal {

inline constexpr std::string_view kResidualsFormat = "rigcal.residuals/1";

// (n + 6) x (n + 6), n the camera's interior parameters.
using ParameterCovariance = Eigen::MatrixXd;

struct ResidualObservation {
  int epoch = 0;
  int camera = 0;
  std::string code;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  Eigen::Vector2d residual_px = Eigen::Vector2d::Zero();  // NaN where it does not project
  double weight = 1.0;
};

struct ResidualEpoch {
  std::string id;
  std::string batch;
  std::optional<Rigid3d> world_from_master;
};

struct ResidualShot {
  int epoch = 0;
  int camera = 0;
  std::string image;
  Rigid3d world_from_cam;
};

struct ResidualsData {
  bool planar_target = false;
  // The adjustment's n, h and σ0, as in result.json.
  int result_observations = -1, result_unknowns = -1;
  double result_sigma0_px = std::numeric_limits<double>::quiet_NaN();
  std::vector<ResidualEpoch> epochs;
  std::vector<ResidualShot> shots;
  std::vector<ResidualObservation> observations;
  std::vector<std::optional<ParameterCovariance>> covariance;  // [camera]
  std::vector<std::pair<std::string, Eigen::Vector3d>> control_points;
  std::vector<std::string> check_codes;
};

// From the calibration's input and outcome.
ResidualsData MakeResiduals(const CalibrationData& data, const CalibrationReport& report);

// True when the sidecar was written with `result` (same n, h and σ0).
bool BelongsTo(const ResidualsData& residuals, const CalibrationResult& result);

nlohmann::json ResidualsToJson(const ResidualsData& residuals);
Expected<ResidualsData> ResidualsFromJson(const nlohmann::json& json, const std::string& source);

// "out/result.json" -> "out/result.residuals.json".
std::filesystem::path ResidualsPathFor(const std::filesystem::path& result);

// Written atomically, as the result is.
Status WriteResiduals(const std::filesystem::path& path, const ResidualsData& residuals);
Expected<ResidualsData> ReadResiduals(const std::filesystem::path& path);

}  // namespace rigcal
