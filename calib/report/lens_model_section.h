// SPDX-License-Identifier: Apache-2.0
#pragma once
// The report's section of a lens-model comparison (`rigcal calibrate
// --compare-models`, result.json's `model_comparison`): per camera, the model
// picked and why, a figure of each model's residual RMS by distance from the
// principal point, and the table of σ, RMS and RMS per distance band. Keys
// are read with their types checked (json_values.h).

#include <nlohmann/json.hpp>
#include <string>

namespace rigcal {

// `<section id="lens-models">...</section>`.
std::string LensModelSection(const nlohmann::json& comparison);

}  // namespace rigcal
