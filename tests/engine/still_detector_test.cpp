// SPDX-License-Identifier: Apache-2.0
#include "engine/still_detector.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

namespace rigcal::engine {
namespace {

constexpr int kW = 320, kH = 240;
constexpr int64_t kFrameNs = 33'333'333;

// A textured scene shifted by `shift` pixels, with sensor noise.
std::vector<uint8_t> Scene(int shift, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, 2.0);
  std::vector<uint8_t> img(kW * kH);
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      const int xs = x + shift;
      const double v = ((xs / 20 + y / 20) % 2 ? 200.0 : 40.0) + noise(rng);
      img[y * kW + x] = static_cast<uint8_t>(std::clamp(v, 0.0, 255.0));
    }
  }
  return img;
}

TEST(StillDetector, StillSceneFiresAfterTheSetTimeAndMotionResetsIt) {
  StillDetector still(2, {.still_seconds = 1.0, .threshold_dn = 1.5});
  std::mt19937 rng(3);
  int64_t t = 0;
  EXPECT_FALSE(still.AllStill(t));
  for (int i = 0; i < 20; ++i, t += kFrameNs) {  // 0.66 s still
    for (int cam = 0; cam < 2; ++cam) still.AddFrame(cam, t, Scene(0, rng).data(), kW, kH, kW);
  }
  EXPECT_FALSE(still.AllStill(t));
  for (int i = 0; i < 20; ++i, t += kFrameNs) {
    for (int cam = 0; cam < 2; ++cam) still.AddFrame(cam, t, Scene(0, rng).data(), kW, kH, kW);
  }
  EXPECT_TRUE(still.AllStill(t));
  EXPECT_GT(still.StillSeconds(0, t), 1.0);

  // Camera 1 sees the scene move: no longer all still.
  still.AddFrame(1, t, Scene(7, rng).data(), kW, kH, kW);
  EXPECT_FALSE(still.AllStill(t));
  EXPECT_DOUBLE_EQ(still.StillSeconds(1, t), 0.0);
  EXPECT_GT(still.StillSeconds(0, t), 1.0);
}

TEST(StillDetector, ACameraWithoutFramesDoesNotHoldTheOthersBack) {
  StillDetector still(3, {.still_seconds = 0.2, .threshold_dn = 1.5});
  std::mt19937 rng(5);
  int64_t t = 0;
  for (int i = 0; i < 12; ++i, t += kFrameNs) {
    for (int cam = 0; cam < 2; ++cam) still.AddFrame(cam, t, Scene(0, rng).data(), kW, kH, kW);
  }
  EXPECT_TRUE(still.AllStill(t));
  still.ResetAll();
  EXPECT_FALSE(still.AllStill(t));
}

}  // namespace
}  // namespace rigcal::engine
