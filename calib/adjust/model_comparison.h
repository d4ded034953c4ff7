// SPDX-License-Identifier: Apache-2.0
#pragma once
// Which lens model fits (`rigcal calibrate --compare-models`): the same
// observations adjusted once per candidate model (every camera in that
// model, method and options as given), and per camera its a-posteriori σ
// and its residual RMS by distance from the principal point, from which a
// model is picked per camera.
//
// Distance bands: the distance of an image point from the camera's principal
// point as a share of the image's half diagonal, in kNumRadiusBands equal
// bands (the last one open, for the corners of a wide image).
//
// The pick, per camera: among the models whose adjustment succeeded, the
// best σ and the best RMS in the outermost band that has points; the model
// with the fewest parameters whose σ is within kSigmaTolerance of the best
// (relative, or kSigmaFloorPx absolute) and whose outer RMS is within the
// same of the best outer RMS. Fewer parameters win a tie because a model
// that fits no better only adds correlations and freedom where the
// observations are thin.

#include <array>
#include <string>
#include <vector>

#include "calib/adjust/calibrate.h"
#include "calib/observations/observations.h"
#include "util/expected.h"

namespace rigcal {

inline constexpr int kNumRadiusBands = 4;
inline constexpr double kSigmaTolerance = 0.05;
inline constexpr double kSigmaFloorPx = 0.003;

struct CameraModelFit {
  double sigma_px = 0.0;  // the camera's a-posteriori σ of an image coordinate
  double rms_px = 0.0;    // of its residuals, in use (weight > 0)
  // RMS per distance band (px, sqrt(mean vx² + vy²)) and its point count;
  // NaN where a band has no point.
  std::array<double, kNumRadiusBands> band_rms_px{};
  std::array<int, kNumRadiusBands> band_points{};
  int observations = 0;
};

struct ModelFit {
  LensModelId model = LensModelId::kFraser;
  bool ok = false;
  std::string error;  // why the adjustment failed, when !ok
  double sigma0_px = 0.0;
  std::string termination;
  std::vector<CameraModelFit> cameras;  // [camera]
};

struct ModelComparison {
  std::vector<ModelFit> fits;        // in the order asked
  std::vector<LensModelId> chosen;   // [camera]
  std::vector<std::string> reasons;  // [camera], one sentence each
  // The table of `rigcal calibrate --compare-models` (100 columns at most).
  std::string Format() const;
};

// Fails only when no model could be adjusted at all; a model that fails is
// listed with its error.
Expected<ModelComparison> CompareLensModels(const CalibrationData& data,
                                            const CalibrateOptions& options,
                                            const std::vector<LensModelId>& models);

// One warning per camera whose residuals are systematic across its image:
// the image cut into kResidualCells x kResidualCells cells, the RMS of the
// cells' mean residual vectors (cells of kMinCellPoints points or more)
// above kSystematicShare of the camera's residual RMS, and that RMS above
// kSystematicFloorPx. Noise alone leaves a cell's mean at 1/√n of it (0.22
// at 20 points); a lens model that cannot follow the lens leaves its error
// in every cell, at the size of the residuals themselves (fraser on a 120°
// lens: about 0.9). The warning names the figures and the comparison to
// run.
inline constexpr int kResidualCells = 6;
inline constexpr int kMinCellPoints = 20;
inline constexpr double kSystematicShare = 0.5;
inline constexpr double kSystematicFloorPx = 0.1;
std::vector<std::string> SystematicResidualWarnings(const CalibrationData& data,
                                                    const AdjustmentResult& result);

// "fraser,opencv,kannala-brandt" -> the models; errors name the bad name.
Expected<std::vector<LensModelId>> ParseLensModelList(const std::string& text);

}  // namespace rigcal
