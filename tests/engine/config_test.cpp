// SPDX-License-Identifier: Apache-2.0
#include "engine/config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace rigcal::engine {
namespace {

constexpr const char* kGood = R"(# rig in the lab
[daemon]
field = /etc/rigcal/field.csv
output = /srv/sessions      # where epochs go
trigger = interval
interval_s = 2.5
calibrate_after = 40
max_pending_epochs = 3
pixel_size_mm = 0.0025

[camera 1]
id = pci-0000:00:14.0-usb-0:1.2:1.0
format = YUYV
width = 1280
height = 720
fps = 15

[camera 0]
id = pci-0000:00:14.0-usb-0:1.1:1.0
exposure_us = 8000
power_line_hz = 50
)";

TEST(DaemonConfig, ParsesAGoodFile) {
  const auto config = ParseDaemonConfig(kGood, "rigcald.conf");
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_EQ(config->field, "/etc/rigcal/field.csv");
  EXPECT_EQ(config->output, "/srv/sessions");
  EXPECT_EQ(config->trigger, TriggerMode::kInterval);
  EXPECT_DOUBLE_EQ(config->interval_s, 2.5);
  EXPECT_EQ(config->calibrate_after, 40);
  EXPECT_EQ(config->max_pending_epochs, 3);
  EXPECT_EQ(DaemonConfig{}.max_pending_epochs, 2);
  ASSERT_EQ(config->cameras.size(), 2u);
  EXPECT_EQ(config->cameras[0].index, 0);
  EXPECT_EQ(config->cameras[0].pixel_format, "MJPG");
  EXPECT_EQ(config->cameras[0].exposure_us, 8000);
  EXPECT_EQ(config->cameras[0].power_line_hz, 50);
  EXPECT_EQ(config->cameras[1].pixel_format, "YUYV");
  EXPECT_EQ(config->cameras[1].width, 1280);
  EXPECT_DOUBLE_EQ(config->cameras[1].fps, 15.0);
  EXPECT_FALSE(config->cameras[1].exposure_us);
}

struct BadConfig {
  const char* name;
  std::string text;
  std::string expected;
};

class DaemonConfigRule : public ::testing::TestWithParam<BadConfig> {};

TEST_P(DaemonConfigRule, RejectedWithOneLineNamingWhereAndWhat) {
  const auto config = ParseDaemonConfig(GetParam().text, "rigcald.conf");
  ASSERT_FALSE(config.ok());
  EXPECT_EQ(config.error().find('\n'), std::string::npos);
  EXPECT_EQ(config.error().rfind(GetParam().expected, 0), 0u) << config.error();
}

const std::string kDaemon = "[daemon]\nfield = f.csv\n";
const std::string kCam0 = "[camera 0]\nid = a\n";

