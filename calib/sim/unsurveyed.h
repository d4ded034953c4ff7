// SPDX-License-Identifier: Apache-2.0
#pragma once
// An unsurveyed room from a simulated one (docs/formats.md, "Unsurveyed
// fields"): the field's designed grid becomes the nominal field file (plane
// rows, no coordinates in space), and the markers as they actually hang
// move off it. Placed by hand, each marker with its sheet moves by
// sigma_in_mm within its plane, sigma_across_mm across it and turns by
// sigma_turn_deg; printed on sheets, the grid's cells are grouped into
// sheets of sheet_columns × sheet_rows and each sheet moves and turns as a
// whole (its markers exact within it). The planes' cells carry the
// placement, so that the renderer paints every marker where it hangs, and
// the scene's true image points are projected again through the moved
// markers. A scale bar: the distance between the two coded markers of the
// first plane farthest apart, as measured (truth plus bar_sigma_mm).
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

enum class Placement { kByHand, kPrintedSheets };

struct UnsurveyedOptions {
  Placement placement = Placement::kByHand;
  double sigma_in_mm = 3.0;               // each marker's (sheet's) offset within its plane
  double sigma_across_mm = 1.5;           // and across it
  double sigma_turn_deg = 1.0;            // each marker's (sheet's) turn about the plane's normal
  int sheet_columns = 2, sheet_rows = 2;  // kPrintedSheets: grid cells per sheet
  bool scale_bar = true;
  double bar_sigma_mm = 0.05;
  uint64_t seed = 1;

  Status Validate() const;
};

struct UnsurveyedRoom {
  Field nominal;                          // the field file a user would write
  std::vector<Rigid3d> world_from_plane;  // the simulator's world from each plane's frame
};

// Moves the markers of scene->field.truth (and the cells of its planes) and
// reprojects scene->observations (image points the moved markers leave the
// image or the model's domain are dropped); scene->field.surveyed becomes the
// nominal field, in the order of the scene's planes. The sigmas the nominal
// field states are what the user knows: sigma_in_mm by hand; on sheets, also
// what the turn moves a sheet's corner marker.
Expected<UnsurveyedRoom> MakeUnsurveyedRoom(SyntheticScene* scene,
                                            const UnsurveyedOptions& options);

// Walls at angles nobody measured: each fold of `field` turned by a normal
// draw of sigma_deg (the nominal field has no angles, so only the renders
// and the truth see it).
void TurnWallFolds(FieldOptions* field, double sigma_deg, uint64_t seed);

}  // namespace rigcal
