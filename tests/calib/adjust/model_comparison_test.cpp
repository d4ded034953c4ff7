// SPDX-License-Identifier: Apache-2.0
// `--compare-models` (model_comparison.h) on the simulator's ring with 120°
// Kannala-Brandt lenses: fraser visibly fails (σ and the residuals of every
// band of the image far above the noise), the fisheye model reaches the
// noise and is picked for every camera, with the reason said; the table
// names every model.

#include "calib/adjust/model_comparison.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <stdexcept>

#include "calib/model/lens_models.h"
#include "tests/calib/adjust/sim_data.h"

namespace rigcal {
namespace {

CalibrationData WideRingData() {
  SceneOptions options = testing::SmallSceneOptions(2);
  options.rig.interior.model = LensModelId::kKannalaBrandt;
  options.rig.interior.hfov_deg = 120.0;
  const auto scene = MakeSyntheticScene(options);
  if (!scene.ok()) throw std::runtime_error(scene.error());
  return testing::CalibrationDataFromScene(*scene, NoisyObservations(*scene, 0.1, 5));
}

TEST(ModelComparison, FraserFailsVisiblyOnA120DegreeRingAndTheFisheyeModelIsPicked) {
  const CalibrationData data = WideRingData();
  CalibrateOptions options;
  const auto comparison =
      CompareLensModels(data, options, {LensModelId::kFraser, LensModelId::kKannalaBrandt});
  ASSERT_TRUE(comparison.ok()) << comparison.error();
  ASSERT_EQ(comparison->fits.size(), 2u);
  const ModelFit& fraser = comparison->fits[0];
  const ModelFit& kb = comparison->fits[1];
  ASSERT_TRUE(kb.ok) << kb.error;
  EXPECT_NEAR(kb.sigma0_px, 0.1, 0.015);
  // fraser either fails outright or fits far above the noise in every band
  // of the image (its two radial terms bend the whole picture to follow a
  // 120° lens: the centre pays as much as the edge).
  if (fraser.ok) {
    EXPECT_GT(fraser.sigma0_px, 3.0 * kb.sigma0_px);
    for (size_t cam = 0; cam < fraser.cameras.size(); ++cam) {
      for (size_t band = 0; band < static_cast<size_t>(kNumRadiusBands); ++band) {
        if (fraser.cameras[cam].band_points[band] == 0) continue;
        EXPECT_GT(fraser.cameras[cam].band_rms_px[band], 3.0 * kb.cameras[cam].band_rms_px[band])
            << "camera " << cam << ", band " << band;
      }
    }
  }
  ASSERT_EQ(comparison->chosen.size(), data.cameras.size());
  for (size_t cam = 0; cam < data.cameras.size(); ++cam) {
    EXPECT_EQ(comparison->chosen[cam], LensModelId::kKannalaBrandt) << "camera " << cam;
    EXPECT_FALSE(comparison->reasons[cam].empty());
  }
  const std::string table = comparison->Format();
  EXPECT_NE(table.find("fraser"), std::string::npos) << table;
  EXPECT_NE(table.find("kannala-brandt"), std::string::npos) << table;
  std::printf("%s\n", table.c_str());
}

// A plain calibration says when its model does not follow the lens: fraser
// on the 120° ring is warned about for every camera, the fisheye model on
// the same ring and fraser on the default 60° ring are not.
TEST(ModelComparison, APlainCalibrationWarnsWhereTheResidualsAreSystematic) {
  const auto count = [](const CalibrationReport& report) {
    int n = 0;
    for (const std::string& w : report.warnings) n += w.find("are systematic") != std::string::npos;
    return n;
  };
  const CalibrationData wide = WideRingData();
  CalibrateOptions options;
  options.batch_stability = false;
  const auto fraser = Calibrate(wide, options);
  if (fraser.ok()) {
    EXPECT_EQ(count(*fraser), static_cast<int>(wide.cameras.size()));
    for (const std::string& w : fraser->warnings)
      if (w.find("are systematic") != std::string::npos) std::printf("%s\n", w.c_str());
  }
  options.lens_models.assign(wide.cameras.size(), LensModelId::kKannalaBrandt);
  const auto kb = Calibrate(wide, options);
  ASSERT_TRUE(kb.ok()) << kb.error();
  EXPECT_EQ(count(*kb), 0);
  const auto scene = MakeSyntheticScene(testing::SmallSceneOptions(2));
  ASSERT_TRUE(scene.ok()) << scene.error();
  const CalibrationData narrow =
      testing::CalibrationDataFromScene(*scene, NoisyObservations(*scene, 0.1, 5));
  const auto plain = Calibrate(narrow, CalibrateOptions{});
  ASSERT_TRUE(plain.ok()) << plain.error();
  EXPECT_EQ(count(*plain), 0);
}

TEST(ModelComparison, ParsesAListAndNamesAWrongName) {
  const auto models = ParseLensModelList("fraser,opencv,kannala-brandt,double-sphere");
  ASSERT_TRUE(models.ok()) << models.error();
  EXPECT_EQ(models->size(), 4u);
  const auto bad = ParseLensModelList("fraser,fisheye");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("fisheye"), std::string::npos) << bad.error();
}

}  // namespace
}  // namespace rigcal
