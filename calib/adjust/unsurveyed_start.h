// SPDX-License-Identifier: Apache-2.0
#pragma once
// Provisional object coordinates for an unsurveyed field (docs/formats.md,
// "Unsurveyed fields"), so that the initialisation (initialise.h) can start
// from them as from a survey:
//  1. every image's points on each plane (6 or more, not on one line): the
//     plane-to-image homography; each camera's pinhole interior from its
//     homographies (Zhang's closed form), every plane equally;
//  2. each of those views resected against the plane's nominal points
//     (plane_from_cam);
//  3. a graph of planes and images joined through those views (MC-Calib's
//     board graph), grown from planes[0], whose frame is the object frame:
//     a placed plane places the images that see it, a placed image the
//     planes it sees, the best-seen view first; where that stops, the
//     cameras' relative orientations from the epochs in which both are
//     placed place the other images of those epochs;
//  4. every plane point at its plane's pose times its nominal position;
//     every free coded marker by intersection of its rays from the placed
//     images (two at least, 2° apart).
//
// A plane never seen in a view of 6 points, or that the graph cannot reach,
// fails in one line naming it; a free coded marker seen in fewer than two
// placed images is left out with a warning.

#include <string>
#include <vector>

#include "calib/model/rigid3.h"
#include "calib/observations/observations.h"
#include "util/expected.h"

namespace rigcal {

struct ProvisionalField {
  CalibrationData data;                   // `data` with every unknown position started
  std::vector<Rigid3d> world_from_plane;  // per plane; planes[0] the identity
  std::vector<std::string> warnings;
};

Expected<ProvisionalField> StartUnsurveyedField(const CalibrationData& data);

}  // namespace rigcal
