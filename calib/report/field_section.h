// SPDX-License-Identifier: Apache-2.0
#pragma once
// The report's section of a self-calibrated field (result.json's `field`,
// docs/formats.md "Unsurveyed fields"): the points from above, coloured by
// their σ and by how far each marker sits from where it was meant to be;
// the planes with their flatness; the distances with their residuals; the
// markers farthest from their nominal places; the nominal positions'
// variance components. Every key is read with its type checked: a field
// block written by another tool, or cut short, leaves out what it lacks.

#include <nlohmann/json.hpp>
#include <string>

namespace rigcal {

// `<section id="field">...</section>`.
std::string FieldSection(const nlohmann::json& field);

}  // namespace rigcal