INSTANTIATE_TEST_SUITE_P(
    Rules, DaemonConfigRule,
    ::testing::Values(
        BadConfig{"Empty", "", "rigcald.conf: no [daemon] section"},
        BadConfig{"NoField", "[daemon]\n" + kCam0, "rigcald.conf: [daemon] lacks 'field'"},
        BadConfig{"NoCamera", kDaemon, "rigcald.conf: no [camera N] section"},
        BadConfig{"UnknownKey", kDaemon + "fsp = 3\n" + kCam0,
                  "rigcald.conf:3: unknown key 'fsp' in [daemon]"},
        BadConfig{"UnknownCameraKey", kDaemon + kCam0 + "fsp = 3\n",
                  "rigcald.conf:5: unknown key 'fsp' in [camera 0]"},
        BadConfig{"BadTrigger", kDaemon + "trigger = sometimes\n" + kCam0,
                  "rigcald.conf:3: trigger 'sometimes' is not manual, interval or still"},
        BadConfig{"BadNumber", kDaemon + kCam0 + "fps = fast\n",
                  "rigcald.conf:5: fps 'fast' is not a number"},
        BadConfig{"OutOfRange", kDaemon + kCam0 + "width = 3\n",
                  "rigcald.conf:5: width 3 is outside 16-16384"},
        BadConfig{"BadFormat", kDaemon + kCam0 + "format = H264\n",
                  "rigcald.conf:5: format 'H264' is not MJPG, YUYV or GREY"},
        BadConfig{"BadPowerLine", kDaemon + kCam0 + "power_line_hz = 55\n",
                  "rigcald.conf:5: power_line_hz 55 is not 0, 50 or 60"},
        BadConfig{"TwiceKey", kDaemon + "field = g.csv\n" + kCam0,
                  "rigcald.conf:3: 'field' given twice"},
        BadConfig{"TwiceCamera", kDaemon + kCam0 + kCam0,
                  "rigcald.conf:5: [camera 0] repeats the section of line 3"},
        BadConfig{"UnknownSection", kDaemon + "[cameras]\n",
                  "rigcald.conf:3: unknown section [cameras] (expected [daemon], [camera N], "
                  "[virtual] or [calibration])"},
        BadConfig{"NotKeyValue", kDaemon + "just words\n", "rigcald.conf:3: 'just words' is not"},
        BadConfig{"KeyOutsideSection", "field = x\n", "rigcald.conf:1: key before any [section]"},
        BadConfig{
            "GapInIndices", kDaemon + kCam0 + "[camera 2]\nid = b\n",
            "rigcald.conf: cameras must be numbered 0..1 without gaps; [camera 1] is missing"},
        BadConfig{"CameraWithoutId", kDaemon + "[camera 0]\nfps = 5\n",
                  "rigcald.conf: [camera 0] lacks 'id'"},
        BadConfig{"SameIdTwice", kDaemon + kCam0 + "[camera 1]\nid = a\n",
                  "rigcald.conf: [camera 1] has the id 'a' of another camera"},
        BadConfig{"NoPendingEpochs", kDaemon + "max_pending_epochs = 0\n" + kCam0,
                  "rigcald.conf:3: max_pending_epochs 0 is outside 1-64"},
        BadConfig{"PendingEpochsNotANumber", kDaemon + "max_pending_epochs = many\n" + kCam0,
                  "rigcald.conf:3: max_pending_epochs 'many' is not an integer"},
        BadConfig{"UnknownExport", kDaemon + kCam0 + "[calibration]\nexports = opencv, colmpa\n",
                  "rigcald.conf:6: [calibration] exports = 'opencv, colmpa': 'colmpa' is not an "
                  "export format (opencv, ros, kalibr, colmap, mrcal)"},
        BadConfig{"EmptyExportInList", kDaemon + kCam0 + "[calibration]\nexports = opencv,,ros\n",
                  "rigcald.conf:6: [calibration] exports = 'opencv,,ros': '' is not an export"},
        BadConfig{"UnknownLensModel", kDaemon + kCam0 + "[calibration]\nmodel = 0:fisheye\n",
                  "rigcald.conf:6: [calibration] model = '0:fisheye': 'fisheye' is not a lens "
                  "model"},
        BadConfig{"UnknownCalibrationKey", kDaemon + kCam0 + "[calibration]\nexport = opencv\n",
                  "rigcald.conf:6: unknown key 'export' in [calibration]"},
        BadConfig{"TwiceCalibration", kDaemon + "[calibration]\n[calibration]\n" + kCam0,
                  "rigcald.conf:4: second [calibration] section"},
        BadConfig{"MasterOutOfRange", kDaemon + "master = 3\n" + kCam0,
                  "rigcald.conf: master 3 is not one of the 1 cameras"}),
    [](const ::testing::TestParamInfo<BadConfig>& param_info) {
      return std::string(param_info.param.name);
    });

}  // namespace
}  // namespace rigcal::engine

