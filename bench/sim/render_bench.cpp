// SPDX-License-Identifier: Apache-2.0
// Rendering speed of the simulator: one 1920x1080 frame of the default
// 8-camera scene, taken by the camera that sees the most markers, on one
// core. Run: build/release/bench/sim/bench_sim
#include <benchmark/benchmark.h>

#include "calib/sim/renderer.h"
#include "calib/sim/scene.h"

namespace rigcal {
namespace {

struct BusiestView {
  SyntheticScene scene;
  size_t batch = 0, epoch = 0, camera = 0;
  size_t markers = 0;
};

const BusiestView& View() {
  static const BusiestView view = [] {
    SceneOptions options;
    options.network.num_batches = 1;
    BusiestView v{MakeSyntheticScene(options).value()};
    for (size_t e = 0; e < v.scene.observations[0].size(); ++e) {
      for (size_t c = 0; c < v.scene.observations[0][e].size(); ++c) {
        if (v.scene.observations[0][e][c].size() > v.markers) {
          v.markers = v.scene.observations[0][e][c].size();
          v.epoch = e;
          v.camera = c;
        }
      }
    }
    return v;
  }();
  return view;
}

void BM_RenderFrame1920x1080(benchmark::State& state) {
  const BusiestView& v = View();
  RenderOptions options;
  options.supersampling = static_cast<int>(state.range(0));
  uint64_t seed = 1;
  for (auto _ : state) {
    auto image = RenderImage(v.scene.field, v.scene.rig.cameras[v.camera],
                             v.scene.WorldFromCam(v.batch, v.epoch, v.camera), options, seed++);
    benchmark::DoNotOptimize(image);
  }
  state.counters["markers"] = static_cast<double>(v.markers);
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderFrame1920x1080)->Arg(4)->Arg(8)->Unit(benchmark::kMillisecond);

void BM_EncodeFrame1920x1080(benchmark::State& state) {
  const BusiestView& v = View();
  const cv::Mat image =
      RenderImage(v.scene.field, v.scene.rig.cameras[v.camera],
                  v.scene.WorldFromCam(v.batch, v.epoch, v.camera), RenderOptions{}, 1)
          .value();
  const auto format = static_cast<ImageFormat>(state.range(0));
  for (auto _ : state) {
    auto bytes = EncodeImage(image, format);
    benchmark::DoNotOptimize(bytes);
  }
  state.SetLabel(ImageFormatExtension(format));
}
BENCHMARK(BM_EncodeFrame1920x1080)
    ->Arg(static_cast<int>(ImageFormat::kPng))
    ->Arg(static_cast<int>(ImageFormat::kJpeg))
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rigcal

BENCHMARK_MAIN();
