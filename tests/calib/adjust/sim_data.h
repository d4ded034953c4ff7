// SPDX-License-Identifier: Apache-2.0
#pragma once
// Calibration input from a calib/sim scene: the adjustment tests and the
// benchmark feed the simulator's image points (truth or noisy) straight in.

#include <algorithm>
#include <stdexcept>

#include "calib/observations/observations.h"
#include "calib/sim/scene.h"

namespace rigcal::testing {

// Control points from the surveyed field (the truth when survey_sigma_mm = 0),
// common and coded markers' image points as labelled points; one batch per
// simulator batch.
inline CalibrationData CalibrationDataFromScene(const SyntheticScene& scene,
                                                const Observations& observations) {
  CalibrationData data;
  for (const SimCamera& c : scene.rig.cameras) data.cameras.push_back(c.geometry);
  data.control = ControlPointsFromField(scene.field.surveyed);
  for (size_t b = 0; b < scene.batches.size(); ++b) {
    data.batch_names.push_back(scene.batches[b].name);
    for (size_t e = 0; e < scene.batches[b].epochs.size(); ++e) {
      ObservedEpoch epoch;
      epoch.id = scene.batches[b].epochs[e].id;
      epoch.batch = static_cast<int>(b);
      for (size_t cam = 0; cam < observations[b][e].size(); ++cam) {
        Shot shot;
        shot.camera = static_cast<int>(cam);
        for (const TrueImagePoint& p : observations[b][e][cam]) {
          shot.points.push_back({p.code, p.pixel});
        }
        if (!shot.points.empty()) epoch.shots.push_back(std::move(shot));
      }
      data.epochs.push_back(std::move(epoch));
    }
  }
  return data;
}

// A scene small enough for tests run many times: one batch of a few stations.
inline SceneOptions SmallSceneOptions(uint64_t seed, int batches = 1, int stations = 3) {
  SceneOptions options;
  options.seed = seed;
  options.field.survey_sigma_mm = 0.0;
  options.network.num_batches = batches;
  options.network.min_stations = stations;
  options.network.max_stations = stations;
  return options;
}

// The benchmarks' scene (issue 5, item 10): the 8-camera ring in the paper's
// room with a 170 mm grid (some 900 markers), about 100 markers per image;
// one batch of stations of 4 headings, enough for `epochs` epochs.
inline SceneOptions DenseRoomOptions(int epochs, uint64_t seed = 7) {
  SceneOptions options = SmallSceneOptions(seed, 1, (epochs + 3) / 4);
  options.network.station_radius_mm = 600.0;
  options.field.pitch_mm = 170.0;
  options.field.sheet_side_mm = 150.0;
  options.field.coded_radius_mm = 40.0;
  options.field.common_side_mm = 60.0;
  options.field.walls = {{18, 90.0}, {24, 90.0}, {18, 90.0}};
  options.field.wall_rows = 13;
  options.field.floor_rows = 6;
  return options;
}

// DenseRoomOptions' scene, `epochs` epochs of it (the last station cut
// short), 0.1 px noise on the true image points.
inline CalibrationData DenseRoomData(int epochs, uint64_t seed = 7) {
  auto scene = MakeSyntheticScene(DenseRoomOptions(epochs, seed));
  if (!scene.ok()) throw std::runtime_error(scene.error());
  CalibrationData data = CalibrationDataFromScene(*scene, NoisyObservations(*scene, 0.1, 3));
  data.epochs.resize(std::min(data.epochs.size(), static_cast<size_t>(epochs)));
  return data;
}

}  // namespace rigcal::testing

namespace rigcal::testing {

// Sanitizer builds (Debug, ASan + UBSan) run Ceres autodiff some 20-50 times
// slower; the heavy statistical tests use fewer seeds there (the ci preset
// runs them in full).
#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kSanitizedBuild = true;
#else
inline constexpr bool kSanitizedBuild = false;
#endif

}  // namespace rigcal::testing