namespace rigcal::engine {
namespace {

TEST(DaemonConfig, CalibrationExports) {
  const auto config = ParseDaemonConfig(
      kDaemon + "[calibration]\nexports = kalibr, opencv,mrcal  # beside result.json\n" + kCam0,
      "rigcald.conf");
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_EQ(config->exports,
            (std::vector<ExportFormat>{ExportFormat::kKalibr, ExportFormat::kOpenCv,
                                       ExportFormat::kMrcal}));
  const auto none = ParseDaemonConfig(kDaemon + "[calibration]\nexports =\n" + kCam0, "c");
  ASSERT_TRUE(none.ok()) << none.error();
  EXPECT_TRUE(none->exports.empty());
  EXPECT_TRUE(ParseDaemonConfig(kDaemon + kCam0, "c")->exports.empty());
}

TEST(DaemonConfig, CalibrationLensModels) {
  const auto config = ParseDaemonConfig(
      kDaemon + "[calibration]\nmodel = kannala-brandt, 0:double-sphere\n" + kCam0, "c");
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_EQ(config->lens_models, (std::vector<std::string>{"kannala-brandt", "0:double-sphere"}));
  EXPECT_TRUE(ParseDaemonConfig(kDaemon + kCam0, "c")->lens_models.empty());
}

TEST(DaemonConfig, CalibrationSurveyOut) {
  const auto config = ParseDaemonConfig(
      kDaemon + "[calibration]\nsurvey_out = /var/lib/rigcal/surveyed.csv\n" + kCam0, "c");
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_EQ(config->survey_out, "/var/lib/rigcal/surveyed.csv");
  EXPECT_TRUE(ParseDaemonConfig(kDaemon + kCam0, "c")->survey_out.empty());
}

// The example installed beside the unit is a config rigcald accepts.
TEST(DaemonConfig, TheExampleParses) {
  const auto config =
      ReadDaemonConfig(std::filesystem::path(RIGCAL_SOURCE_DIR) / "systemd/rigcald.conf.example");
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_EQ(config->cameras.size(), 1u);
  EXPECT_TRUE(config->exports.empty());
  // Its values are the defaults it says they are.
  const LiveOptions defaults;
  EXPECT_EQ(config->live.preview_hz, defaults.preview_hz);
  EXPECT_EQ(config->live.enough_epochs, defaults.enough_epochs);
  EXPECT_EQ(config->live.enough_coverage, defaults.enough_coverage);
  EXPECT_EQ(config->live.judge_precision, defaults.judge_precision);
  EXPECT_EQ(config->live.max_projection_sigma_px, defaults.max_projection_sigma_px);
  EXPECT_EQ(config->live.uncertainty_distance_mm, defaults.uncertainty_distance_mm);
  std::ifstream example(std::filesystem::path(RIGCAL_SOURCE_DIR) / "systemd/rigcald.conf.example");
  const std::string text((std::istreambuf_iterator<char>(example)), {});
  for (const char* key :
       {"preview_hz =", "enough_epochs =", "enough_coverage =", "judge_precision =",
        "max_projection_sigma_px =", "uncertainty_distance_mm =", "sync_tolerance_ms =",
        "max_pending_epochs ="}) {
    EXPECT_NE(text.find(key), std::string::npos) << key;
  }
}

TEST(DaemonConfig, PrecisionKeysAreCheckedInOneLine) {
  const auto off = ParseDaemonConfig(
      "[daemon]\nfield = f.csv\njudge_precision = false\nmax_projection_sigma_px = 0.25\n"
      "uncertainty_distance_mm = 3000\n[camera 0]\nid = a\n",
      "rigcald.conf");
  ASSERT_TRUE(off.ok()) << off.error();
  EXPECT_FALSE(off->live.judge_precision);
  EXPECT_EQ(off->live.max_projection_sigma_px, 0.25);
  EXPECT_EQ(off->live.uncertainty_distance_mm, 3000.0);
  const auto bad = ParseDaemonConfig(
      "[daemon]\nfield = f.csv\njudge_precision = yes\n[camera 0]\nid = a\n", "rigcald.conf");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("rigcald.conf:3: judge_precision 'yes' is not true or false"),
            std::string::npos)
      << bad.error();
  const auto zero = ParseDaemonConfig(
      "[daemon]\nfield = f.csv\nmax_projection_sigma_px = 0\n[camera 0]\nid = a\n", "rigcald.conf");
  ASSERT_FALSE(zero.ok());
  EXPECT_NE(zero.error().find("rigcald.conf:3"), std::string::npos) << zero.error();
}

// Issue 16, item 8: values were cut at '#' or ';' inside a path, so
// sessions went to the wrong folder. A comment needs whitespace before it;
// quotes keep anything.
TEST(DaemonConfig, HashAndSemicolonInsideValuesAreKept) {
  const auto config = ParseDaemonConfig(
      "[daemon]  # the daemon\n"
      "field = /data/run#1;a/field.csv\n"
      "output = \"/data/run #2 ;b\"   # where epochs go\n"
      "calibration = /data/cal ; a comment\n"
      "socket = \"/run/rig \\\"x\\\".sock\"\n"
      "  trigger = manual\n"
      "[camera 0]\nid = a#b\n",
      "rigcald.conf");
  ASSERT_TRUE(config.ok()) << config.error();
  EXPECT_EQ(config->field, "/data/run#1;a/field.csv");
  EXPECT_EQ(config->output, "/data/run #2 ;b");
  EXPECT_EQ(config->calibration, "/data/cal");
  EXPECT_EQ(config->socket, "/run/rig \"x\".sock");
  EXPECT_EQ(config->cameras[0].id, "a#b");

  const auto unterminated = ParseDaemonConfig("[daemon]\nfield = \"/data/x\n", "r.conf");
  ASSERT_FALSE(unterminated.ok());
  EXPECT_EQ(unterminated.error(), "r.conf:2: unterminated quote in the value");
  const auto long_line = ParseDaemonConfig(
      "[daemon]\nfield = /" + std::string(250, 'x') + "\n[camera 0]\nid = a\n", "r.conf");
  ASSERT_FALSE(long_line.ok());
  EXPECT_EQ(long_line.error(), "r.conf:2: line longer than 198 characters");
  const auto control = ParseDaemonConfig("[daemon]\nfield = a\x1b[2Jb\n", "r.conf");
  ASSERT_FALSE(control.ok());
  EXPECT_EQ(control.error(), "r.conf:2: control character in the line");
}

TEST(DaemonConfig, VirtualRigSection) {
  const auto config = ParseDaemonConfig(
      "[daemon]\nfield = f.csv\ntrigger = interval\n[virtual]\ncameras = 3\nwidth = 480\n"
      "height = 270\nposes = 5\nseed = 9\n",
      "v.conf");
  ASSERT_TRUE(config.ok()) << config.error();
  ASSERT_TRUE(config->virtual_rig);
  EXPECT_EQ(config->virtual_rig->cameras, 3);
  EXPECT_EQ(config->virtual_rig->width, 480);
  EXPECT_EQ(config->virtual_rig->poses, 5);
  EXPECT_EQ(config->virtual_rig->seed, 9u);
  EXPECT_TRUE(config->cameras.empty());

  const auto both =
      ParseDaemonConfig("[daemon]\nfield = f\n[virtual]\n[camera 0]\nid = a\n", "v.conf");
  ASSERT_FALSE(both.ok());
  EXPECT_EQ(both.error(), "v.conf: [virtual] and [camera N] sections exclude each other");
  const auto bad = ParseDaemonConfig("[daemon]\nfield = f\n[virtual]\nlens = wide\n", "v.conf");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error(), "v.conf:4: unknown key 'lens' in [virtual]");
}

}  // namespace
}  // namespace rigcal::engine
