// SPDX-License-Identifier: Apache-2.0
// The calibration chain that every caller runs: what it writes, in which
// order, and that options which do not fit the data fail as option errors
// before anything is written.

#include "calib/chain/calibration_chain.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "calib/report/residuals.h"
#include "calib/result/result.h"
#include "tests/calib/adjust/sim_data.h"
#include "tests/calib/adjust/sim_session.h"
#include "tests/testing/test_directory.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;

class CalibrationChain : public ::testing::Test {
 protected:
  void SetUp() override {
    auto scene = MakeSyntheticScene(testing::SmallSceneOptions(3, /*batches=*/1, /*stations=*/3));
    ASSERT_TRUE(scene.ok()) << scene.error();
    scene_ = std::move(*scene);
    observations_ = NoisyObservations(scene_, 0.1, 5);
    testing::WriteSimSession(scene_, observations_, 0, dir_.path() / "s1");
    options_.ingest.sessions = {dir_.path() / "s1"};
    options_.calibrate.batch_stability = false;
    options_.result_path = dir_.path() / "calibration" / "result.json";
    fs::create_directories(options_.result_path.parent_path());
  }

  Expected<CalibrationChainOutcome> Run() {
    StoredDetections stored;
    return RunCalibrationChain(options_, stored, ControlPointsFromField(scene_.field.surveyed));
  }

  testing::TestDirectory dir_{"chain"};
  SyntheticScene scene_;
  Observations observations_;
  CalibrationChainOptions options_;
};

// result.json comes last (issue 29, 7: it came before the sidecar and the
// report, so a report that failed still left a new result, and a kill between
// them a new result beside an old sidecar).
TEST_F(CalibrationChain, WritesExportsSidecarAndReportThenResult) {
  options_.exports = {ExportFormat::kOpenCv, ExportFormat::kKalibr};
  options_.report_path = options_.result_path.parent_path() / "report.html";
  std::vector<std::string> stages;
  options_.on_write = [&](CalibrationChainOptions::WriteStage stage, const fs::path& path) {
    // When result.json is said to be replaced, everything beside it is there already.
    const fs::path dir = path.parent_path();
    const bool replaced = stage == CalibrationChainOptions::WriteStage::kReplaced;
    for (const fs::path& beside : {dir / "opencv.yaml", dir / "camchain.yaml",
                                   ResidualsPathFor(path), dir / "report.html", path}) {
      EXPECT_EQ(fs::exists(beside), replaced) << beside;
    }
    stages.emplace_back(stage == CalibrationChainOptions::WriteStage::kReplaced ? "replaced"
                                                                                : "writing");
  };
  const auto run = Run();
  ASSERT_TRUE(run.ok()) << run.error();
  EXPECT_EQ(stages, (std::vector<std::string>{"writing", "replaced"}));
  ASSERT_EQ(run->exports.size(), 2u);
  EXPECT_EQ(run->exports[0].filename(), "opencv.yaml");
  EXPECT_TRUE(fs::exists(options_.report_path));
  EXPECT_TRUE(fs::exists(ResidualsPathFor(options_.result_path)));
  const auto back = ReadCalibrationResult(options_.result_path);
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->cameras.size(), scene_.rig.cameras.size());
  EXPECT_NEAR(back->adjustment.sigma0_px, run->report.adjustment.sigma0_px, 1e-9);
  // The summary ends with one line per export.
  EXPECT_NE(run->summary.find("export opencv: " + run->exports[0].string() + ", fit RMS"),
            std::string::npos)
      << run->summary;
  EXPECT_NE(run->summary.find("export kalibr: "), std::string::npos);
}

