// SPDX-License-Identifier: Apache-2.0
// The self-calibration of an unsurveyed field beside the calibration against
// a survey (issue 31, item 4: "8 cameras x 40 epochs x 700 markers must stay
// a matter of seconds and of the same memory as the surveyed case"). The
// simulator's ring in a dense room (three walls and a floor, some 900
// markers, 170 mm grid), 40 epochs, 0.1 px of noise; the unsurveyed case
// moves every marker off its nominal position by σ 3 mm in the plane and
// 1.5 mm across and adds a scale bar. Timed: the initialisation, the
// adjustment (method B) and the covariance. Counters: markers, image
// points, sigma0 (px), and the peak resident memory (MB) of one such
// calibration run alone in a child process.
//
//   build/release/bench/adjust/self_calibration_bench --benchmark_counters_tabular=true
//   build/release/bench/adjust/self_calibration_bench --field-accuracy

#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <string_view>

#include "calib/adjust/adjustment.h"
#include "calib/adjust/initialise.h"
#include "calib/result/truth_comparison.h"
#include "calib/sim/unsurveyed.h"
#include "tests/calib/adjust/sim_data.h"

namespace rigcal {
namespace {

constexpr int kEpochs = 40;

struct Case {
  CalibrationData data;
  int master = 0;
  size_t markers = 0;
  std::map<uint16_t, Eigen::Vector3d> hanging;  // where the markers truly are
};

Case MakeCase(bool unsurveyed, double noise_px = 0.1) {
  auto scene = MakeSyntheticScene(testing::DenseRoomOptions(kEpochs));
  if (!scene.ok()) throw std::runtime_error(scene.error());
  Case out;
  out.master = scene->rig.master;
  out.markers = scene->field.truth.markers.size();
  if (!unsurveyed) {
    out.data = testing::CalibrationDataFromScene(*scene, NoisyObservations(*scene, noise_px, 3));
    return out;
  }
  const auto room = MakeUnsurveyedRoom(&*scene, UnsurveyedOptions{});
  if (!room.ok()) throw std::runtime_error(room.error());
  out.data = testing::CalibrationDataFromScene(*scene, NoisyObservations(*scene, noise_px, 3));
  for (const FieldMarker& m : scene->field.truth.markers) {
    if (m.position) out.hanging[m.code] = *m.position;
  }
  out.data.control = ControlPointsFromField(room->nominal);
  out.data.planes = room->nominal.planes;
  out.data.distances = room->nominal.distances;
  return out;
}

double Calibrate(const Case& c) {
  const auto start = Initialise(c.data, c.master);
  if (!start.ok()) throw std::runtime_error(start.error());
  AdjustmentOptions options;
  options.master = c.master;
  const auto result = Adjust(c.data, *start, options);
  if (!result.ok()) throw std::runtime_error(result.error());
  return result->sigma0_px;
}

// --field-accuracy: how close the self-calibrated field comes to where the
// markers hang (issue 31, item 8: "the estimated points within 0.10 mm RMS
// of the truth after a 7-parameter similarity"), for all points and by how
// many images see each, at the 0.1 px of the other figures and at the
// 0.02 px that rendered images measure to.
int PrintFieldAccuracy() {
  for (const double noise : {0.1, 0.02}) {
    const Case c = MakeCase(/*unsurveyed=*/true, noise);
    const auto start = Initialise(c.data, c.master);
    if (!start.ok()) throw std::runtime_error(start.error());
    AdjustmentOptions options;
    options.master = c.master;
    const auto result = Adjust(c.data, *start, options);
    if (!result.ok() || !result->field) throw std::runtime_error("no field estimate");
    std::map<uint16_t, int> images;
    for (const ObservedEpoch& e : c.data.epochs)
      for (const Shot& s : e.shots)
        for (const ImagePoint& p : s.points) ++images[p.code];
    std::printf("noise %.2f px: %zu epochs, sigma0 %.4f px\n", noise, c.data.epochs.size(),
                result->sigma0_px);
    for (const auto& [lo, hi] :
         std::vector<std::pair<int, int>>{{1, 1 << 30}, {1, 5}, {6, 11}, {12, 1 << 30}}) {
      std::map<uint16_t, EstimatedPoint> estimated;
      std::map<uint16_t, Eigen::Vector3d> truth;
      for (const FieldEstimate::Point& p : result->field->points) {
        const int n = images.count(p.code) ? images.at(p.code) : 0;
        if (n < lo || n > hi || !c.hanging.count(p.code)) continue;
        estimated[p.code] = {p.xyz_mm, p.sigma_mm};
        truth[p.code] = c.hanging.at(p.code);
      }
      const auto compared = CompareFieldPoints(estimated, truth);
      const std::string band =
          hi > 1000 ? (lo == 1 ? "all points" : "seen in >= " + std::to_string(lo) + " images")
                    : "seen in " + std::to_string(lo) + "-" + std::to_string(hi) + " images";
      if (!compared.ok()) {
        std::printf("  %-24s: %zu points\n", band.c_str(), estimated.size());
        continue;
      }
      std::printf(
          "  %-24s: %4zu points, %.3f mm RMS after a similarity, largest %.3f mm, "
          "error/sigma RMS %.2f\n",
          band.c_str(), compared->points, compared->rms_mm, compared->largest_mm,
          compared->error_over_sigma_rms);
    }
  }
  return 0;
}

// One calibration in a process of its own (this executable again, with
// --peak-memory-of=0|1): its peak resident memory (MB), the scene built
// there too, as a user's run would. A fork would inherit the thread pools
// of the runs before it.
double PeakMemoryMb(bool unsurveyed) {
  const std::string command =
      "/proc/" + std::to_string(getpid()) + "/exe --peak-memory-of=" + (unsurveyed ? "1" : "0");
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return -1.0;
  double mb = -1.0;
  if (std::fscanf(pipe, "%lf", &mb) != 1) mb = -1.0;
  if (pclose(pipe) != 0) mb = -1.0;
  return mb;
}

void BM_Calibrate(benchmark::State& state) {
  const bool unsurveyed = state.range(0) != 0;
  state.SetLabel(unsurveyed ? "unsurveyed (self-calibrating)" : "surveyed");
  const Case c = MakeCase(unsurveyed);
  size_t points = 0;
  for (const ObservedEpoch& e : c.data.epochs)
    for (const Shot& s : e.shots) points += s.points.size();
  double sigma0 = 0.0;
  for (auto _ : state) sigma0 = Calibrate(c);
  state.counters["epochs"] = static_cast<double>(c.data.epochs.size());
  state.counters["markers"] = static_cast<double>(c.markers);
  state.counters["image_points"] = static_cast<double>(points);
  state.counters["sigma0_px"] = sigma0;
  state.counters["peak_MB"] = PeakMemoryMb(unsurveyed);
}
BENCHMARK(BM_Calibrate)
    ->Arg(0)
    ->Arg(1)
    ->ArgNames({"unsurveyed"})
    ->Unit(benchmark::kMillisecond)
    ->Iterations(2);

}  // namespace
}  // namespace rigcal

