// SPDX-License-Identifier: Apache-2.0
// Planar chessboard targets: spec parsing, corner detection on a rendered
// board, and the whole planar calibration (Zhang start, method B with the
// board's pose per epoch) on a fixed two-camera rig.

#include "calib/board/board.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/core.hpp>
#include <optional>

#include "calib/adjust/calibrate.h"
#include "calib/model/rig.h"
#include "calib/sim/board_scene.h"
#include "tests/calib/adjust/fixture.h"
#include "tests/calib/adjust/sim_data.h"
#include "tests/calib/board/render_board.h"

namespace rigcal {
namespace {

TEST(Board, ParsesSpecsAndRejectsBadOnes) {
  const auto spec = ParseBoardSpec("chessboard:9x6:25.5");
  ASSERT_TRUE(spec.ok()) << spec.error();
  EXPECT_EQ(spec->columns, 9);
  EXPECT_EQ(spec->rows, 6);
  EXPECT_DOUBLE_EQ(spec->square_mm, 25.5);
  for (const char* bad : {"chessboard:9x6", "board:9x6:25", "chessboard:9y6:25",
                          "chessboard:1x6:25", "chessboard:9x6:-3", "chessboard:9x6:25mm"}) {
    EXPECT_FALSE(ParseBoardSpec(bad).ok()) << bad;
  }
  const auto control = BoardControlPoints(*spec);
  EXPECT_EQ(control.size(), 54u);
  EXPECT_EQ(control.at(MakeExternalCode(8, 5)).position, Eigen::Vector3d(8 * 25.5, 5 * 25.5, 0.0));
}

TEST(Board, PlanarCalibrationOfAFixedRig) {
  const testing::BoardRig rig = testing::TwoCameraBoardRig();
  const BoardSpec& board = rig.board;
  const ImageGeometry& g = rig.geometry;
  const std::vector<CameraInterior>& interiors = rig.interiors;
  const Rigid3d& master_from_cam = rig.master_from_cam;

  CalibrationData data;
  data.cameras = {g, g};
  data.batch_names = {"board"};
  data.control = BoardControlPoints(board);
  data.planar_target = true;
  int id = 0;
  int seen_by_both = 0;
  for (const Eigen::Vector3d& eye : rig.eyes) {
    // Cameras on the board's front side (-Z of the board frame). Sanitizer
    // builds render 4 epochs.
    if (testing::kSanitizedBuild && id >= 4) break;
    // The board moves; in the board frame the master sits at `eye`.
    const Rigid3d board_from_master = testing::LookAt(eye, rig.target);
    ObservedEpoch epoch;
    epoch.id = "e" + std::to_string(id++);
    std::array<std::optional<bool>, 2> labels_turned;
    for (int cam = 0; cam < 2; ++cam) {
      const Rigid3d board_from_cam =
          cam == 0 ? board_from_master : board_from_master * master_from_cam;
      const cv::Mat image =
          testing::RenderBoard(board, interiors[static_cast<size_t>(cam)], g, board_from_cam, 3);
      const auto corners = DetectChessboard(image, board);
      ASSERT_TRUE(corners.ok()) << corners.error();
      if (corners->empty()) continue;
      // Detected corners agree with the projected truth, labels included up
      // to the board's half-turn symmetry: (c, r) -> (C-1-c, R-1-r).
      double worst = 0.0, worst_turned = 0.0;
      for (const ImagePoint& p : *corners) {
        const int c = ExternalCodeColumn(p.code), r = ExternalCodeRow(p.code);
        Eigen::Vector2d truth, turned;
        ASSERT_TRUE(ProjectToPixel(interiors[static_cast<size_t>(cam)], g, board_from_cam,
                                   data.control.at(p.code).position, &truth));
        ASSERT_TRUE(ProjectToPixel(
            interiors[static_cast<size_t>(cam)], g, board_from_cam,
            data.control.at(MakeExternalCode(board.columns - 1 - c, board.rows - 1 - r)).position,
            &turned));
        worst = std::max(worst, (truth - p.pixel).norm());
        worst_turned = std::max(worst_turned, (turned - p.pixel).norm());
      }
      EXPECT_LT(std::min(worst, worst_turned), 0.5) << epoch.id << " cam" << cam;
      labels_turned[static_cast<size_t>(cam)] = worst_turned < worst;
      epoch.shots.push_back({cam, epoch.id + "/cam" + std::to_string(cam), *corners});
    }
    // Both cameras of an epoch label the board the same way.
    if (labels_turned[0] && labels_turned[1]) {
      EXPECT_EQ(*labels_turned[0], *labels_turned[1]) << epoch.id;
    }
    seen_by_both += labels_turned[0] && labels_turned[1];
    data.epochs.push_back(epoch);
  }
  EXPECT_GE(seen_by_both, testing::kSanitizedBuild ? 3 : 6);
  CalibrateOptions options;
  options.adjustment.fixed_for_all[kB1] = options.adjustment.fixed_for_all[kB2] = true;
  options.adjustment.fixed_for_all[kK2] = true;
  options.adjustment.fixed_for_all[kP1] = options.adjustment.fixed_for_all[kP2] = true;
  const auto report = Calibrate(data, options);
  ASSERT_TRUE(report.ok()) << report.error();
  const AdjustmentResult& a = report->adjustment;
  EXPECT_LT(a.sigma0_px, 0.1);
  for (int cam = 0; cam < 2; ++cam) {
    EXPECT_NEAR(a.cameras[static_cast<size_t>(cam)].interior[kF],
                interiors[static_cast<size_t>(cam)][kF], 0.02);
  }
  ASSERT_TRUE(a.cameras[1].master_from_cam);
  EXPECT_LT((a.cameras[1].master_from_cam->translation - master_from_cam.translation).norm(), 2.0);
}

// A ring of eight cameras at 960x540 sees the board in the 15° where
// neighbouring views overlap only from afar: squares of 4-15 px, obliquely,
// which OpenCV's fast check turns away (issue 32: "camera 1 has no usable
// image in the adjustment" although the board is there). Every such view is
// found, and the rig method relates every camera to the master.
TEST(Board, RingAt960x540FindsTheBoardInTheOverlapsAndCalibratesAsARig) {
  BoardSceneOptions o;
  o.rig.geometry = ImageGeometry{960, 540, 0.005};
  o.poses_per_camera = 3;
  o.poses_per_pair = testing::kSanitizedBuild ? 2 : 4;
  o.seed = 1;
  const auto scene = MakeBoardScene(o);
  ASSERT_TRUE(scene.ok()) << scene.error();
  const BoardSpec board{o.board.columns, o.board.rows, o.board.square_mm};
  CalibrationData data;
  for (const SimCamera& c : scene->rig.cameras) data.cameras.push_back(c.geometry);
  data.batch_names = {"s1"};
  data.control = BoardControlPoints(board);
  data.planar_target = true;
  RenderOptions render;
  render.supersampling = 2;
  int shown = 0, found = 0, pair_views = 0, pair_found = 0;
  double worst_px = 0.0, sum_sq = 0.0;
  int n_corners = 0;
  const auto& epochs = scene->batches[0];
  for (size_t e = 0; e < epochs.size(); ++e) {
    ObservedEpoch epoch;
    epoch.id = epochs[e].id;
    const bool pair = epochs[e].meant_for.size() == 2;
    for (size_t cam = 0; cam < scene->rig.cameras.size(); ++cam) {
      const CameraPoints& truth = scene->corners[0][e][cam];
      if (truth.empty()) continue;  // the detector's rejection of empty views: elsewhere
      const auto image =
          RenderBoardImage(o.board, scene->rig.cameras[cam], scene->WorldFromCam(cam),
                           epochs[e].world_from_board, render, 100 * e + cam);
      ASSERT_TRUE(image.ok()) << image.error();
      const auto corners = DetectChessboard(*image, board);
      ASSERT_TRUE(corners.ok()) << corners.error();
      ++shown;
      pair_views += pair;
      double lo = 1e9, hi = -1e9;
      for (const TrueImagePoint& p : truth) {
        lo = std::min(lo, p.pixel.x());
        hi = std::max(hi, p.pixel.x());
      }
      // Squares under 7 px (a 9x6 board under 60 px wide) may be lost.
      if (hi - lo >= 60.0) {
        EXPECT_FALSE(corners->empty()) << epoch.id << " cam" << cam;
      }
      if (corners->empty()) continue;
      ++found;
      pair_found += pair;
      ASSERT_EQ(corners->size(), truth.size());
      std::map<uint16_t, Eigen::Vector2d> true_pixel;
      for (const TrueImagePoint& p : truth) true_pixel[p.code] = p.pixel;
      for (const ImagePoint& p : *corners) {
        ASSERT_EQ(true_pixel.count(p.code), 1u) << epoch.id << " cam" << cam;
        worst_px = std::max(worst_px, (p.pixel - true_pixel[p.code]).norm());
        sum_sq += (p.pixel - true_pixel[p.code]).squaredNorm();
        ++n_corners;
      }
      epoch.shots.push_back({static_cast<int>(cam), epoch.id, *corners});
    }
    data.epochs.push_back(std::move(epoch));
  }
  std::printf(
      "boards found in %d of %d views (%d of %d in the overlaps), corners %.3f px RMS, worst %.3f "
      "px\n",
      found, shown, pair_found, pair_views, std::sqrt(sum_sq / std::max(n_corners, 1)), worst_px);
  EXPECT_GE(pair_found, (8 * pair_views) / 10);
  EXPECT_LT(std::sqrt(sum_sq / std::max(n_corners, 1)), 0.25);
  EXPECT_LT(worst_px, 1.0);
  const auto report = Calibrate(data, CalibrateOptions{});
  ASSERT_TRUE(report.ok()) << report.error();
  EXPECT_EQ(report->adjustment.method, Method::kRig);
  EXPECT_LT(report->adjustment.sigma0_px, 0.15);
  for (size_t cam = 1; cam < scene->rig.cameras.size(); ++cam) {
    const auto& rel = report->adjustment.cameras[cam].master_from_cam;
    ASSERT_TRUE(rel.has_value()) << "camera " << cam;
    EXPECT_LT((rel->translation - scene->rig.cameras[cam].master_from_cam.translation).norm(), 5.0)
        << "camera " << cam;
  }
}

}  // namespace
}  // namespace rigcal
