// SPDX-License-Identifier: Apache-2.0
// Capture costs on one core, with the mock V4L2 kernel on a virtual clock (no
// sleeping: the figures are CPU time, not waiting for frames).
//   CaptureLoop/8cams_1080p30_mjpeg: the grabber's poll loop per frame, eight
//     cameras at 30 fps 1920x1080 MJPG, decode excluded; includes the mock's
//     filling of each buffer (a memcpy standing in for the USB DMA) and the
//     epoch's copy of each frame.
//   MockDeviceOnly: the mock's share of that (DQBUF/QBUF and buffer fill, no
//     grabber), to tell the loop's own cost from the stand-in kernel's.
//   MjpegLumaDecode/1080p: one 1920x1080 4:2:2 webcam-like JPEG to luma.
// Run: build/release/bench/capture/bench_capture
#include <benchmark/benchmark.h>

#include <fcntl.h>

#include "capture/grabber.h"
#include "capture/luma.h"
#include "capture/mock/mock_v4l2.h"

namespace rigcal::capture {
namespace {

constexpr uint32_t kWidth = 1920, kHeight = 1080;
constexpr FourCc kMjpg = MakeFourCc('M', 'J', 'P', 'G');

// A frame with texture everywhere (a ramp with fine noise), so the JPEG is
// as big as a webcam's 1080p MJPEG (a few hundred kB), not a flat few kB.
const std::vector<uint8_t>& WebcamLikeJpeg() {
  static const std::vector<uint8_t> jpeg = [] {
    std::vector<uint8_t> pixels(static_cast<size_t>(kWidth) * kHeight);
    uint32_t state = 12345;
    for (uint32_t y = 0; y < kHeight; ++y) {
      for (uint32_t x = 0; x < kWidth; ++x) {
        state = state * 1664525u + 1013904223u;
        pixels[static_cast<size_t>(y) * kWidth + x] =
            static_cast<uint8_t>(((x + y) / 8 + (state >> 28)) & 0xff);
      }
    }
    return EncodeGreyJpeg(pixels, kWidth, kHeight, 85, JpegLayout::kYcbcr422).value();
  }();
  return jpeg;
}

std::shared_ptr<FrameGenerator> Generator() {
  return std::make_shared<JpegFileGenerator>(std::vector<std::vector<uint8_t>>{WebcamLikeJpeg()});
}

void CaptureLoop(benchmark::State& state) {
  MockV4l2Io io(Generator());
  std::vector<CameraConfig> configs;
  for (int i = 0; i < 8; ++i) {
    MockCameraSpec spec;
    spec.phase_ns = 33'333'333LL * i / 8;
    const std::string path = "/dev/video" + std::to_string(i);
    io.AddCamera(path, spec);
    CameraConfig c;
    c.id = "cam" + std::to_string(i);
    c.path = path;
    c.pixel_format = kMjpg;
    c.width = kWidth;
    c.height = kHeight;
    configs.push_back(c);
  }
  V4l2Grabber grabber(io, configs);
  if (Status s = grabber.Start(); !s.ok()) {
    state.SkipWithError(s.error().c_str());
    return;
  }
  GrabbedEpoch epoch;
  uint64_t frames = 0;
  for (auto _ : state) {
    if (grabber.GrabEpoch(&epoch, 1'000'000'000) != 0) {
      state.SkipWithError("no epoch");
      return;
    }
    frames += epoch.frames.size();
    benchmark::DoNotOptimize(epoch.frames.data());
  }
  state.SetItemsProcessed(static_cast<int64_t>(frames));
  // Seconds per frame (printed with an SI prefix: "14u" is 14 microseconds).
  state.counters["time_per_frame"] = benchmark::Counter(
      static_cast<double>(frames), benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
  state.counters["jpeg_kB"] = static_cast<double>(WebcamLikeJpeg().size()) / 1024.0;
  uint64_t dropped = 0;
  for (const CameraStats& s : grabber.Stats()) dropped += s.dropped;
  state.counters["dropped"] = static_cast<double>(dropped);
}
BENCHMARK(CaptureLoop)->Name("CaptureLoop/8cams_1080p30_mjpeg")->Unit(benchmark::kMicrosecond);

void MockDeviceOnly(benchmark::State& state) {
  MockV4l2Io io(Generator());
  io.AddCamera("/dev/video0");
  V4l2Device device(io);
  Format f{kMjpg, kWidth, kHeight};
  if (device.Open("/dev/video0") < 0 || device.SetFormat(&f) < 0 || device.StartStreaming(4) < 0) {
    state.SkipWithError("mock device setup failed");
    return;
  }
  for (auto _ : state) {
    io.AdvanceTime(33'333'334);
    Frame frame;
    if (device.DequeueFrame(&frame) != 0 || device.RequeueFrame(frame.index) != 0) {
      state.SkipWithError("no frame");
      return;
    }
    benchmark::DoNotOptimize(frame.data.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(MockDeviceOnly)->Unit(benchmark::kMicrosecond);

void MjpegLumaDecode(benchmark::State& state) {
  const std::vector<uint8_t>& jpeg = WebcamLikeJpeg();
  LumaDecoder decoder;
  LumaImage image;
  const Format f{kMjpg, kWidth, kHeight, 0, 0};
  for (auto _ : state) {
    if (Status s = decoder.Decode(f, jpeg, &image); !s.ok()) {
      state.SkipWithError(s.error().c_str());
      return;
    }
    benchmark::DoNotOptimize(image.pixels.data());
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["jpeg_kB"] = static_cast<double>(jpeg.size()) / 1024.0;
}
BENCHMARK(MjpegLumaDecode)->Name("MjpegLumaDecode/1080p")->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rigcal::capture

BENCHMARK_MAIN();
