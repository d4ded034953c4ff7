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
  sim::SyntheticScene scene;
  CalibrationData data;
  double points_per_image = 0.0;
  int images = 0;
};

// 8-camera ring, one batch of `epochs` / 4 stations x 4 headings, 0.1 px noise,
// a 170 mm grid on the simulator's room.
const BenchData& Data(int epochs) {
  static std::map<int, std::unique_ptr<BenchData>> cache;
  auto& entry = cache[epochs];
  if (!entry) {
    sim::SceneOptions options = testing::SmallSceneOptions(7, 1, epochs / 4);
    options.network.station_radius_mm = 600.0;
    // The paper's room with a denser grid: about 100 markers per image.
    options.field.pitch_mm = 170.0;
    options.field.sheet_side_mm = 150.0;
    options.field.coded_radius_mm = 40.0;
    options.field.common_side_mm = 60.0;
    options.field.walls = {{18, 90.0}, {24, 90.0}, {18, 90.0}};
    options.field.wall_rows = 13;
    options.field.floor_rows = 6;
    auto scene = sim::MakeSyntheticScene(options);
    if (!scene.ok()) throw std::runtime_error(scene.error());
    entry = std::make_unique<BenchData>();
    entry->scene = std::move(*scene);
    entry->data = testing::CalibrationDataFromScene(entry->scene, sim::NoisyObservations(entry->scene, 0.1, 3));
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
  for (auto _ : state) {
    const auto start = Initialise(d.data, 0);
    if (!start.ok()) state.SkipWithError(start.error().c_str());
    AdjustmentOptions options;
    options.compute_covariance = state.range(1) != 0;
    const auto result = Adjust(d.data, *start, options);
    if (!result.ok()) state.SkipWithError(result.error().c_str());
    sigma0 = result->sigma0_px;
  }
  SetCounters(state, d);
  state.counters["sigma0"] = sigma0;
}
BENCHMARK(BM_MethodB)
    ->ArgsProduct({{12, 20, 40, 100, 200}, {1}})
    ->Args({40, 0})
    ->ArgNames({"epochs", "cov"})
    ->Unit(benchmark::kMillisecond);

// OpenCV's calibrateCamera on the same observations, the 8 cameras one by
// one (it has no rig model). A non-planar target needs a start for K: the
// principal distance of our initialisation is given (not timed); OpenCV's
// own 5-parameter distortion.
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
  for (auto _ : state) {
    rms_sum = 0.0;
    for (int cam = 0; cam < m; ++cam) {
      const ImageGeometry& g = d.data.cameras[static_cast<size_t>(cam)];
      const double f_px = start->interiors[static_cast<size_t>(cam)][kF] / g.pixel_size_mm;
      cv::Mat k = (cv::Mat_<double>(3, 3) << f_px, 0, 0.5 * (g.width - 1), 0, f_px, 0.5 * (g.height - 1), 0, 0, 1);
      cv::Mat dist = cv::Mat::zeros(5, 1, CV_64F);
      std::vector<cv::Mat> rvecs, tvecs;
      rms_sum += cv::calibrateCamera(object[static_cast<size_t>(cam)], image[static_cast<size_t>(cam)],
                                     cv::Size(g.width, g.height), k, dist, rvecs, tvecs,
                                     cv::CALIB_USE_INTRINSIC_GUESS);
    }
  }
  SetCounters(state, d);
  state.counters["rms_px"] = rms_sum / m;
}
BENCHMARK(BM_OpenCvCalibrateCamera)->Arg(12)->Arg(40)->Arg(200)->ArgName("epochs")->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rigcal

BENCHMARK_MAIN();
