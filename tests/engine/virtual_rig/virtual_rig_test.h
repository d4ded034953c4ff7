// SPDX-License-Identifier: Apache-2.0
#pragma once
// A small virtual rig for fast tests: three ring cameras at quarter
// resolution (same field of view), two poses, virtual time.

#include "engine/virtual_rig/virtual_rig.h"

namespace rigcal::engine::testing {

inline VirtualRigOptions SmallVirtualRig(int cameras = 3, int poses = 2) {
  VirtualRigOptions options = DefaultVirtualRig();
  options.scene.rig.num_cameras = cameras;
  options.scene.rig.geometry = {480, 270, 0.01};
  options.max_poses = poses;
  options.clock = capture::MockV4l2Io::Clock::kVirtual;
  return options;
}

}  // namespace rigcal::engine::testing
