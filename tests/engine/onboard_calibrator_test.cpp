// SPDX-License-Identifier: Apache-2.0
// rigcald's on-board calibration with an unsurveyed field (docs/unsurveyed-
// fields.md, "Reuse"): the field file of plane rows is the daemon's field,
// the calibration is the self-calibration, and [calibration] survey_out gets
// the field as found, a surveyed field for the next run.

#include "engine/onboard_calibrator.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>

#include "calib/field/field.h"
#include "calib/sim/unsurveyed.h"
#include "tests/calib/adjust/sim_data.h"
#include "tests/calib/adjust/sim_session.h"
#include "tests/testing/test_directory.h"
#include "util/atomic_file.h"

namespace rigcal::engine {
namespace {

namespace fs = std::filesystem;

class OnBoardCalibrator : public ::testing::Test {
 protected:
  testing::TestDirectory tmp_{"onboard"};
  const fs::path dir_ = tmp_.path();

  // A room of hand-placed markers seen by the ring, as stored epochs; the
  // nominal field as field.csv.
  std::vector<fs::path> WriteRoom() {
    SceneOptions options = testing::SmallSceneOptions(5, 1, 6);
    options.field.floor_rows = 0;
    auto scene = MakeSyntheticScene(options);
    EXPECT_TRUE(scene.ok()) << scene.error();
    const auto room = MakeUnsurveyedRoom(&*scene, UnsurveyedOptions{});
    EXPECT_TRUE(room.ok()) << room.error();
    EXPECT_TRUE(WriteFieldFile(dir_ / "field.csv", room->nominal).ok());
    testing::WriteSimSession(*scene, NoisyObservations(*scene, 0.1, 11), 0, dir_ / "s1");
    return {dir_ / "s1"};
  }

  DaemonConfig Config() const {
    DaemonConfig config;
    config.field = dir_ / "field.csv";
    config.calibration = dir_ / "calibration";
    fs::create_directories(config.calibration);
    return config;
  }
};

TEST_F(OnBoardCalibrator, SelfCalibratesAnUnsurveyedFieldAndWritesTheSurvey) {
  const auto sessions = WriteRoom();
  DaemonConfig config = Config();
  config.survey_out = dir_ / "calibration" / "surveyed.csv";
  const auto outcome =
      MakeOnBoardCalibrator(config)(sessions, dir_ / "calibration" / "result.json");
  ASSERT_TRUE(outcome.ok()) << outcome.error();
  EXPECT_NEAR(outcome->sigma0_px, 0.1, 0.02);
  EXPECT_NE(outcome->summary.find("Field (self-calibrated"), std::string::npos) << outcome->summary;
  const auto result = ReadFile(outcome->result);
  ASSERT_TRUE(result.ok()) << result.error();
  const auto json = nlohmann::json::parse(*result);
  ASSERT_TRUE(json.contains("field"));
  EXPECT_EQ(json["field"]["surveyed"], false);
  EXPECT_GT(json["field"]["points"].size(), 250u);
  // The survey written is a surveyed field, and the daemon's next field.
  const auto surveyed = ReadFieldFile(config.survey_out);
  ASSERT_TRUE(surveyed.ok()) << surveyed.error();
  EXPECT_TRUE(surveyed->surveyed());
  config.field = config.survey_out;
  config.survey_out.clear();
  const auto again = MakeOnBoardCalibrator(config)(sessions, dir_ / "calibration" / "result.json");
  ASSERT_TRUE(again.ok()) << again.error();
  EXPECT_EQ(again->summary.find("Field (self-calibrated"), std::string::npos);
  EXPECT_NEAR(again->sigma0_px, 0.1, 0.02);
}

TEST_F(OnBoardCalibrator, ABrokenFieldFileIsOneClearLine) {
  const auto sessions = WriteRoom();
  ASSERT_TRUE(WriteFileAtomically(dir_ / "field.csv", "code,kind\n0101,common\n").ok());
  const auto outcome = MakeOnBoardCalibrator(Config())(sessions, dir_ / "calibration" / "r.json");
  ASSERT_FALSE(outcome.ok());
  EXPECT_NE(outcome.error().find("field.csv"), std::string::npos) << outcome.error();
  EXPECT_EQ(outcome.error().find('\n'), std::string::npos) << outcome.error();
  EXPECT_FALSE(fs::exists(dir_ / "calibration" / "r.json"));
}

}  // namespace
}  // namespace rigcal::engine