// Issue 30, item 4: the comparison of lens models goes into result.json
// (docs/formats.md, "Model comparison") and the report shows it.
TEST_F(CalibrationChain, AModelComparisonIsWrittenAndReported) {
  options_.compare_models = {LensModelId::kFraser, LensModelId::kKannalaBrandt};
  options_.report_path = options_.result_path.parent_path() / "report.html";
  const auto run = Run();
  ASSERT_TRUE(run.ok()) << run.error();
  ASSERT_TRUE(run->model_comparison.has_value());
  const auto back = ReadCalibrationResult(options_.result_path);
  ASSERT_TRUE(back.ok()) << back.error();
  const auto block = back->extra.find("model_comparison");
  ASSERT_NE(block, back->extra.end());
  ASSERT_EQ(block->at("fits").size(), 2u);
  EXPECT_EQ(block->at("fits")[1].at("model"), "kannala-brandt");
  EXPECT_EQ(block->at("fits")[0].at("cameras").size(), scene_.rig.cameras.size());
  EXPECT_EQ(block->at("chosen").size(), scene_.rig.cameras.size());
  const auto page = ReadFile(options_.report_path);
  ASSERT_TRUE(page.ok());
  EXPECT_NE(page->find("<section id=\"lens-models\">"), std::string::npos);
  EXPECT_NE(page->find("Camera 0: " + block->at("chosen")[0].at("model").get<std::string>()),
            std::string::npos);
}

// Issue 32, item 2 (and issue 30, item 7): a share of the epochs is held out
// of the solve, and their images, resected with the calibrated interiors,
// miss by about the noise (0.1 px here); the figures go into the summary and
// result.json.
TEST_F(CalibrationChain, HeldOutEpochsValidateTheSolve) {
  const auto all = Run();
  ASSERT_TRUE(all.ok()) << all.error();
  const size_t epochs = all->data.epochs.size();
  options_.holdout_share = 0.25;
  const auto run = Run();
  ASSERT_TRUE(run.ok()) << run.error();
  ASSERT_TRUE(run->held_out.has_value());
  EXPECT_EQ(run->held_out->epochs, static_cast<int>(epochs / 4));
  EXPECT_EQ(run->data.epochs.size() + static_cast<size_t>(run->held_out->epochs), epochs);
  EXPECT_GT(run->held_out->images(), 0);
  EXPECT_GT(run->held_out->rms_px, 0.05);
  EXPECT_LT(run->held_out->rms_px, 0.3);
  EXPECT_NE(run->summary.find("Held out of the solve: " + std::to_string(epochs / 4) + " epochs"),
            std::string::npos)
      << run->summary;
  const auto back = ReadCalibrationResult(options_.result_path);
  ASSERT_TRUE(back.ok()) << back.error();
  const auto held = back->adjustment.extra.find("held_out");
  ASSERT_NE(held, back->adjustment.extra.end());
  EXPECT_NEAR(held->at("rms_px").get<double>(), run->held_out->rms_px, 1e-12);
  EXPECT_EQ(held->at("cameras").size(), scene_.rig.cameras.size());
}

TEST_F(CalibrationChain, OptionsThatDoNotFitTheDataFailAsOptionErrorsAndWriteNothing) {
  options_.calibrate.adjustment.master = 9;  // eight cameras
  const auto run = Run();
  ASSERT_FALSE(run.ok());
  EXPECT_EQ(run.error_code(), kErrorInvalidOptions) << run.error();
  EXPECT_FALSE(fs::exists(options_.result_path));

  options_.calibrate.adjustment.master = 0;
  options_.fit_options = [](const CalibrationData& data, CalibrateOptions* o) -> Status {
    if (data.num_cameras() != 8) return MakeError("expected eight cameras");
    o->adjustment.master = 1;
    return MakeError("camera 9 is not one of the 8 cameras");
  };
  const auto refused = Run();
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error_code(), kErrorInvalidOptions);
  EXPECT_EQ(refused.error(), "camera 9 is not one of the 8 cameras");
  EXPECT_FALSE(fs::exists(options_.result_path));
}