int main(int argc, char** argv) {
  const std::string_view flag = "--peak-memory-of=";
  if (argc == 2 && std::string_view(argv[1]).substr(0, flag.size()) == flag) {
    rigcal::Calibrate(rigcal::MakeCase(std::string_view(argv[1]).substr(flag.size()) == "1"));
    rusage usage{};
    getrusage(RUSAGE_SELF, &usage);
    std::printf("%.1f\n", static_cast<double>(usage.ru_maxrss) / 1024.0);
    return 0;
  }
  if (argc == 2 && std::string_view(argv[1]) == "--field-accuracy") {
    return rigcal::PrintFieldAccuracy();
  }
  if (argc == 2 && std::string_view(argv[1]) == "--phases") {
    for (const bool unsurveyed : {false, true}) {
      const rigcal::Case c = rigcal::MakeCase(unsurveyed);
      const auto t0 = std::chrono::steady_clock::now();
      const auto start = rigcal::Initialise(c.data, c.master);
      const auto t1 = std::chrono::steady_clock::now();
      rigcal::AdjustmentOptions options;
      options.master = c.master;
      options.compute_covariance = false;
      const auto a = rigcal::Adjust(c.data, *start, options);
      const auto t2 = std::chrono::steady_clock::now();
      options.compute_covariance = true;
      const auto b = rigcal::Adjust(c.data, *start, options);
      const auto t3 = std::chrono::steady_clock::now();
      const auto ms = [](auto d) { return std::chrono::duration<double, std::milli>(d).count(); };
      std::printf("%s: initialise %.0f ms, adjust %.0f ms, adjust with covariance %.0f ms\n",
                  unsurveyed ? "unsurveyed" : "surveyed", ms(t1 - t0), ms(t2 - t1), ms(t3 - t2));
      (void)a;
      (void)b;
    }
    return 0;
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
