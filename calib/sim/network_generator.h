// SPDX-License-Identifier: Apache-2.0
#pragma once
// Synthetic camera networks: batches (capture sessions) of epochs, each
// epoch one pose of the rig. A batch has several stations and several rig
// headings per station (the paper: 3-6 stations, 4 headings, about 2.6 m from
// the field), so every camera sees the field at different depths and angles.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "calib/model/rigid3.h"
#include "calib/sim/rig_generator.h"
#include "util/expected.h"

namespace rigcal {

struct NetworkOptions {
  int num_batches = 2;
  int min_stations = 3;  // per batch, drawn from [min, max]
  int max_stations = 6;
  int headings_per_station = 4;  // evenly spaced, from a random start per station
  // Stations lie uniformly in a horizontal disk about this centre (object
  // frame of field_generator.h: the reference wall 2.6 m ahead along +Y).
  Eigen::Vector3d centre_mm{0.0, 0.0, 1300.0};
  double station_radius_mm = 500.0;
  double height_sigma_mm = 100.0;
  double heading_jitter_deg = 5.0;  // per epoch
  double tilt_sigma_deg = 3.0;      // rig body tilt per epoch
  double roll_sigma_deg = 2.0;

  Status Validate() const;
};

struct SimEpoch {
  std::string id;  // "e0000", ...: lexicographic = capture order
  int station = 0;
  int heading = 0;
  Rigid3d world_from_body;
  Rigid3d world_from_master;  // the master's exterior orientation
};

struct SimBatch {
  std::string name;  // "s1", "s2", ...
  std::vector<SimEpoch> epochs;
};

Expected<std::vector<SimBatch>> MakeNetwork(const NetworkOptions& options, const SimRig& rig,
                                            uint64_t seed);

}  // namespace rigcal
