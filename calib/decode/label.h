// SPDX-License-Identifier: Apache-2.0
#pragma once
// Stage 3 of the detector: external codes for the measured markers
// (docs/markers.md, "External codes" and "Decoding" 4-5).

#include <opencv2/core/types.hpp>
#include <vector>

#include "calib/decode/detections.h"
#include "calib/decode/markers.h"

namespace rigcal::decode {

// Sorts `found` into labelled, unlabelled and rejected markers. Every label
// given is an external code of `field`, of the same kind (and, for a coded
// marker, the same internal code) as the marker it is given to.
ImageDetections LabelMarkers(const std::vector<MeasuredMarker>& found, const Field& field,
                             const DecodeOptions& options, cv::Size image_size);

}  // namespace rigcal::decode
