// SPDX-License-Identifier: Apache-2.0
#include "engine/still_detector.h"

#include <cmath>
#include <cstddef>

namespace rigcal::engine {

StillDetector::StillDetector(int cameras, StillOptions options)
    : options_(options), cameras_(static_cast<size_t>(cameras)) {}

void StillDetector::AddFrame(int camera, int64_t timestamp_ns, const uint8_t* luma, int width,
                             int height, int stride) {
  if (camera < 0 || static_cast<size_t>(camera) >= cameras_.size()) return;
  Camera& c = cameras_[static_cast<size_t>(camera)];
  const int tw = width / kBlock, th = height / kBlock;
  if (tw <= 0 || th <= 0) return;
  std::vector<float> thumb(static_cast<size_t>(tw) * static_cast<size_t>(th), 0.0f);
  // Block sums of every 4th column of every 4th row: a quarter of a percent
  // of the pixels, enough to see the scene move, cheap next to decoding.
  constexpr int kStep = 4;
  constexpr float kSamplesPerBlock =
      static_cast<float>(kBlock / kStep) * static_cast<float>(kBlock / kStep);
  for (int by = 0; by < th; ++by) {
    for (int y = by * kBlock; y < (by + 1) * kBlock; y += kStep) {
      const uint8_t* row = luma + static_cast<std::ptrdiff_t>(y) * stride;
      float* out = &thumb[static_cast<size_t>(by) * static_cast<size_t>(tw)];
      for (int bx = 0; bx < tw; ++bx) {
        int sum = 0;
        for (int x = bx * kBlock; x < (bx + 1) * kBlock; x += kStep) sum += row[x];
        out[bx] += static_cast<float>(sum);
      }
    }
  }
  for (float& v : thumb) v /= kSamplesPerBlock;

  if (c.width == tw && c.height == th) {
    double diff = 0.0;
    for (size_t i = 0; i < thumb.size(); ++i) diff += std::abs(thumb[i] - c.thumbnail[i]);
    diff /= static_cast<double>(thumb.size());
    if (diff < options_.threshold_dn) {
      if (c.still_since_ns < 0) c.still_since_ns = timestamp_ns;
    } else {
      c.still_since_ns = -1;
    }
  } else {
    c.still_since_ns = -1;
  }
  c.thumbnail = std::move(thumb);
  c.width = tw;
  c.height = th;
}

void StillDetector::Reset(int camera) {
  if (camera < 0 || static_cast<size_t>(camera) >= cameras_.size()) return;
  cameras_[static_cast<size_t>(camera)] = Camera{};
}

void StillDetector::ResetAll() {
  for (Camera& c : cameras_) c = Camera{};
}

double StillDetector::StillSeconds(int camera, int64_t now_ns) const {
  if (camera < 0 || static_cast<size_t>(camera) >= cameras_.size()) return 0.0;
  const Camera& c = cameras_[static_cast<size_t>(camera)];
  if (c.still_since_ns < 0 || now_ns < c.still_since_ns) return 0.0;
  return static_cast<double>(now_ns - c.still_since_ns) * 1e-9;
}

bool StillDetector::Moving(int camera) const {
  if (camera < 0 || static_cast<size_t>(camera) >= cameras_.size()) return false;
  const Camera& c = cameras_[static_cast<size_t>(camera)];
  return c.width > 0 && c.still_since_ns < 0;
}

bool StillDetector::AllStill(int64_t now_ns) const {
  bool any = false;
  for (size_t i = 0; i < cameras_.size(); ++i) {
    if (cameras_[i].width == 0) continue;  // delivers nothing: not asked to be still
    any = true;
    if (StillSeconds(static_cast<int>(i), now_ns) < options_.still_seconds) return false;
  }
  return any;
}

}  // namespace rigcal::engine
