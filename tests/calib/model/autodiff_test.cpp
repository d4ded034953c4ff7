// SPDX-License-Identifier: Apache-2.0
// The model code under ceres::Jet: autodiff Jacobians against central
// differences, including through the Newton iteration.

#include <ceres/autodiff_cost_function.h>
#include <ceres/numeric_diff_cost_function.h>
#include <gtest/gtest.h>

#include <memory>

#include "calib/model/rig.h"
#include "tests/calib/model/test_cameras.h"

namespace rigcal {
namespace {

// Residual = measured image point of an object point; blocks: interior (9),
// world_from_cam angle-axis (3), projection centre (3), object point (3).
struct ProjectionFunctor {
  template <typename T>
  bool operator()(const T* interior, const T* angle_axis, const T* centre, const T* point,
                  T* residual) const {
    Rigid3T<T> world_from_cam;
    world_from_cam.rotation = RotationFromAngleAxis(angle_axis);
    world_from_cam.translation = Eigen::Map<const Eigen::Matrix<T, 3, 1>>(centre);
    const Eigen::Matrix<T, 3, 1> x_world = Eigen::Map<const Eigen::Matrix<T, 3, 1>>(point);
    return ProjectToMeasured(interior, world_from_cam, x_world, &residual[0], &residual[1]);
  }
};

// Residual = the rig chain of eq. 3 then projection: blocks interior (9),
// master angle-axis (3), master centre (3), slave angle-axis (3), T_i (3).
struct RigProjectionFunctor {
  Eigen::Vector3d point;
  template <typename T>
  bool operator()(const T* interior, const T* master_aa, const T* master_centre, const T* slave_aa,
                  const T* slave_t, T* residual) const {
    const Rigid3T<T> world_from_master{RotationFromAngleAxis(master_aa),
                                       Eigen::Map<const Eigen::Matrix<T, 3, 1>>(master_centre)};
    const Rigid3T<T> master_from_cam{RotationFromAngleAxis(slave_aa),
                                     Eigen::Map<const Eigen::Matrix<T, 3, 1>>(slave_t)};
    return ProjectToMeasured(interior, WorldFromCam(world_from_master, master_from_cam),
                             point.cast<T>().eval(), &residual[0], &residual[1]);
  }
};

void ExpectJacobiansAgree(const ceres::CostFunction& autodiff, const ceres::CostFunction& numeric,
                          const std::vector<const double*>& blocks, double tolerance) {
  const auto& sizes = autodiff.parameter_block_sizes();
  ASSERT_EQ(sizes.size(), blocks.size());
  std::vector<std::vector<double>> ja(sizes.size()), jn(sizes.size());
  std::vector<double*> pa, pn;
  for (size_t b = 0; b < sizes.size(); ++b) {
    ja[b].resize(2 * static_cast<size_t>(sizes[b]));
    jn[b].resize(2 * static_cast<size_t>(sizes[b]));
    pa.push_back(ja[b].data());
    pn.push_back(jn[b].data());
  }
  double ra[2], rn[2];
  ASSERT_TRUE(autodiff.Evaluate(blocks.data(), ra, pa.data()));
  ASSERT_TRUE(numeric.Evaluate(blocks.data(), rn, pn.data()));
  EXPECT_NEAR(ra[0], rn[0], 1e-14);
  EXPECT_NEAR(ra[1], rn[1], 1e-14);
  for (size_t b = 0; b < sizes.size(); ++b) {
    for (size_t k = 0; k < ja[b].size(); ++k) {
      const double scale = std::max(1.0, std::abs(jn[b][k]));
      EXPECT_NEAR(ja[b][k], jn[b][k], tolerance * scale) << "block " << b << " entry " << k;
    }
  }
}

TEST(Autodiff, ProjectionJacobiansMatchNumericOnes) {
  const CameraInterior c = rigcal::testing::StronglyDistortedWebcam();
  const Eigen::Vector3d aa = AngleAxisFromRotation(RotationFromPhiOmegaKappa(0.4, -0.2, 0.1));
  const Eigen::Vector3d centre(150.0, -80.0, 2500.0);
  ceres::AutoDiffCostFunction<ProjectionFunctor, 2, 9, 3, 3, 3> autodiff(new ProjectionFunctor);
  ceres::NumericDiffCostFunction<ProjectionFunctor, ceres::CENTRAL, 2, 9, 3, 3, 3> numeric(
      new ProjectionFunctor);
  for (const Eigen::Vector3d& point :
       {Eigen::Vector3d(900.0, 300.0, 0.0), Eigen::Vector3d(-400.0, -900.0, 200.0),
        Eigen::Vector3d(1200.0, -700.0, -100.0)}) {
    ExpectJacobiansAgree(autodiff, numeric, {c.data(), aa.data(), centre.data(), point.data()},
                         1e-6);
  }
}

TEST(Autodiff, RigChainJacobiansMatchNumericOnes) {
  const CameraInterior c = rigcal::testing::StronglyDistortedWebcam();
  const Eigen::Vector3d master_aa =
      AngleAxisFromRotation(RotationFromPhiOmegaKappa(0.1, 0.05, -0.3));
  const Eigen::Vector3d master_centre(0.0, 0.0, 2600.0);
  const Eigen::Vector3d slave_aa =
      AngleAxisFromRotation(RotationFromPhiOmegaKappa(0.3, 0.01, 0.02));
  const Eigen::Vector3d slave_t(-40.0, 2.0, -20.0);
  auto* functor = new RigProjectionFunctor{{700.0, 200.0, 100.0}};
  ceres::AutoDiffCostFunction<RigProjectionFunctor, 2, 9, 3, 3, 3, 3> autodiff(functor);
  ceres::NumericDiffCostFunction<RigProjectionFunctor, ceres::CENTRAL, 2, 9, 3, 3, 3, 3> numeric(
      new RigProjectionFunctor{{700.0, 200.0, 100.0}});
  ExpectJacobiansAgree(
      autodiff, numeric,
      {c.data(), master_aa.data(), master_centre.data(), slave_aa.data(), slave_t.data()}, 1e-6);
}

}  // namespace
}  // namespace rigcal
