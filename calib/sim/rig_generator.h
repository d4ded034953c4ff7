// SPDX-License-Identifier: Apache-2.0
#pragma once
// Synthetic rigs: m cameras with their own interior orientation and small
// mounting errors, by default eight in a 360° ring, 45° apart, like the
// paper's rig.
//
// Frames: the rig body frame has Z up; a camera's nominal mounting is given
// by its projection centre (mm) and its viewing direction (heading about Z,
// from +X towards +Y, and tilt above the horizon, degrees) and a roll about
// its axis. The rig frame of docs/camera-model.md is the master's image space, so
// master_from_cam of the master is the identity and T_i, R_i of the slaves are
// master_from_cam[i].translation, .rotation.

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "calib/model/camera_model.h"
#include "calib/model/rigid3.h"
#include "util/expected.h"

namespace rigcal {

// A camera's nominal mounting in the rig body frame.
struct CameraMount {
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  double heading_deg = 0.0;
  double tilt_deg = 0.0;
  double roll_deg = 0.0;
};

struct InteriorPrior {
  // The cameras' lens model. fraser draws the parameters below; the other
  // models a lens of their kind (fraser-k3 adds k3; opencv a wide-angle
  // webcam's barrel; opencv-rational a 100-130 deg lens; kannala-brandt and
  // double-sphere fisheyes) whose principal distance gives hfov_deg.
  LensModelId model = LensModelId::kFraser;
  double hfov_deg = 60.0;     // sets the mean principal distance
  double f_sigma_rel = 0.01;  // relative spread of f
  double principal_point_sigma_px = 8.0;
  double k1_mm2 = -4e-3, k1_sigma = 8e-4;  // barrel, about 3 % at the corner
  double k2_mm4 = 1.5e-4, k2_sigma = 4e-5;
  double p_sigma = 4e-5;  // p1, p2 (mm⁻¹)
  double b_sigma = 1e-4;  // b1, b2
};

struct RigOptions {
  int num_cameras = 8;
  double ring_radius_mm = 120.0;
  double ring_tilt_deg = -5.0;  // every ring camera looks slightly down
  // When non-empty, the layout (one mount per camera) replaces the ring.
  std::vector<CameraMount> layout;
  int master = 0;

  ImageGeometry geometry{1920, 1080, 0.0025};
  InteriorPrior interior;
  double mounting_sigma_deg = 0.5;  // per axis
  double mounting_sigma_mm = 1.0;   // per axis

  Status Validate() const;
};

struct SimCamera {
  ImageGeometry geometry;
  CameraInterior interior;
  CameraMount nominal;
  Rigid3d body_from_cam;    // mounting with its errors
  Rigid3d master_from_cam;  // rig = master image space
  Rigid3d cam_from_master;
};

// The direction in the camera's image space that pixel (col, row) sees, for
// the renderers: for fraser (x̄ - Δx, ȳ - Δy, -f) in closed form, for the
// other lens models their unit ray; false outside the model's domain.
bool CameraRay(const SimCamera& camera, double col, double row, Eigen::Vector3d* ray);

struct SimRig {
  int master = 0;
  Rigid3d body_from_master;  // = body_from_cam of the master
  std::vector<SimCamera> cameras;
};

// The nominal orientation of a mount: body_from_cam rotation for a camera
// looking along the heading/tilt direction (its -z axis) with x to the right.
Eigen::Matrix3d BodyFromCamRotation(const CameraMount& mount);

// The default ring of `num_cameras` mounts, camera i at heading i·360°/m.
std::vector<CameraMount> RingLayout(int num_cameras, double radius_mm, double tilt_deg);

// Reads a layout file: CSV, '#' comments, a header naming the columns
// x_mm,y_mm,z_mm,heading_deg,tilt_deg[,roll_deg] (any order), one camera
// per line in index order. Errors read "<file>:<line>: <what>".
Expected<std::vector<CameraMount>> ReadLayoutFile(const std::filesystem::path& path);
Expected<std::vector<CameraMount>> ParseLayout(std::string_view text, const std::string& source);

Expected<SimRig> MakeRig(const RigOptions& options, uint64_t seed);

}  // namespace rigcal
