// SPDX-License-Identifier: Apache-2.0
#pragma once
// Writes a calib/sim scene as epoch sessions (docs/formats.md) holding stored
// detections in epoch.json, as the daemon does, for the command-line tests
// and the benchmark. The image files are placeholders: with stored
// detections the calibration never decodes them.

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "calib/sim/scene.h"

namespace rigcal::testing {

inline void WriteSimSession(const SyntheticScene& scene, const Observations& observations,
                            size_t batch, const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  for (size_t e = 0; e < scene.batches[batch].epochs.size(); ++e) {
    const std::string id = scene.batches[batch].epochs[e].id;
    const fs::path epoch_dir = dir / id;
    fs::create_directories(epoch_dir);
    nlohmann::json cams = nlohmann::json::array();
    for (size_t cam = 0; cam < scene.rig.cameras.size(); ++cam) {
      const std::string image = "cam" + std::to_string(cam) + ".png";
      std::ofstream(epoch_dir / image) << "placeholder";
      nlohmann::json markers = nlohmann::json::array();
      for (const TrueImagePoint& p : observations[batch][e][cam]) {
        markers.push_back({{"code", FormatExternalCode(p.code)},
                           {"kind", std::string(MarkerKindName(p.kind))},
                           {"col", p.pixel.x()},
                           {"row", p.pixel.y()}});
      }
      const ImageGeometry& g = scene.rig.cameras[cam].geometry;
      cams.push_back({{"index", cam},
                      {"image", image},
                      {"width", g.width},
                      {"height", g.height},
                      {"pixel_size_mm", g.pixel_size_mm},
                      {"detections", {{"markers", markers}}}});
    }
    std::ofstream(epoch_dir / "epoch.json")
        << nlohmann::json{{"format", "rigcal.epoch/1"}, {"id", id}, {"cameras", cams}}.dump(1);
  }
}

}  // namespace rigcal::testing
