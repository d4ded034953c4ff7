// SPDX-License-Identifier: Apache-2.0
#include "calib/sim/board_scene.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "calib/model/lens_models.h"

namespace rigcal {
namespace {

// A stereo pair 120 mm apart at 640x480, as OpenCV's stereo sample: every
// lens model must give board poses in each camera's view and in the
// overlap, sized by the model's own principal distance (a pose placed by
// the fraser parameter slot of another model lands far outside the view).
class BoardSceneForModel : public ::testing::TestWithParam<LensModelId> {};

TEST_P(BoardSceneForModel, StereoPairSeesTheBoardAloneAndTogether) {
  BoardSceneOptions o;
  o.rig.num_cameras = 2;
  o.rig.layout = {CameraMount{}, CameraMount{Eigen::Vector3d(120.0, 0.0, 0.0), 0.0, 0.0, 0.0}};
  o.rig.geometry = ImageGeometry{640, 480, 0.0025};
  o.rig.interior.model = GetParam();
  o.rig.interior.hfov_deg = 60.0;
  o.seed = 5;
  const auto scene = MakeBoardScene(o);
  ASSERT_TRUE(scene.ok()) << scene.error();
  ASSERT_EQ(scene->batches.size(), 1u);
  size_t alone[2] = {0, 0}, together = 0;
  for (size_t e = 0; e < scene->batches[0].size(); ++e) {
    const auto& per_camera = scene->corners[0][e];
    const bool sees0 = per_camera[0].size() == 54, sees1 = per_camera[1].size() == 54;
    EXPECT_TRUE(sees0 || sees1) << "epoch " << e << " shows the board to no camera";
    for (size_t c = 0; c < 2; ++c) {
      if (per_camera[c].empty()) continue;
      double lo = 1e9, hi = -1e9;
      for (const TrueImagePoint& p : per_camera[c]) {
        lo = std::min(lo, p.pixel.x());
        hi = std::max(hi, p.pixel.x());
      }
      // The overlap poses stand further off than the single-camera ones
      // (0.3-0.7 of the width), but never at a few pixels.
      EXPECT_GT(hi - lo, 0.15 * 640) << "epoch " << e << " camera " << c;
    }
    if (sees0 && sees1)
      ++together;
    else
      alone[sees0 ? 0 : 1] += 1;
  }
  EXPECT_GE(alone[0] + together, 6u);
  EXPECT_GE(alone[1] + together, 6u);
  EXPECT_GE(together, 3u);
}

INSTANTIATE_TEST_SUITE_P(LensModels, BoardSceneForModel,
                         ::testing::Values(LensModelId::kFraser, LensModelId::kFraserK3,
                                           LensModelId::kOpenCv, LensModelId::kOpenCvRational,
                                           LensModelId::kKannalaBrandt, LensModelId::kDoubleSphere),
                         [](const ::testing::TestParamInfo<LensModelId>& p) {
                           std::string name(LensModelName(p.param));
                           for (char& ch : name)
                             if (ch == '-') ch = '_';
                           return name;
                         });

}  // namespace
}  // namespace rigcal