TEST_F(CalibrationChain, TheIngestsWarningsComeFirstInTheReport) {
  // A session given twice is read once, with a warning.
  options_.ingest.sessions.push_back(dir_.path() / "." / "s1");
  const auto run = Run();
  ASSERT_TRUE(run.ok()) << run.error();
  ASSERT_FALSE(run->report.warnings.empty());
  EXPECT_NE(run->report.warnings.front().find("s1"), std::string::npos)
      << run->report.warnings.front();
}

TEST_F(CalibrationChain, AnUnwritableResultFolderFailsBeforeTheSessionsAreRead) {
  options_.result_path = dir_.path() / "missing" / "result.json";
  options_.ingest.sessions = {dir_.path() / "no-such-session"};
  const auto run = Run();
  ASSERT_FALSE(run.ok());
  EXPECT_NE(run.error().find("missing"), std::string::npos) << run.error();
  EXPECT_EQ(run.error().find("no-such-session"), std::string::npos) << run.error();
}

// Issue 29, 4: a solve that stops short of convergence was written as a
// success with a warning nobody saw; now it fails, writes nothing and says
// why, unless the caller keeps it.
TEST_F(CalibrationChain, ASolveThatDidNotConvergeFailsAndWritesNothingUnlessKept) {
  options_.calibrate.adjustment.max_solver_iterations = 1;
  options_.calibrate.adjustment.max_reweighting = 2;
  std::vector<std::string> told;
  options_.on_failure_warnings = [&](const std::vector<std::string>& w) { told = w; };
  const auto run = Run();
  ASSERT_FALSE(run.ok());
  EXPECT_NE(run.error().find("did not converge (NO_CONVERGENCE"), std::string::npos) << run.error();
  EXPECT_NE(run.error().find("--keep-undetermined"), std::string::npos) << run.error();
  EXPECT_FALSE(fs::exists(options_.result_path));
  EXPECT_TRUE(fs::is_empty(options_.result_path.parent_path()));
  bool said = false;
  for (const std::string& w : told)
    said |= w.find("stopped before convergence") != std::string::npos;
  EXPECT_TRUE(said) << told.size();

  options_.keep_undetermined = true;
  const auto kept = Run();
  ASSERT_TRUE(kept.ok()) << kept.error();
  EXPECT_FALSE(kept->report.adjustment.converged());
  const auto back = ReadCalibrationResult(options_.result_path);
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->adjustment.extra.value("termination", std::string()).rfind("NO_CONVERGENCE", 0),
            0u);
}

// A report that cannot be written (another file at its path) leaves every
// file as it was: no new result, no sidecar, no export.
TEST_F(CalibrationChain, AReportThatCannotBeWrittenReplacesNothing) {
  options_.exports = {ExportFormat::kOpenCv};
  options_.report_path = options_.result_path.parent_path() / "notes.html";
  ASSERT_TRUE(WriteFileAtomically(options_.report_path, "<p>my notes</p>").ok());
  const auto run = Run();
  ASSERT_FALSE(run.ok());
  EXPECT_NE(run.error().find("notes.html"), std::string::npos) << run.error();
  EXPECT_FALSE(fs::exists(options_.result_path));
  EXPECT_FALSE(fs::exists(ResidualsPathFor(options_.result_path)));
  EXPECT_FALSE(fs::exists(options_.result_path.parent_path() / "opencv.yaml"));
  EXPECT_EQ(*ReadFile(options_.report_path), "<p>my notes</p>");
  // What a kill left beside the result and the report goes.
  const fs::path dir = options_.result_path.parent_path();
  ASSERT_TRUE(WriteFileAtomically(dir / ".result.residuals.json.tmp.5eed", "half").ok());
  ASSERT_TRUE(WriteFileAtomically(dir / ".report.html.tmp.5eed", "half").ok());
  options_.report_path = dir / "report.html";
  ASSERT_TRUE(Run().ok());
  EXPECT_FALSE(fs::exists(dir / ".result.residuals.json.tmp.5eed"));
  EXPECT_FALSE(fs::exists(dir / ".report.html.tmp.5eed"));
}

}  // namespace
}  // namespace rigcal
