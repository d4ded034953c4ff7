// SPDX-License-Identifier: Apache-2.0
// Initialisation from nothing but the pixel pitch (initialise.h).

#include "calib/adjust/initialise.h"

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

#include "calib/adjust/calibrate.h"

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

int CountContaining(const std::vector<std::string>& lines, const std::string& part) {
  return static_cast<int>(std::count_if(lines.begin(), lines.end(), [&](const std::string& l) {
    return l.find(part) != std::string::npos;
  }));
}

Shot* ShotOf(ObservedEpoch& epoch, int camera) {
  for (Shot& s : epoch.shots) {
    if (s.camera == camera) return &s;
  }
  return nullptr;
}

// The first epoch e from `first` in which camera `cam` (not the master) and
// at least `others` more cameras have an image of 8 points or more, and
// `cam` also has one in e + 1; -1 when there is none.
int EpochToMix(CalibrationData& data, int cam, size_t others, size_t first = 1) {
  for (size_t e = first; e + 1 < data.epochs.size(); ++e) {
    const Shot* a = ShotOf(data.epochs[e], cam);
    const Shot* b = ShotOf(data.epochs[e + 1], cam);
    size_t seen = 0;
    for (const Shot& s : data.epochs[e].shots) seen += s.camera != cam && s.points.size() >= 8;
    if (a && b && a->points.size() >= 8 && b->points.size() >= 8 && seen >= others)
      return static_cast<int>(e);
  }
  return -1;
}

// Issue 29, 11: a camera's frame of another moment in an epoch (the virtual
// rig carried on while a camera still delivered the old view; an interval
// trigger on a moving rig) dragged the epoch's master pose off the other
// cameras' images: on the power-cut guest's 9 epochs of two cameras the
// calibration failed ("camera 0 ... miss their markers by 14.5 px") or
// reported sigma0 3.9 px. Such an image is left out at the start, by the
// other cameras' vote, with a warning; no image of a consistent epoch is.
TEST(Initialise, LeavesOutAnImageThatDoesNotFitTheRigInItsEpoch) {
  const CalibrationData clean = testing::DenseRoomData(12);
  const auto clean_start = Initialise(clean, 0);
  ASSERT_TRUE(clean_start.ok()) << clean_start.error();
  EXPECT_EQ(CountContaining(clean_start->warnings, "does not fit the rig"), 0);

  CalibrationData data = clean;
  const int e = EpochToMix(data, 3, 3);
  ASSERT_GE(e, 0);
  ShotOf(data.epochs[static_cast<size_t>(e)], 3)->points =
      ShotOf(data.epochs[static_cast<size_t>(e) + 1], 3)->points;
  const auto start = Initialise(data, 0);
  ASSERT_TRUE(start.ok()) << start.error();
  EXPECT_EQ(CountContaining(start->warnings, "does not fit the rig"), 1);
  EXPECT_EQ(CountContaining(start->warnings,
                            fmt::format("s1/e{:04d}/cam3: does not fit the rig in its epoch", e)),
            1);
  EXPECT_FALSE(start->world_from_cam[static_cast<size_t>(e)][3]);
  EXPECT_TRUE(start->world_from_cam[static_cast<size_t>(e) + 1][3]);
  const auto report = Calibrate(data, {});
  ASSERT_TRUE(report.ok()) << report.error();
  EXPECT_LT(report->adjustment.sigma0_px, 0.15);
}

// Two cameras: a tie of one image each; one of the two is left out and the
// rig calibrates from the other epochs.
TEST(Initialise, WithTwoCamerasOneOfAPairThatDisagreesIsLeftOut) {
  CalibrationData data = testing::DenseRoomData(12);
  data.cameras.resize(2);
  for (ObservedEpoch& e : data.epochs)
    std::erase_if(e.shots, [](const Shot& s) { return s.camera >= 2; });
  const auto clean_start = Initialise(data, 0);
  ASSERT_TRUE(clean_start.ok()) << clean_start.error();
  EXPECT_EQ(CountContaining(clean_start->warnings, "does not fit the rig"), 0);
  const int e = EpochToMix(data, 1, 1);
  ASSERT_GE(e, 0);
  ShotOf(data.epochs[static_cast<size_t>(e)], 1)->points =
      ShotOf(data.epochs[static_cast<size_t>(e) + 1], 1)->points;
  const auto start = Initialise(data, 0);
  ASSERT_TRUE(start.ok()) << start.error();
  EXPECT_EQ(CountContaining(start->warnings, "does not fit the rig"), 1);
  EXPECT_EQ(CountContaining(start->warnings, fmt::format("s1/e{:04d}/cam", e)), 1);
  const auto& poses = start->world_from_cam[static_cast<size_t>(e)];
  EXPECT_NE(poses[0].has_value(), poses[1].has_value());
  const auto report = Calibrate(data, {});
  ASSERT_TRUE(report.ok()) << report.error();
  EXPECT_LT(report->adjustment.sigma0_px, 0.15);
}

}  // namespace
}  // namespace rigcal
