// SPDX-License-Identifier: Apache-2.0
#pragma once
// Hard single views for the decoder: cameras anywhere in a room-sized field
// (three walls and a floor), at 0-70° incidence to the plane they aim at,
// rolled anywhere in 0-360°, 0.8-4 m away, with 60-100° lenses; rendered
// with an illumination gradient and vignetting and passed through JPEG at
// quality 85. The field has gaps and a door, a wall whose markers are off
// the lattice, and four gross errors between the wall and its field file:
//
//  - a pair of coded markers swapped: the wall has each where the file has
//    the other;
//  - a coded marker printed with another marker's internal code;
//  - a marker of the field file that is missing from the wall;
//  - a printed marker that the field file lacks.
//
// The views are drawn from the seed: most aim at random points of random
// planes, some at plane folds (two or three planes in one image), some from
// close by (one to three coded markers in view), some at each gross error.
//
//   auto scene = rigcal::MakeHardViews({}, /*seed=*/3);
//   for (size_t i = 0; i < scene->views.size(); ++i) {
//     auto image = rigcal::RenderHardView(*scene, i);   // 8-bit grey
//     ... DetectMarkers(*image, scene->field_file) ...
//   }
//
// The truth is what is printed where: `field.truth` (exact positions, the
// printed internal codes). A label is right when the truth marker at the
// detection has that external code; the field file is what a user would
// have measured and typed.

#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "calib/field/field.h"
#include "calib/model/rigid3.h"
#include "calib/sim/field_generator.h"
#include "calib/sim/renderer.h"
#include "calib/sim/rig_generator.h"
#include "util/expected.h"

namespace rigcal {

struct HardViewsOptions {
  int num_views = 40;
  ImageGeometry geometry{1920, 1080, 0.0025};
  double min_hfov_deg = 60.0, max_hfov_deg = 100.0;
  double max_incidence_deg = 70.0;  // at the plane point a view aims at
  double min_distance_mm = 800.0, max_distance_mm = 4000.0;
  double coded_radius_mm = 60.0;  // R
  double common_side_mm = 80.0;   // S
  int jpeg_quality = 85;          // 0: no JPEG round trip

  Status Validate() const;
};

enum class HardViewKind { kAnywhere, kFold, kClose, kGrossError };

std::string_view HardViewKindName(HardViewKind kind);

struct HardView {
  HardViewKind kind = HardViewKind::kAnywhere;
  SimCamera camera;  // geometry and interior; the mounting fields are unused
  Rigid3d world_from_cam;
  RenderOptions render;
  uint64_t render_seed = 0;
  // The plane point aimed at, and the view's figures there.
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  std::string target_plane;
  double incidence_deg = 0.0;
  double distance_mm = 0.0;
  double roll_deg = 0.0;
  double hfov_deg = 0.0;
};

// The gross errors, by external code of the printed positions.
struct HardViewsErrors {
  uint16_t swapped_a = 0,
           swapped_b = 0;   // coded; the file has each one's internal code at the other
  uint16_t misprinted = 0;  // coded; printed with another marker's internal code
  int misprinted_as = -1;   // the internal code printed there
  uint16_t missing = 0;     // common; in the file, not on the wall
  uint16_t unlisted = 0;    // common; on the wall, not in the file
};

struct HardViewsScene {
  HardViewsOptions options;
  SimField field;    // truth = what is printed where (with `unlisted`, without `missing`)
  Field field_file;  // what field.csv says: survey noise plus the gross errors
  HardViewsErrors errors;
  std::vector<HardView> views;
};

// Every view holds at least one readable coded marker other than the gross
// errors' (without one no decoder could label anything in it).
Expected<HardViewsScene> MakeHardViews(const HardViewsOptions& options, uint64_t seed);

// Whether `marker` (of the printed field) is big enough in `view` to be
// read: code dots (0.18 R) at least 5 px across in every direction, or
// cross bars (0.05 S) at least 2.5 px wide.
bool MarkerReadable(const HardView& view, const FieldMarker& marker, double coded_radius_mm,
                    double common_side_mm);

// The view's image, CV_8UC1, after the JPEG round trip. Deterministic.
Expected<cv::Mat> RenderHardView(const HardViewsScene& scene, size_t view);

}  // namespace rigcal
