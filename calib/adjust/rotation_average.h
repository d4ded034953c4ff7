// SPDX-License-Identifier: Apache-2.0
#pragma once
// Averages of rotations and rigid transforms, for starting the rig from the
// per-epoch resections and for method A's mean relative orientation.

#include <Eigen/Core>
#include <vector>

#include "calib/model/rigid3.h"

namespace rigcal {

// The geodesic L1 mean (Weiszfeld iterations in the tangent space, started
// from the chordal L2 mean): robust to a few rotations that are far off.
Eigen::Matrix3d AverageRotations(const std::vector<Eigen::Matrix3d>& rotations);

// Rotation by the mean above, translation by the component-wise median.
Rigid3d AverageRigid(const std::vector<Rigid3d>& transforms);

// Angle between two rotations, radians.
double RotationAngleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

}  // namespace rigcal
