// SPDX-License-Identifier: Apache-2.0
#pragma once
// Rings of simulated cameras in each lens model, as result.json holds them.

#include <string>

#include "calib/model/lens_models.h"
#include "tests/calib/export/export_test_support.h"

namespace rigcal::testing {

// A ring of 4 cameras of lens model `model` (its simulated lens of the
// kind: barrel webcams, 120 deg wide angles, fisheyes) at 640x480.
inline CalibrationResult ApplyRing(LensModelId model) {
  RigOptions options;
  options.num_cameras = 4;
  options.geometry = {640, 480, 0.006};
  options.interior.model = model;
  const bool fisheye = model == LensModelId::kKannalaBrandt || model == LensModelId::kDoubleSphere;
  options.interior.hfov_deg =
      fisheye ? 150.0 : (model == LensModelId::kOpenCvRational ? 110.0 : 70.0);
  return RingResult(options, 7);
}

inline std::string ModelName(LensModelId id) { return std::string(LensModelName(id)); }

}  // namespace rigcal::testing
