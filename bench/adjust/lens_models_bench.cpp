// SPDX-License-Identifier: Apache-2.0
// The lens models side by side (calib/model/lens_models.h): the cost of
// projecting one point and of one residual with its Jacobian (what the
// adjustment evaluates per image point and iteration), and one calibration
// of the simulator's 8-camera ring with lenses of each model's own kind
// (initialisation with the per-camera refinement, method B, covariance)
// against fraser on 60° lenses. Counters: sigma0 (px), the field of view.
//
//   build/release/bench/adjust/lens_models_bench --benchmark_counters_tabular=true

#include <benchmark/benchmark.h>
#include <ceres/ceres.h>

#include <vector>

#include "calib/adjust/adjustment.h"
#include "calib/adjust/cost.h"
#include "calib/adjust/initialise.h"
#include "calib/model/lens_models.h"
#include "calib/sim/rig_generator.h"
#include "tests/calib/adjust/sim_data.h"

namespace rigcal {
namespace {

// A ring camera of the model's own kind at the given field of view.
SimCamera LensCamera(LensModelId model, double hfov_deg) {
  RigOptions options;
  options.interior.model = model;
  options.interior.hfov_deg = hfov_deg;
  return MakeRig(options, 3).value().cameras[0];
}

// Rays through a grid of the image, 1024 of them.
std::vector<Eigen::Vector3d> GridRays(const SimCamera& camera) {
  std::vector<Eigen::Vector3d> rays;
  for (int j = 0; j < 32; ++j) {
    for (int i = 0; i < 32; ++i) {
      Eigen::Vector3d ray;
      if (CameraRay(camera, (i + 0.5) * camera.geometry.width / 32.0,
                    (j + 0.5) * camera.geometry.height / 32.0, &ray))
        rays.push_back(ray);
    }
  }
  return rays;
}

struct LensCase {
  LensModelId model;
  double hfov_deg;
};
constexpr LensCase kCases[] = {
    {LensModelId::kFraser, 60.0},         {LensModelId::kFraserK3, 60.0},
    {LensModelId::kOpenCv, 100.0},        {LensModelId::kOpenCvRational, 120.0},
    {LensModelId::kKannalaBrandt, 120.0}, {LensModelId::kKannalaBrandt, 190.0},
    {LensModelId::kDoubleSphere, 190.0}};

void SetLabel(benchmark::State& state, const LensCase& c) {
  state.SetLabel(std::string(LensModelName(c.model)) + " " +
                 std::to_string(static_cast<int>(c.hfov_deg)) + " deg");
}

void BM_ProjectPoint(benchmark::State& state) {
  const LensCase& c = kCases[state.range(0)];
  const SimCamera camera = LensCamera(c.model, c.hfov_deg);
  const std::vector<Eigen::Vector3d> rays = GridRays(camera);
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  for (auto _ : state) {
    for (const Eigen::Vector3d& ray : rays) {
      benchmark::DoNotOptimize(ProjectCameraPoint(camera.interior, camera.geometry, ray, &pixel));
    }
  }
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * rays.size()));
  SetLabel(state, c);
}
BENCHMARK(BM_ProjectPoint)->DenseRange(0, std::size(kCases) - 1)->ArgName("lens");

// One image point's residual and Jacobian in the interior and pose blocks
// (FixedPointShotCostT, automatic differentiation).
void BM_ResidualJacobian(benchmark::State& state) {
  const LensCase& c = kCases[state.range(0)];
  const SimCamera camera = LensCamera(c.model, c.hfov_deg);
  const std::vector<Eigen::Vector3d> rays = GridRays(camera);
  VisitLensModel(c.model, [&]<typename Lens>(LensTag<Lens>) {
    std::vector<std::unique_ptr<ceres::CostFunction>> costs;
    for (const Eigen::Vector3d& ray : rays) {
      Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
      if (!ProjectCameraPoint(camera.interior, camera.geometry, ray, &pixel)) continue;
      costs.emplace_back(FixedPointShotCostT<Lens>::Create(
          MeasuredFromPixel(c.model, camera.geometry, pixel),
          PixelsPerMeasuredUnit(c.model, camera.geometry), 2000.0 * ray));
    }
    double pose[kPoseSize] = {0, 0, 0, 0, 0, 0};
    const double* blocks[] = {camera.interior.data(), pose};
    double residual[2];
    double jacobian_interior[2 * kMaxInteriorParams], jacobian_pose[2 * kPoseSize];
    double* jacobians[] = {jacobian_interior, jacobian_pose};
    for (auto _ : state) {
      for (const auto& cost : costs)
        benchmark::DoNotOptimize(cost->Evaluate(blocks, residual, jacobians));
    }
    state.SetItemsProcessed(static_cast<int64_t>(state.iterations() * costs.size()));
  });
  SetLabel(state, c);
}
BENCHMARK(BM_ResidualJacobian)->DenseRange(0, std::size(kCases) - 1)->ArgName("lens");

// One calibration (initialisation + method B with covariance) of the ring
// with the model's own lenses, 0.1 px noise.
void BM_Calibrate(benchmark::State& state) {
  const LensCase& c = kCases[state.range(0)];
  SceneOptions options = testing::SmallSceneOptions(1);
  options.rig.interior.model = c.model;
  options.rig.interior.hfov_deg = c.hfov_deg;
  const auto scene = MakeSyntheticScene(options);
  if (!scene.ok()) {
    state.SkipWithError(scene.error().c_str());
    return;
  }
  const CalibrationData data =
      testing::CalibrationDataFromScene(*scene, NoisyObservations(*scene, 0.1, 101));
  const std::vector<LensModelId> models(scene->rig.cameras.size(), c.model);
  double sigma0 = 0.0;
  for (auto _ : state) {
    const auto start = Initialise(data, scene->rig.master, {}, models);
    if (!start.ok()) {
      state.SkipWithError(start.error().c_str());
      break;
    }
    AdjustmentOptions adjustment;
    adjustment.master = scene->rig.master;
    const auto result = Adjust(data, *start, adjustment);
    if (!result.ok()) {
      state.SkipWithError(result.error().c_str());
      break;
    }
    sigma0 = result->sigma0_px;
  }
  state.counters["sigma0"] = sigma0;
  state.counters["epochs"] = static_cast<double>(data.epochs.size());
  SetLabel(state, c);
}
BENCHMARK(BM_Calibrate)
    ->DenseRange(0, std::size(kCases) - 1)
    ->ArgName("lens")
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace rigcal

BENCHMARK_MAIN();
