// SPDX-License-Identifier: Apache-2.0
// Method B (rig adjustment) on simulator observations, 8 cameras x N epochs,
// beside OpenCV calibrateCamera run on the same observations one camera at a
// time. Figures: wall time per full calibration; counters: epochs, images,
// image points per image, sigma0.
//
//   build/release/bench/adjust/adjust_bench --benchmark_counters_tabular=true

#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <memory>
#include <opencv2/calib3d.hpp>
#include <string>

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
BENCHMARK(BM_Initialise)
    ->Arg(10)
    ->Arg(40)
    ->Arg(200)
    ->ArgName("epochs")
    ->Unit(benchmark::kMillisecond);

// The adjustment alone from the initialisation's start (not timed): the part
// of BM_MethodB after the start, with (cov 1) and without the covariance.
void BM_Adjust(benchmark::State& state) {
  const BenchData& d = Data(static_cast<int>(state.range(0)));
  const auto start = Initialise(d.data, 0);
  if (!start.ok()) {
    state.SkipWithError(start.error().c_str());
    return;
  }
  AdjustmentOptions options;
  options.compute_covariance = state.range(1) != 0;
  int iterations = 0, solves = 0;
  for (auto _ : state) {
    const auto result = Adjust(d.data, *start, options);
    if (!result.ok()) {
      state.SkipWithError(result.error().c_str());
      break;
    }
    iterations = result->iterations;
    solves = result->solves;
  }
  SetCounters(state, d);
  state.counters["solves"] = solves;
  state.counters["iterations"] = iterations;
}
BENCHMARK(BM_Adjust)
    ->ArgsProduct({{10, 40, 200}, {0, 1}})
    ->ArgNames({"epochs", "cov"})
    ->Unit(benchmark::kMillisecond);

// OpenCV's calibrateCamera on the same observations, the 8 cameras one by
// one (it has no rig model). A non-planar target needs a start for K: the
// principal distance of our initialisation is given (not timed); OpenCV's
// own 5-parameter distortion and its default 30 iterations.
// One camera's views as calibrateCamera takes them, built before timing.
struct OpenCvCamera {
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
};

std::vector<OpenCvCamera> OpenCvViews(const CalibrationData& data) {
  std::vector<OpenCvCamera> cameras(static_cast<size_t>(data.num_cameras()));
  for (const ObservedEpoch& e : data.epochs) {
    for (const Shot& s : e.shots) {
      std::vector<cv::Point3f> object;
      std::vector<cv::Point2f> image;
      for (const ImagePoint& p : s.points) {
        const ControlPoint* cp = data.FindControl(p.code);
        if (!cp) continue;
        object.emplace_back(static_cast<float>(cp->position.x()),
                            static_cast<float>(cp->position.y()),
                            static_cast<float>(cp->position.z()));
        image.emplace_back(static_cast<float>(p.pixel.x()), static_cast<float>(p.pixel.y()));
      }
      if (object.size() < static_cast<size_t>(kMinPointsPerShot)) continue;
      OpenCvCamera& camera = cameras[static_cast<size_t>(s.camera)];
      camera.object.push_back(std::move(object));
      camera.image.push_back(std::move(image));
    }
  }
  return cameras;
}

// calibrateCamera's RMS reprojection error (px); each view's own RMS into
// *view_rms_px when it is given (outside the timed runs).
double OpenCvCalibrate(const OpenCvCamera& camera, const ImageGeometry& g, double f_mm,
                       std::vector<double>* view_rms_px = nullptr) {
  const double f_px = f_mm / g.pixel_size_mm;
  cv::Mat k = (cv::Mat_<double>(3, 3) << f_px, 0, 0.5 * (g.width - 1), 0, f_px,
               0.5 * (g.height - 1), 0, 0, 1);
  cv::Mat dist = cv::Mat::zeros(5, 1, CV_64F);
  std::vector<cv::Mat> rvecs, tvecs;
  const double rms = cv::calibrateCamera(camera.object, camera.image, cv::Size(g.width, g.height),
                                         k, dist, rvecs, tvecs, cv::CALIB_USE_INTRINSIC_GUESS);
  if (view_rms_px) {
    view_rms_px->clear();
    for (size_t v = 0; v < camera.object.size(); ++v) {
      std::vector<cv::Point2f> projected;
      cv::projectPoints(camera.object[v], rvecs[v], tvecs[v], k, dist, projected);
      double sum = 0.0;
      for (size_t j = 0; j < projected.size(); ++j) {
        const cv::Point2f d = projected[j] - camera.image[v][j];
        sum += d.dot(d);
      }
      view_rms_px->push_back(std::sqrt(sum / static_cast<double>(projected.size())));
    }
  }
  return rms;
}

