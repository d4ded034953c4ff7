// SPDX-License-Identifier: Apache-2.0
#pragma once
// A complete simulated dataset on disk, readable by the offline command line
// of docs/formats.md:
//
//   <out>/field.csv          the surveyed field (truth plus survey noise)
//   <out>/field_truth.csv    the exact field
//   <out>/truth.json         every parameter and every visible marker's true
//                            pixel position and code ("rigcal.sim-truth/1")
//   <out>/s1/e0000/cam0.png  one session per batch, epochs of rendered
//   <out>/s1/e0000/epoch.json images (epoch directory of docs/formats.md)
//
// truth.json is written last: a dataset with truth.json is complete.

#include <cstddef>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calib/sim/renderer.h"
#include "calib/sim/scene.h"
#include "util/expected.h"

namespace rigcal {

inline constexpr std::string_view kTruthFormat = "rigcal.sim-truth/1";

struct DatasetOptions {
  ImageFormat format = ImageFormat::kPng;
  int jpeg_quality = 92;
  RenderOptions render;
  int threads = 1;           // frames rendered at once
  bool write_images = true;  // false: field files and truth only
  // Told after each epoch's images are written: (written, of all epochs).
  std::function<void(size_t done, size_t total)> on_epoch;

  Status Validate() const;
};

struct DatasetSummary {
  std::filesystem::path dir;
  size_t sessions = 0;
  size_t epochs = 0;
  size_t images = 0;
  size_t markers = 0;
  size_t coded_markers = 0;
  size_t image_points = 0;                 // visible markers over all images
  std::vector<size_t> points_per_camera;   // over all epochs
  std::vector<size_t> images_with_points;  // per camera: images seeing >= 1 marker
};

// The truth file's text.
std::string FormatTruthJson(const SyntheticScene& scene, const DatasetOptions& options);

// The "cameras" array of truth.json: each camera's size, interior, relative
// orientation (master_from_cam: R_i, T_i) and nominal mount.
nlohmann::json TruthCameras(const SimRig& rig);
// An exterior orientation world_from_cam in truth.json: R, Xs_mm, angles.
nlohmann::json TruthExterior(const Rigid3d& world_from_cam);

// Seed of one frame: the same frame renders the same whatever the threads.
uint64_t FrameSeed(uint64_t seed, size_t batch, size_t epoch, size_t camera);

// Renders the cameras of one epoch with `render` (options.threads at once),
// encodes them as options.format and publishes the epoch whole
// (calib/epoch) as session/id. Errors name session, epoch and camera.
Status WriteRenderedEpoch(const std::filesystem::path& session, const std::string& id,
                          size_t epoch_index, const SimRig& rig, const DatasetOptions& options,
                          const std::function<Expected<cv::Mat>(size_t camera)>& render);

// Makes `dir`, which must not exist or be empty.
Status PrepareDatasetDirectory(const std::filesystem::path& dir);

// Writes the dataset into `dir`, which must not exist or be empty. Each
// epoch is published whole (calib/epoch); files are replaced atomically.
Expected<DatasetSummary> WriteDataset(const SyntheticScene& scene, const std::filesystem::path& dir,
                                      const DatasetOptions& options);

}  // namespace rigcal
