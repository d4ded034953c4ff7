// Planar chessboard targets: spec parsing, corner detection on a rendered
// board, and the whole planar calibration (Zhang start, method B with the
// board's pose per epoch) on a fixed two-camera rig.

#include "calib/board/board.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <opencv2/core.hpp>
#include <optional>

#include "calib/adjust/calibrate.h"
#include "calib/model/rig.h"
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

}  // namespace
}  // namespace rigcal
