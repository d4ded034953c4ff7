// SPDX-License-Identifier: Apache-2.0
#pragma once
// Planar-board datasets (docs/formats.md "Planar boards"): a rig that stands
// still (rig_generator.h) and a chessboard moved in front of it, one pose per
// epoch, rendered through the full camera model, with the truth of every
// parameter and every visible corner:
//
//   <out>/s1/e0000/cam0.png  epochs of docs/formats.md, one session per batch
//   <out>/truth.json         "rigcal.sim-truth/1" with "target"
//                            ("chessboard:9x6:25") and per epoch the board's
//                            pose and each camera's true corners
//
// Board frame as calib/board/board.h: origin at the first inner corner, X
// along the corner columns, Y down the corner rows, Z = X x Y away from the
// cameras; corner (c, r) at (c·square, r·square, 0) with the external code
// MakeExternalCode(c, r). The world frame is the master's image space (the
// rig frame of docs/camera-model.md).
//
// Poses: in every camera's view a few poses filling a varying part of the
// image, and for every pair of cameras whose views overlap a few in the
// overlap, so the relative orientations are tied. A pose is kept only when
// the cameras it is meant for see the whole board (all corners and the white
// border inside the image, from the front, not too obliquely), as OpenCV's
// detector needs; the board stays upright in each view (the corner order of
// calib/board depends on it).

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "calib/model/rigid3.h"
#include "calib/sim/dataset.h"
#include "calib/sim/renderer.h"
#include "calib/sim/rig_generator.h"
#include "calib/sim/scene.h"
#include "util/expected.h"

namespace rigcal {

struct BoardOptions {
  int columns = 9;  // inner corners
  int rows = 6;
  double square_mm = 25.0;

  Status Validate() const;
};

struct BoardSceneOptions {
  BoardOptions board;
  RigOptions rig;
  int batches = 1;           // sessions, each with poses of its own
  int poses_per_camera = 6;  // per batch, the board in one camera's view
  int poses_per_pair = 4;    // per batch and overlapping pair of cameras
  // Board width over image width for the single-camera poses.
  double min_fill = 0.3, max_fill = 0.7;
  double max_tilt_deg = 35.0;  // about the board's X and Y axes
  double max_roll_deg = 10.0;  // about its normal
  double margin_px = 8.0;      // the board's white border stays this far inside
  double max_incidence_deg = 60.0;
  uint64_t seed = 1;

  Status Validate() const;
};

struct BoardEpoch {
  std::string id;  // "e0000", ...
  Rigid3d world_from_board;
  std::vector<int> meant_for;  // the cameras the pose was made for
};

struct BoardScene {
  BoardSceneOptions options;
  SimRig rig;
  std::vector<std::vector<BoardEpoch>> batches;  // [batch][epoch]
  // [batch][epoch][camera]: the true measured pixels of all corners, sorted
  // by code, or empty when the camera does not see the whole board.
  Observations corners;

  Rigid3d WorldFromCam(size_t camera) const { return rig.cameras[camera].master_from_cam; }
  size_t NumImagePoints() const;
};

Expected<BoardScene> MakeBoardScene(const BoardSceneOptions& options);

// The corners `camera` sees of a board at `world_from_board`: all of them,
// or none when any corner or the white border leaves the image, the camera
// sees the board from behind or more obliquely than max_incidence_deg.
CameraPoints VisibleBoardCorners(const BoardSceneOptions& options, const SimCamera& camera,
                                 const Rigid3d& world_from_cam, const Rigid3d& world_from_board);

// What `camera` sees: the board (black and white squares in a white border
// one square wide, plain grey from behind) before a uniform background.
Expected<cv::Mat> RenderBoardImage(const BoardOptions& board, const SimCamera& camera,
                                   const Rigid3d& world_from_cam, const Rigid3d& world_from_board,
                                   const RenderOptions& options, uint64_t seed);

std::string FormatBoardTruthJson(const BoardScene& scene, const DatasetOptions& options);

// Writes the dataset into `dir` (new or empty); truth.json last.
Expected<DatasetSummary> WriteBoardDataset(const BoardScene& scene,
                                           const std::filesystem::path& dir,
                                           const DatasetOptions& options);

}  // namespace rigcal
