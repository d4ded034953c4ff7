// Method B (rig adjustment) on simulator observations, 8 cameras x N epochs,
// beside OpenCV calibrateCamera run on the same observations one camera at a
// time. Figures: wall time per full calibration; counters: epochs, images,
// image points per image, sigma0.
//
//   build/release/bench/adjust/adjust_bench --benchmark_counters_tabular=true

#include <benchmark/benchmark.h>

#include <map>
#include <memory>
#include <opencv2/calib3d.hpp>

#include "calib/adjust/adjustment.h"
#include "tests/calib/adjust/sim_data.h"

namespace rigcal {
namespace {

struct BenchData {
  CalibrationData data;
  double points_per_image = 0.0;
  int images = 0;
};

// testing::DenseRoomData: the 8-camera ring, `epochs` epochs, 0.1 px noise,
// about 100 markers per image.
const BenchData& Data(int epochs) {
  static std::map<int, std::unique_ptr<BenchData>> cache;
  auto& entry = cache[epochs];
  if (!entry) {
    entry = std::make_unique<BenchData>();
    entry->data = testing::DenseRoomData(epochs);
    size_t points = 0;
    for (const ObservedEpoch& e : entry->data.epochs) {
      for (const Shot& s : e.shots) {
        if (s.points.size() < static_cast<size_t>(kMinPointsPerShot)) continue;
        points += s.points.size();
        ++entry->images;
      }
    }
    entry->points_per_image = static_cast<double>(points) / entry->images;
  }
  return *entry;
}

void SetCounters(benchmark::State& state, const BenchData& d) {
  state.counters["epochs"] = static_cast<double>(d.data.epochs.size());
  state.counters["images"] = d.images;
  state.counters["pts/img"] = d.points_per_image;
}

// Initialisation (DLT, resection, rig start) + method B with variance
// components, robust weights and the covariance of every interior and
// relative parameter: what `rigcal calibrate` does.
void BM_MethodB(benchmark::State& state) {
  const BenchData& d = Data(static_cast<int>(state.range(0)));
  double sigma0 = 0.0;
  int iterations = 0, solves = 0;
  for (auto _ : state) {
    const auto start = Initialise(d.data, 0);
    if (!start.ok()) {
      state.SkipWithError(start.error().c_str());
      break;
    }
    AdjustmentOptions options;
    options.compute_covariance = state.range(1) != 0;
    const auto result = Adjust(d.data, *start, options);
    if (!result.ok()) {
      state.SkipWithError(result.error().c_str());
      break;
    }
    sigma0 = result->sigma0_px;
    iterations = result->iterations;
    solves = result->reweightings;
  }
  SetCounters(state, d);
  state.counters["sigma0"] = sigma0;
  state.counters["solves"] = solves;
  state.counters["iterations"] = iterations;
}
BENCHMARK(BM_MethodB)
    ->ArgsProduct({{10, 20, 40, 100, 200}, {1}})
    ->Args({40, 0})
    ->ArgNames({"epochs", "cov"})
    ->Unit(benchmark::kMillisecond);

// The initialisation alone (DLT, resections, rotation averaging): the part
// of BM_MethodB before the adjustment.
void BM_Initialise(benchmark::State& state) {
  const BenchData& d = Data(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    const auto start = Initialise(d.data, 0);
    if (!start.ok()) {
      state.SkipWithError(start.error().c_str());
      break;
    }
  }
  SetCounters(state, d);
}
BENCHMARK(BM_Initialise)->Arg(40)->ArgName("epochs")->Unit(benchmark::kMillisecond);

// OpenCV's calibrateCamera on the same observations, the 8 cameras one by
// one (it has no rig model). A non-planar target needs a start for K: the
// principal distance of our initialisation is given (not timed); OpenCV's
// own 5-parameter distortion. Counter `converged`: cameras whose RMS
// reprojection error came below 1 px (OpenCV's start of the exterior
// orientations, a DLT per view, fails on views that see little depth; the
// default 30 iterations run either way, so the time is comparable).
void BM_OpenCvCalibrateCamera(benchmark::State& state) {
  const BenchData& d = Data(static_cast<int>(state.range(0)));
  const auto start = Initialise(d.data, 0);
  if (!start.ok()) {
    state.SkipWithError(start.error().c_str());
    return;
  }
  const int m = d.data.num_cameras();
  std::vector<std::vector<std::vector<cv::Point3f>>> object(static_cast<size_t>(m));
  std::vector<std::vector<std::vector<cv::Point2f>>> image(static_cast<size_t>(m));
  for (const ObservedEpoch& e : d.data.epochs) {
    for (const Shot& s : e.shots) {
      if (s.points.size() < static_cast<size_t>(kMinPointsPerShot)) continue;
      std::vector<cv::Point3f> o;
      std::vector<cv::Point2f> i;
      for (const ImagePoint& p : s.points) {
        const ControlPoint* cp = d.data.FindControl(p.code);
        if (!cp) continue;
        o.emplace_back(static_cast<float>(cp->position.x()), static_cast<float>(cp->position.y()),
                       static_cast<float>(cp->position.z()));
        i.emplace_back(static_cast<float>(p.pixel.x()), static_cast<float>(p.pixel.y()));
      }
      if (o.size() < static_cast<size_t>(kMinPointsPerShot)) continue;
      object[static_cast<size_t>(s.camera)].push_back(o);
      image[static_cast<size_t>(s.camera)].push_back(i);
    }
  }
  double rms_sum = 0.0;
  int converged = 0;
  for (auto _ : state) {
    rms_sum = 0.0;
    converged = 0;
    for (int cam = 0; cam < m; ++cam) {
      const ImageGeometry& g = d.data.cameras[static_cast<size_t>(cam)];
      const double f_px = start->interiors[static_cast<size_t>(cam)][kF] / g.pixel_size_mm;
      cv::Mat k = (cv::Mat_<double>(3, 3) << f_px, 0, 0.5 * (g.width - 1), 0, f_px,
                   0.5 * (g.height - 1), 0, 0, 1);
      cv::Mat dist = cv::Mat::zeros(5, 1, CV_64F);
      std::vector<cv::Mat> rvecs, tvecs;
      const double rms = cv::calibrateCamera(
          object[static_cast<size_t>(cam)], image[static_cast<size_t>(cam)],
          cv::Size(g.width, g.height), k, dist, rvecs, tvecs, cv::CALIB_USE_INTRINSIC_GUESS);
      rms_sum += rms;
      converged += rms < 1.0;
    }
  }
  SetCounters(state, d);
  state.counters["rms_px"] = rms_sum / m;
  state.counters["converged"] = converged;
}
BENCHMARK(BM_OpenCvCalibrateCamera)
    ->Arg(10)
    ->Arg(40)
    ->Arg(200)
    ->ArgName("epochs")
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rigcal

BENCHMARK_MAIN();
