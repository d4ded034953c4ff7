// SPDX-License-Identifier: Apache-2.0
// rigcald's capture loop while epochs decode: frames the cameras delivered,
// frames dropped (no buffer was queued when they came: the loop was not
// servicing the cameras) and epochs stored.
//
//   CaptureWhileDecoding/cameras:8/interval_ms:N/load:L: the virtual rig
//     (mock webcams on the real-time clock, 1920x1080 MJPEG renders at 30 fps,
//     4 buffers each, one pose), rigcald triggering every N ms, markers
//     decoded on the daemon's worker pool (one thread per core), until 6
//     epochs are stored; L threads spin meanwhile, as other work on a loaded
//     rig computer would (L = 2 on this 2-core machine: decoding gets about
//     half the CPU it gets when idle);
//   .../preview_hz:P: previews (every camera's latest frame decoded with its
//     markers, for the live figures and the field page) P times a second;
//     0 is the loop as it was before previews.
//
// Wall-clock figures: the mock serves frames in real time, so this shows what
// a rig computer's loop sees. Counters: frames and drops summed over the
// cameras, drops_per_epoch, epochs stored, and triggers skipped because too
// many epochs were still decoding.
// Run: build/ci/bench/engine/bench_engine
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>
#include <vector>

#include "engine/rig_engine.h"
#include "engine/virtual_rig/virtual_rig.h"

namespace rigcal::engine {
namespace {

namespace fs = std::filesystem;

constexpr int kEpochs = 6;

void CaptureWhileDecoding(benchmark::State& state) {
  const int cameras = static_cast<int>(state.range(0));
  const double interval_s = static_cast<double>(state.range(1)) * 1e-3;
  const int load_threads = static_cast<int>(state.range(2));
  const double preview_hz = static_cast<double>(state.range(3));
  auto rig = engine::MakeVirtualRig(engine::ScaledVirtualRig(cameras, 1920, 1080, 1, 1));
  if (!rig.ok() || !rig->generator->WaitUntilReady().ok()) {
    state.SkipWithError("virtual rig failed");
    return;
  }
  const fs::path dir =
      fs::temp_directory_path() / ("rigcal_bench_daemon_" + std::to_string(::getpid()));
  double frames = 0, drops = 0, epochs = 0, skipped = 0, previews = 0;
  std::atomic<bool> loaded{true};
  std::vector<std::thread> load;
  for (int i = 0; i < load_threads; ++i) {
    load.emplace_back([&loaded] {
      volatile uint64_t spin = 0;
      while (loaded.load(std::memory_order_relaxed)) spin = spin + 1;
    });
  }
  for (auto _ : state) {
    fs::remove_all(dir);
    DaemonConfig config;
    config.field = dir / "field.csv";
    config.output = dir / "sessions";
    config.calibration = dir / "calibration";
    config.trigger = TriggerMode::kInterval;
    config.interval_s = interval_s;
    config.live.preview_hz = preview_hz;
    config.pixel_size_mm = rig->scene->rig.cameras.front().geometry.pixel_size_mm;
    RigEngineOptions options;
    options.control_socket = false;
    RigEngine daemon(config, rig->field, engine::MakeVirtualGrabber(*rig), nullptr, options);
    std::atomic<bool> stop{false};
    int stored = 0;
    RigEngineCallbacks callbacks;
    callbacks.epoch_stored = [&](const std::string&) { stop = ++stored >= kEpochs; };
    daemon.AddObserver(&callbacks);
    if (Status st = daemon.Start(); !st.ok()) {
      state.SkipWithError(st.error().c_str());
      return;
    }
    daemon.Run(stop);
    const auto status = nlohmann::json::parse(daemon.StatusJson());
    daemon.Shutdown();
    for (const auto& cam : status["cameras"]) {
      frames += cam.value("frames", 0.0);
      drops += cam.value("drops", 0.0);
      if (cam.contains("preview")) previews = std::max(previews, cam["preview"].value("seq", 0.0));
    }
    epochs += status.value("epochs", 0.0);
    skipped += status.value("epochs_skipped_busy", 0.0);
  }
  loaded = false;
  for (std::thread& t : load) t.join();
  fs::remove_all(dir);
  state.counters["frames"] = benchmark::Counter(frames, benchmark::Counter::kAvgIterations);
  state.counters["drops"] = benchmark::Counter(drops, benchmark::Counter::kAvgIterations);
  state.counters["epochs"] = benchmark::Counter(epochs, benchmark::Counter::kAvgIterations);
  state.counters["drops_per_epoch"] = epochs > 0 ? drops / epochs : 0.0;
  state.counters["skipped_busy"] = benchmark::Counter(skipped, benchmark::Counter::kAvgIterations);
  // Camera previews decoded (the last sequence number handed out).
  state.counters["previews"] = benchmark::Counter(previews, benchmark::Counter::kAvgIterations);
}
BENCHMARK(CaptureWhileDecoding)
    ->ArgNames({"cameras", "interval_ms", "load", "preview_hz"})
    ->Args({8, 1000, 0, 0})
    ->Args({8, 1000, 0, 2})
    ->Args({8, 250, 0, 0})
    ->Args({8, 250, 0, 2})
    ->Args({8, 1000, 2, 0})
    ->Args({8, 1000, 2, 2})
    ->Args({8, 250, 2, 0})
    ->Args({8, 250, 2, 2})
    ->Args({8, 1000, 6, 0})
    ->Args({8, 1000, 6, 2})
    ->Iterations(1)
    ->UseRealTime()
    ->Unit(benchmark::kSecond);

}  // namespace
}  // namespace rigcal::engine

BENCHMARK_MAIN();
