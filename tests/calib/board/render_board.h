// SPDX-License-Identifier: Apache-2.0
#pragma once
// A rendered chessboard for the board tests and the report's browser test.

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <vector>

#include "calib/board/board.h"
#include "calib/model/camera_model.h"
#include "calib/model/rigid3.h"
#include "calib/model/rotation.h"

namespace rigcal::testing {

// Renders a chessboard (COLSxROWS inner corners, one square of white margin)
// seen by a camera: every pixel's ray is intersected with the board plane,
// n x n supersampled.
inline cv::Mat RenderBoard(const BoardSpec& board, const CameraInterior& interior,
                           const ImageGeometry& g, const Rigid3d& board_from_cam, int n) {
  cv::Mat image(g.height, g.width, CV_8UC1);
  for (int row = 0; row < g.height; ++row) {
    for (int col = 0; col < g.width; ++col) {
      int sum = 0;
      for (int sy = 0; sy < n; ++sy) {
        for (int sx = 0; sx < n; ++sx) {
          double x, y;
          ImagePlaneFromPixel(g, col + (sx + 0.5) / n - 0.5, row + (sy + 0.5) / n - 0.5, &x, &y);
          const Eigen::Vector3d d =
              board_from_cam.rotation * RayFromMeasured(interior.data(), x, y);
          const Eigen::Vector3d c = board_from_cam.translation;
          int value = 90;  // background
          if (d.z() * c.z() < 0.0) {
            const double t = -c.z() / d.z();
            const Eigen::Vector3d p = c + t * d;
            const double u = p.x() / board.square_mm + 1.0;  // squares from the board's corner
            const double v = p.y() / board.square_mm + 1.0;
            if (u > -1.0 && v > -1.0 && u < board.columns + 2.0 && v < board.rows + 2.0) {
              value = 255;
              if (u >= 0.0 && v >= 0.0 && u < board.columns + 1.0 && v < board.rows + 1.0) {
                value = ((static_cast<int>(u) + static_cast<int>(v)) % 2) ? 255 : 20;
              }
            }
          }
          sum += value;
        }
      }
      image.at<uint8_t>(row, col) = static_cast<uint8_t>(sum / (n * n));
    }
  }
  return image;
}

// The board tests' fixed two-camera rig: 640 x 480 webcams (~51°
// horizontal field of view) 70 mm apart, and eight epochs in which the
// board moves; in the board frame the master sits at `eyes[k]`, looking at
// `target`.
struct BoardRig {
  BoardSpec board{9, 6, 30.0};
  ImageGeometry geometry{640, 480, 0.006};
  std::vector<CameraInterior> interiors;
  Rigid3d master_from_cam;
  std::vector<Eigen::Vector3d> eyes;
  Eigen::Vector3d target;
};

inline BoardRig TwoCameraBoardRig() {
  BoardRig rig;
  CameraInterior interior;
  interior[kF] = 4.0;  // ~667 px
  interior[kX0] = 0.02;
  interior[kY0] = -0.03;
  interior[kK1] = -0.004;
  rig.interiors = {interior, interior};
  rig.interiors[1][kF] = 4.1;
  rig.master_from_cam.rotation = RotationFromPhiOmegaKappa(0.05, 0.01, 0.02);
  rig.master_from_cam.translation = {70.0, 5.0, 10.0};
  rig.eyes = {{-100, 0, -700},  {250, -150, -650}, {100, 300, -600}, {-250, 200, -750},
              {350, 250, -700}, {0, -200, -550},   {200, 50, -800},  {-150, -100, -600}};
  rig.target = Eigen::Vector3d(4 * 30.0, 2.5 * 30.0, 0.0) + Eigen::Vector3d(35.0, 0.0, 0.0);
  return rig;
}

}  // namespace rigcal::testing
