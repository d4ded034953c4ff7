// SPDX-License-Identifier: Apache-2.0
// Detect + decode + label on a 1920x1080 frame holding 112 markers, beside
// OpenCV ArUco's detectMarkers on a 1920x1080 frame holding 112 ArUco
// markers of the same size and spacing. One thread, as in the daemon (one
// frame per core). Also: the decoder on hard views of the simulator (oblique,
// rolled, wide-angle, JPEG; calib/sim/hard_views.h), the mean over a few.
//
//   build/release/bench/decode/decode_bench

#include <benchmark/benchmark.h>

#include <opencv2/aruco.hpp>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "calib/decode/detect.h"
#include "calib/sim/hard_views.h"
#include "tests/calib/decode/synthetic.h"

namespace {

constexpr int kCols = 14, kRows = 8;  // 112 markers

struct OurFrame {
  rigcal::Field field;
  cv::Mat image;
  OurFrame() {
    rigcal::testing::PlaneScene s;
    s.width = 1920;
    s.height = 1080;
    std::vector<std::array<int, 3>> coded;
    for (int k = 0; k < 8; ++k) coded.push_back({(k * 5 + 1) % kCols, k, k * 7});
    field = rigcal::testing::GridField(&s, kCols, kRows, coded);
    s.image_from_plane = rigcal::testing::LookAtPlane(
        1500, s.width, s.height, {0.5 * 40 * (kCols - 1), 0.5 * 40 * (kRows - 1)}, 470, 6.0, 10.0,
        3.0);
    image = rigcal::testing::Render(s);
  }
};

const OurFrame& Ours() {
  static const OurFrame frame;
  return frame;
}

cv::Mat ArucoFrame(const cv::Ptr<cv::aruco::Dictionary>& dict) {
  cv::Mat img(1080, 1920, CV_8U, cv::Scalar(210));
  const int side = 64, pitch = 128;
  for (int r = 0; r < kRows; ++r) {
    for (int c = 0; c < kCols; ++c) {
      cv::Mat marker;
      cv::aruco::drawMarker(dict, r * kCols + c, side, marker, 1);
      marker = marker * (185.0 / 255.0) + 25;
      marker.copyTo(img(cv::Rect(60 + c * pitch, 40 + r * pitch, side, side)));
    }
  }
  cv::Mat f;
  img.convertTo(f, CV_32F);
  cv::GaussianBlur(f, f, cv::Size(0, 0), 0.7);
  cv::Mat noise(f.size(), CV_32F);
  cv::randn(noise, 0, 2);
  f += noise;
  f.convertTo(img, CV_8U);
  return img;
}

void BM_RigcalDetectDecodeLabel(benchmark::State& state) {
  cv::setNumThreads(1);
  const OurFrame& frame = Ours();
  size_t labelled = 0;
  for (auto _ : state) {
    auto d = rigcal::DetectMarkers(frame.image, frame.field);
    benchmark::DoNotOptimize(d);
    labelled = d.ok() ? d->markers.size() : 0;
  }
  state.counters["markers_labelled"] = static_cast<double>(labelled);
}
BENCHMARK(BM_RigcalDetectDecodeLabel)->Unit(benchmark::kMillisecond)->UseRealTime();

struct HardFrames {
  rigcal::Field field;
  std::vector<cv::Mat> images;
  HardFrames() {
    const auto scene = rigcal::MakeHardViews({}, 1);
    if (!scene.ok()) return;
    field = scene->field_file;
    for (size_t v = 0; v < 8; ++v) {
      auto image = rigcal::RenderHardView(*scene, v * 5);
      if (image.ok()) images.push_back(*image);
    }
  }
};

void BM_RigcalHardViews(benchmark::State& state) {
  cv::setNumThreads(1);
  static const HardFrames frames;
  size_t labelled = 0, k = 0;
  for (auto _ : state) {
    if (frames.images.empty()) {
      state.SkipWithError("no hard views");
      break;
    }
    auto d = rigcal::DetectMarkers(frames.images[k++ % frames.images.size()], frames.field);
    benchmark::DoNotOptimize(d);
    labelled += d.ok() ? d->markers.size() : 0;
  }
  state.counters["markers_labelled_per_frame"] =
      benchmark::Counter(static_cast<double>(labelled), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_RigcalHardViews)->Unit(benchmark::kMillisecond);

void BM_ArucoDetectMarkers(benchmark::State& state) {
  cv::setNumThreads(1);
  const auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_250);
  const cv::Mat img = ArucoFrame(dict);
  const auto params = cv::aruco::DetectorParameters::create();
  size_t found = 0;
  for (auto _ : state) {
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(img, dict, corners, ids, params);
    benchmark::DoNotOptimize(corners);
    found = ids.size();
  }
  state.counters["markers_found"] = static_cast<double>(found);
}
BENCHMARK(BM_ArucoDetectMarkers)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
