// SPDX-License-Identifier: Apache-2.0
#pragma once
// A synthetic scene in the style of COLMAP's synthetic datasets: a field, a
// rig and a network generated from one seed, with the truth of every
// parameter and every camera's true image points per epoch. The calibration
// and decoding tests are built on it:
//
//   rigcal::SceneOptions options;           // defaults: paper-like setup
//   options.network.num_batches = 1;
//   auto scene = rigcal::MakeSyntheticScene(options);
//   auto noisy = rigcal::NoisyObservations(*scene, 0.3, /*seed=*/7);
//
// Frames and units: object frame of field_generator.h (mm); transforms
// world_from_master (the master camera's exterior orientation per epoch),
// master_from_cam (T_i, R_i of docs/camera-model.md); pixels as docs/camera-model.md.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "calib/field/field.h"
#include "calib/model/rigid3.h"
#include "calib/sim/field_generator.h"
#include "calib/sim/network_generator.h"
#include "calib/sim/random.h"
#include "calib/sim/rig_generator.h"
#include "util/expected.h"

namespace rigcal {

struct VisibilityOptions {
  // Every point of the marker's outline must lie this far inside the image.
  double margin_px = 4.0;
  // Smallest imaged size: the outline's nearest point to the centre (px).
  double min_radius_px = 4.0;
  // Largest angle between the marker normal and the direction to the camera.
  double max_incidence_deg = 75.0;

  Status Validate() const;
};

// One marker's image in one camera.
struct TrueImagePoint {
  uint16_t code = 0;  // external code
  MarkerKind kind = MarkerKind::kCommon;
  int internal = -1;                                // coded markers: 0-63
  int marker = -1;                                  // index into the field's markers
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // (col, row), measured (distorted)
};

// observations[batch][epoch][camera] -> image points.
using CameraPoints = std::vector<TrueImagePoint>;
using EpochPoints = std::vector<CameraPoints>;
using Observations = std::vector<std::vector<EpochPoints>>;

struct SceneOptions {
  FieldOptions field;
  RigOptions rig;
  NetworkOptions network;
  VisibilityOptions visibility;
  uint64_t seed = 1;

  Status Validate() const;
};

struct SyntheticScene {
  SceneOptions options;
  SimField field;
  SimRig rig;
  std::vector<SimBatch> batches;
  Observations observations;  // noise-free truth

  Rigid3d WorldFromCam(size_t batch, size_t epoch, size_t camera) const;
  size_t NumImagePoints() const;
};

Expected<SyntheticScene> MakeSyntheticScene(const SceneOptions& options);

// The markers of `field` that `camera` at `world_from_cam` sees, by the rules
// of VisibilityOptions, in front of the camera and not hidden by a plane of
// the field; their true measured pixel positions through the full camera
// model (distortion included). Sorted by external code.
CameraPoints VisibleImagePoints(const SimField& field, const SimCamera& camera,
                                const Rigid3d& world_from_cam, const VisibilityOptions& options);

// The scene's observations with independent Gaussian noise of sigma_px on
// col and row; deterministic from `seed`.
Observations NoisyObservations(const SyntheticScene& scene, double sigma_px, uint64_t seed);

}  // namespace rigcal
