// SPDX-License-Identifier: Apache-2.0
#pragma once
// A calibration result against the truth of a simulation (`truth.json`,
// "rigcal.sim-truth/1", written by `rigcal simulate` and `rigcal demo`):
// every adjusted parameter's error (estimate - truth) against its sigma, so
// that a newcomer sees the sigmas mean what they say.
//
// Compared per camera: the nine interior parameters (docs/camera-model.md units)
// and, for the slaves, the relative orientation T (mm) and phi, omega, kappa
// (degrees) to the master, against the result's relative_sigma (method B)
// or spread over epochs (method A). Parameters held fixed (sigma 0) and the
// master's identity are left out.

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/result/result.h"
#include "util/expected.h"

namespace rigcal {

struct ParameterError {
  int camera = 0;
  std::string name;  // "f", "k1", ..., "Tx", "Ty", "Tz", "phi", "omega", "kappa"
  double estimate = 0.0;
  double truth = 0.0;
  double sigma = 0.0;  // > 0
  double error() const { return estimate - truth; }
  double z() const { return error() / sigma; }  // normalised error
};

struct TruthComparison {
  std::string relative_sigma_kind;  // "sigma" (method B) or "spread" (method A)
  std::vector<ParameterError> parameters;

  // Parameters with |z| <= k.
  int Within(double k) const;
  const ParameterError* Largest() const;  // largest |z|; nullptr when empty
};

// `truth` is the parsed truth file; `source` names it in errors, which read
// "<source>: <key>: <what is wrong>". Fails when the cameras do not match.
Expected<TruthComparison> CompareWithTruth(const CalibrationResult& result,
                                           const nlohmann::json& truth, const std::string& source);

// An estimated field (result.json's `field`, an unsurveyed field's
// self-calibration) against where its markers truly are. The estimate is in
// the object frame of its first plane, the truth in the simulator's world:
// the 7-parameter similarity that maps one onto the other best (Umeyama)
// is removed first, and what it leaves is the shape's error, which the
// stated σ (of the field's shape, free network) describe.
struct FieldComparison {
  size_t points = 0;
  double rms_mm = 0.0;      // 3-D error RMS after the similarity
  double largest_mm = 0.0;  // largest 3-D error after it
  // RMS of each axis's error over its stated σ (in the estimate's axes and
  // scale); NaN when no point has a σ.
  double error_over_sigma_rms = std::numeric_limits<double>::quiet_NaN();
  double scale_ppm = 0.0;  // the estimate's scale off the truth's (similarity scale - 1)
  double scale_sigma_ppm = std::numeric_limits<double>::quiet_NaN();  // as the result states it
};

struct EstimatedPoint {
  Eigen::Vector3d xyz_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d sigma_mm = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
};

// Points by code; those without a true position are left out. Fails with
// fewer than 4 in common.
Expected<FieldComparison> CompareFieldPoints(const std::map<uint16_t, EstimatedPoint>& estimated,
                                             const std::map<uint16_t, Eigen::Vector3d>& truth);

// The `field` block of a result (nullopt when it has none) against the true
// positions; `source` names the result in errors.
Expected<std::optional<FieldComparison>> CompareResultField(
    const CalibrationResult& result, const std::map<uint16_t, Eigen::Vector3d>& truth,
    const std::string& source);

std::string FormatFieldComparison(const FieldComparison& comparison);

// A table, at most 80 columns wide, and the share within 1, 2 and 3 sigma
// beside what a normal distribution gives.
std::string FormatTruthComparison(const TruthComparison& comparison);

}  // namespace rigcal
