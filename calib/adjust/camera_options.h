// SPDX-License-Identifier: Apache-2.0
#pragma once
// Per-camera choices of a calibration as a user writes them, on the command
// line (`--model`, `--fix`) and in rigcald.conf: one parser for both.
//
//   lens model:  "kannala-brandt" (every camera) or "3:double-sphere"
//                (camera 3); the names of lens_models.h.
//   fixed:       "b1,b2" (those parameters of every camera) or "3:k2,p1"
//                (camera 3); names of each camera's own lens model.

#include <string>
#include <vector>

#include "calib/adjust/calibrate.h"
#include "util/expected.h"

namespace rigcal {

// Applies one lens-model choice to options->lens_models (grown to
// num_cameras). Errors name the text and what is wrong.
Status ParseLensModelChoice(const std::string& text, int num_cameras, CalibrateOptions* options);

// Applies one choice of parameters held fixed to options->adjustment, by the
// names of each camera's lens model in options->lens_models (choose the
// models first). A name every camera must have, for the all-camera form.
Status ParseFixedInterior(const std::string& text, int num_cameras, CalibrateOptions* options);

}  // namespace rigcal
