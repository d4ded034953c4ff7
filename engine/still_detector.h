// SPDX-License-Identifier: Apache-2.0
#pragma once
// Decides when the rig stands still: the "still" trigger fires once every
// camera has seen an unchanging scene for a set time, so an epoch is never
// taken while the rig is being carried.
//
// Each camera's luma frame is reduced to a small thumbnail (block means of
// kBlock x kBlock pixels); the scene is still for a camera while the mean
// absolute difference between consecutive thumbnails stays below a
// threshold in grey levels.

#include <cstdint>
#include <vector>

namespace rigcal::engine {

struct StillOptions {
  double still_seconds = 1.5;
  double threshold_dn = 1.5;  // mean |Δ| of the block means, grey levels
};

class StillDetector {
 public:
  StillDetector(int cameras, StillOptions options);

  // A new frame of `camera` at `timestamp_ns` (monotonic). `stride` in bytes.
  void AddFrame(int camera, int64_t timestamp_ns, const uint8_t* luma, int width, int height,
                int stride);
  // Forgets a camera's history (it was lost, or an epoch was just taken).
  void Reset(int camera);
  void ResetAll();

  // True when every camera that delivers frames has been still for
  // still_seconds up to `now_ns`.
  bool AllStill(int64_t now_ns) const;
  // True when the camera has history and its last frame differed from the
  // one before.
  bool Moving(int camera) const;
  // Seconds camera `camera` has been still, 0 when moving or unknown.
  double StillSeconds(int camera, int64_t now_ns) const;

  static constexpr int kBlock = 16;

 private:
  struct Camera {
    std::vector<float> thumbnail;
    int width = 0, height = 0;
    int64_t still_since_ns = -1;  // -1: moving or no history
  };
  StillOptions options_;
  std::vector<Camera> cameras_;
};

}  // namespace rigcal::engine
