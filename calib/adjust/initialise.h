// SPDX-License-Identifier: Apache-2.0
#pragma once
// Starting values for the adjustment from nothing but the pixel pitch:
//  1. every image on the non-coplanar field: DLT (dlt.h); images that see one
//     plane only, or a planar board: plane-to-image homographies;
//  2. each camera's interior from its DLTs (median f, x0, y0), or, for a
//     camera with planar views only, Zhang's closed form; distortion zero;
//  3. every image resected (SQPnP, EPnP or IPPE start, whichever puts all
//     points in front of the camera and fits best, then a robust
//     least-squares resection with that interior); an image that cannot be
//     resected is left out with a warning; then, for every lens model but
//     fraser, each camera's interior refined on its own resected images
//     (from each of the model's shape starts, the best kept);
// An unsurveyed field's points start from the plane graph of
// unsurveyed_start.h, then the stages below run on those positions.
//  4. the rig: master_from_cam of each slave by rotation averaging of the
//     per-epoch relative orientations (eq. 4), and each epoch's master
//     orientation from whichever cameras saw the field in it.

#include <map>
#include <optional>
#include <string>
#include <vector>

#include "calib/adjust/solver_options.h"
#include "calib/model/rigid3.h"
#include "calib/observations/observations.h"
#include "util/expected.h"

namespace rigcal {

inline constexpr int kMinPointsPerShot = 6;

// The least-squares resection of step 3 (solver_options.h): a robust loss on
// each image point's residual (px), Ceres's default tolerances.
struct ResectionOptions {
  LossKind loss = LossKind::kHuber;
  double loss_scale = 2.0;  // px
  int max_num_iterations = 50;
  double function_tolerance = 1e-6;
  double gradient_tolerance = 1e-10;
  double parameter_tolerance = 1e-8;

  Status Validate() const;
};

struct InitialState {
  std::vector<CameraInterior> interiors;                            // per camera
  std::vector<std::vector<std::optional<Rigid3d>>> world_from_cam;  // [epoch][camera]
  std::vector<std::optional<Rigid3d>> master_from_cam;              // per camera; none when it
                                                                    // never shares an epoch
  std::vector<std::optional<Rigid3d>> world_from_master;            // per epoch
  std::vector<std::string> warnings;                                // shots left out, one line each
  // An unsurveyed field (unsurveyed_start.h): each plane's pose in the object
  // frame, and the start of every unknown point (plane and free markers; a
  // free one that could not be intersected has none and is left out).
  std::vector<Rigid3d> world_from_plane;
  std::map<uint16_t, Eigen::Vector3d> point_starts;
};

// Control points and measured image points of one shot: pixels, and
// image-plane points (mm).
struct ShotCorrespondences {
  ImageGeometry geometry;
  std::vector<uint16_t> codes;
  std::vector<Eigen::Vector3d> world;
  std::vector<Eigen::Vector2d> pixel;
  std::vector<Eigen::Vector2d> image_mm;
};
ShotCorrespondences Correspondences(const CalibrationData& data, const Shot& shot);

// Exterior orientation of one image with the interior held, from a start;
// robust least squares (by default a Huber loss of 2 px). *rms_px gets the
// RMS residual. Fails on options that do not validate.
Expected<Rigid3d> ResectShot(const CameraInterior& interior, const ImageGeometry& geometry,
                             const ShotCorrespondences& c, const Rigid3d& start, double* rms_px,
                             const ResectionOptions& options = {});

// A start for the exterior orientation of an image from the rays of its
// points (any lens model; rays more than 85 deg off the axis are left out,
// as a pinhole cannot hold them): the candidate of SQPnP, EPnP and (for points
// on one plane) IPPE with every point in front of the camera and the least
// image error. Fails when no candidate has all points in front.
Expected<Rigid3d> PoseFromCorrespondences(const CameraInterior& interior,
                                          const ShotCorrespondences& c);

// Fails with a message naming the camera (and epoch) when a camera never sees
// enough of the field, or its images cannot start an interior orientation;
// and on resection options that do not validate.
// `lens_models` per camera (missing ones: fraser): each camera's interior
// starts as that model's undistorted pinhole.
Expected<InitialState> Initialise(const CalibrationData& data, int master,
                                  const ResectionOptions& resection = {},
                                  const std::vector<LensModelId>& lens_models = {});

}  // namespace rigcal