constexpr double kConvergedRmsPx = 1.0;

// The timed part of both OpenCV benchmarks: the 8 cameras one by one.
// Counter `converged`: cameras whose RMS reprojection error came below 1 px.
void TimeOpenCv(benchmark::State& state, const BenchData& d, const InitialState& start,
                const std::vector<OpenCvCamera>& cameras) {
  double rms_sum = 0.0;
  int converged = 0;
  for (auto _ : state) {
    rms_sum = 0.0;
    converged = 0;
    for (size_t cam = 0; cam < cameras.size(); ++cam) {
      const double rms =
          OpenCvCalibrate(cameras[cam], d.data.cameras[cam], start.interiors[cam][kF]);
      rms_sum += rms;
      converged += rms < kConvergedRmsPx;
    }
  }
  SetCounters(state, d);
  state.counters["rms_px"] = rms_sum / static_cast<double>(cameras.size());
  state.counters["converged"] = converged;
}

// Every view. OpenCV starts each view's exterior orientation on its own (a
// DLT per view, then Levenberg-Marquardt); on views that see little depth
// (5 of 56 at 10 epochs, 24 of 221 at 40) this start lands in a wrong
// minimum, and their errors of tens of px keep the camera from converging.
// Its 30 iterations run either way.
void BM_OpenCvCalibrateCamera(benchmark::State& state) {
  const BenchData& d = Data(static_cast<int>(state.range(0)));
  const auto start = Initialise(d.data, 0);
  if (!start.ok()) {
    state.SkipWithError(start.error().c_str());
    return;
  }
  TimeOpenCv(state, d, *start, OpenCvViews(d.data));
}
BENCHMARK(BM_OpenCvCalibrateCamera)
    ->Arg(10)
    ->Arg(20)
    ->Arg(40)
    ->Arg(100)
    ->Arg(200)
    ->ArgName("epochs")
    ->Unit(benchmark::kMillisecond);

// OpenCV at its best: only the views whose start it gets right. An untimed
// first run finds the views left above 1 px; the timed runs leave them out,
// as a user would after looking at the per-view errors. Counter `views_out`:
// views left out over the 8 cameras. Where a camera keeps no view, the
// benchmark says so and is skipped.
void BM_OpenCvCalibrateCameraStartableViews(benchmark::State& state) {
  const BenchData& d = Data(static_cast<int>(state.range(0)));
  const auto start = Initialise(d.data, 0);
  if (!start.ok()) {
    state.SkipWithError(start.error().c_str());
    return;
  }
  std::vector<OpenCvCamera> cameras = OpenCvViews(d.data);
  int views_out = 0;
  for (size_t cam = 0; cam < cameras.size(); ++cam) {
    std::vector<double> view_rms_px;
    OpenCvCalibrate(cameras[cam], d.data.cameras[cam], start->interiors[cam][kF], &view_rms_px);
    OpenCvCamera kept;
    for (size_t v = 0; v < view_rms_px.size(); ++v) {
      if (view_rms_px[v] > kConvergedRmsPx) continue;
      kept.object.push_back(std::move(cameras[cam].object[v]));
      kept.image.push_back(std::move(cameras[cam].image[v]));
    }
    views_out += static_cast<int>(view_rms_px.size() - kept.object.size());
    if (kept.object.empty()) {
      // From 100 epochs on OpenCV fits no view of some camera below 1 px.
      const std::string why = "camera " + std::to_string(cam) + ": no view of its " +
                              std::to_string(view_rms_px.size()) + " comes below 1 px";
      state.SkipWithError(why.c_str());
      return;
    }
    cameras[cam] = std::move(kept);
  }
  TimeOpenCv(state, d, *start, cameras);
  state.counters["views_out"] = views_out;
}
BENCHMARK(BM_OpenCvCalibrateCameraStartableViews)
    ->Arg(10)
    ->Arg(20)
    ->Arg(40)
    ->Arg(100)
    ->Arg(200)
    ->ArgName("epochs")
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rigcal

BENCHMARK_MAIN();
