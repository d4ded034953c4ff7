// Initialisation from nothing but the pixel pitch (initialise.h).

#include "calib/adjust/initialise.h"

#include <gtest/gtest.h>

#include <algorithm>

#include "tests/calib/adjust/sim_data.h"

namespace rigcal {
namespace {

int PointsBehind(const Rigid3d& world_from_cam, const ShotCorrespondences& c) {
  int behind = 0;
  for (const Eigen::Vector3d& x : c.world) {
    behind += !((world_from_cam.rotation.transpose() * (x - world_from_cam.translation)).z() < 0.0);
  }
  return behind;
}

// The benchmark's 20-epoch network holds s1/e0004/cam6: six markers of one
// column at the edge of the image. No pose can be resected from points on one
// line (PnP solvers return poses with half of them behind the camera): the
// image is left out with a warning, and every other start sees its points.
TEST(Initialise, LeavesOutImagesOfCollinearPointsAndStartsInFrontOfTheRest) {
  const CalibrationData data = testing::DenseRoomData(20);
  const auto start = Initialise(data, 0);
  ASSERT_TRUE(start.ok()) << start.error();
  int resected = 0;
  for (size_t e = 0; e < data.epochs.size(); ++e) {
    for (const Shot& shot : data.epochs[e].shots) {
      const auto& pose = start->world_from_cam[e][static_cast<size_t>(shot.camera)];
      if (!pose) continue;
      ++resected;
      const ShotCorrespondences c = Correspondences(data, shot);
      EXPECT_EQ(PointsBehind(*pose, c), 0) << ShotName(data, data.epochs[e], shot);
    }
  }
  EXPECT_GT(resected, 100);
  EXPECT_FALSE(start->world_from_cam[4][6]);
  EXPECT_NE(
      std::find(start->warnings.begin(), start->warnings.end(),
                "s1/e0004/cam6: the 6 labelled control points lie on one line; image not used"),
      start->warnings.end());
  const Shot& edge = *std::find_if(data.epochs[4].shots.begin(), data.epochs[4].shots.end(),
                                   [](const Shot& s) { return s.camera == 6; });
  EXPECT_FALSE(PoseFromCorrespondences(start->interiors[6], Correspondences(data, edge)).ok());
}

TEST(Initialise, NamesTheCameraThatNeverSeesTheField) {
  CalibrationData data = testing::DenseRoomData(8);
  for (ObservedEpoch& e : data.epochs) {
    std::erase_if(e.shots, [](const Shot& s) { return s.camera == 3; });
  }
  const auto start = Initialise(data, 0);
  ASSERT_FALSE(start.ok());
  EXPECT_NE(start.error().find("camera 3 never sees the field"), std::string::npos)
      << start.error();
}

}  // namespace
}  // namespace rigcal
