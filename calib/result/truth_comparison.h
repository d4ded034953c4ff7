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

#include <nlohmann/json.hpp>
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

// A table, at most 80 columns wide, and the share within 1, 2 and 3 sigma
// beside what a normal distribution gives.
std::string FormatTruthComparison(const TruthComparison& comparison);

}  // namespace rigcal
