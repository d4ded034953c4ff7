#pragma once
// An unsurveyed room from a simulated one (docs/formats.md, "Unsurveyed
// fields"): the field's designed grid becomes the nominal field file (plane
// rows, no coordinates in space), and the markers as they actually hang
// move off it, each by sigma_in_mm within its plane and sigma_across_mm
// across it ("placed by hand"); the scene's true image points are projected
// again through the moved markers. A scale bar: the distance between the two
// coded markers of the first plane farthest apart, as measured (truth plus
// bar_sigma_mm).
//
// Plane frames: the simulator's plane with X along its u, Z its normal
// (towards the room), Y = Z × X; its points' nominal (u_mm, v_mm) are
// (x, -y) in that frame, as the field file's convention says.

#include <cstdint>
#include <vector>

#include "calib/field/field.h"
#include "calib/model/rigid3.h"
#include "calib/sim/scene.h"
#include "util/expected.h"

namespace rigcal {

struct UnsurveyedOptions {
  double sigma_in_mm = 3.0;      // markers placed by hand: their offset within the plane
  double sigma_across_mm = 1.5;  // and across it
  bool scale_bar = true;
  double bar_sigma_mm = 0.05;
  uint64_t seed = 1;

  Status Validate() const;
};

struct UnsurveyedRoom {
  Field nominal;                          // the field file a user would write
  std::vector<Rigid3d> world_from_plane;  // the simulator's world from each plane's frame
};

// Moves the markers of scene->field.truth and reprojects scene->observations
// (image points the moved markers leave the image or the model's domain are
// dropped); the nominal field in the order of the scene's planes.
Expected<UnsurveyedRoom> MakeUnsurveyedRoom(SyntheticScene* scene,
                                            const UnsurveyedOptions& options);

}  // namespace rigcal
