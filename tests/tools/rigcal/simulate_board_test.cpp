// SPDX-License-Identifier: Apache-2.0
// rigcal simulate --target chessboard:...: rendered board epochs for a fixed
// rig with their truth, calibrated by rigcal calibrate --target as a user
// would, and compared with the truth by rigcal compare.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "calib/result/result.h"
#include "tests/testing/test_directory.h"
#include "tests/tools/rigcal/run_rigcal.h"
#include "util/atomic_file.h"

namespace rigcal::cli {
namespace {

namespace fs = std::filesystem;

TEST(SimulateBoard, BoardEpochsCalibrateThroughTheCommandLineAndCompareWithTheTruth) {
  testing::TestDirectory tmp("sim_board");
  const fs::path dir = tmp.path();
  // Two cameras 150 mm apart, 20 degrees between their axes.
  std::ofstream(dir / "rig.csv")
      << "x_mm,y_mm,z_mm,heading_deg,tilt_deg\n0,0,0,90,0\n150,0,0,70,0\n";
  const fs::path data = dir / "data";
  // clang-format off
  const CliRun sim = Rigcal({"simulate", "--out", data.string(), "--target", "chessboard:9x6:25",
                             "--layout", (dir / "rig.csv").string(),
                             "--width", "480", "--height", "270", "--pixel-size-mm", "0.01",
                             "--batches", "1", "--board-poses", "5", "--pair-poses", "4",
                             "--threads", "2", "--seed", "4"});
  // clang-format on
  ASSERT_EQ(sim.status, 0) << sim.err;
  EXPECT_NE(sim.out.find("chessboard:9x6:25 moved before a fixed rig of 2 cameras: 1 sessions, "
                         "14 epochs, 28 images (480x270, png)"),
            std::string::npos)
      << sim.out;
  EXPECT_NE(sim.out.find("calibrate with: rigcal calibrate --target chessboard:9x6:25"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(data / "field.csv"));
  const auto truth = nlohmann::json::parse(*ReadFile(data / "truth.json"));
  EXPECT_EQ(truth["format"], "rigcal.sim-truth/1");
  EXPECT_EQ(truth["target"], "chessboard:9x6:25");
  const auto& epochs = truth["sessions"][0]["epochs"];
  ASSERT_EQ(epochs.size(), 14u);
  // The pair poses are seen whole by both cameras, with all 54 corners.
  const auto& last = epochs[13];
  EXPECT_EQ(last["meant_for"], nlohmann::json::array({0, 1}));
  EXPECT_EQ(last["images"][0]["corners"].size(), 54u);
  EXPECT_EQ(last["images"][1]["corners"].size(), 54u);

  const fs::path result = dir / "result.json";
  const CliRun cal = Rigcal({"calibrate", "--target", "chessboard:9x6:25", "--epochs",
                             (data / "s1").string(), "--fix", "b1,b2", "--out", result.string()});
  ASSERT_EQ(cal.status, 0) << cal.err;
  const auto r = ReadCalibrationResult(result);
  ASSERT_TRUE(r.ok()) << r.error();
  std::printf("board: sigma0 %.4f px, n %d\n", r->adjustment.sigma0_px, r->adjustment.observations);
  EXPECT_LT(r->adjustment.sigma0_px, 0.15);
  // Every board the truth has whole in an image is found (x and y of 54 corners).
  int views = 0;
  for (const auto& epoch : epochs) {
    for (const auto& image : epoch["images"]) views += image["corners"].size() == 54u;
  }
  EXPECT_GE(views, 2 * 5 + 2 * 4);
  EXPECT_EQ(r->adjustment.observations, 2 * 54 * views);
  for (const ResultCamera& c : r->cameras) {
    const double f = truth["cameras"][static_cast<size_t>(c.index)]["interior"]["f"].get<double>();
    EXPECT_NEAR(c.interior[kF], f, 3e-3 * f) << "camera " << c.index;
  }
  const auto& t1 = truth["cameras"][1]["relative"]["T_mm"];
  EXPECT_LT((r->cameras[1].t_mm - Eigen::Vector3d(t1[0], t1[1], t1[2])).norm(), 2.0);

  const CliRun cmp = Rigcal({"compare", result.string(), (data / "truth.json").string()});
  ASSERT_EQ(cmp.status, 0) << cmp.err;
  std::printf("%s", cmp.out.c_str());
  EXPECT_NE(cmp.out.find("  1 Tx "), std::string::npos) << cmp.out;
  EXPECT_NE(cmp.out.find("  0 f "), std::string::npos) << cmp.out;
  EXPECT_NE(cmp.out.find("parameters: within 1 sigma"), std::string::npos) << cmp.out;
}

TEST(SimulateBoard, BadBoardOptionsAreOneClearLine) {
  testing::TestDirectory tmp("sim_board_bad");
  const CliRun r =
      Rigcal({"simulate", "--out", (tmp.path() / "d").string(), "--target", "chessboard:9x6:25",
              "--board-poses", "0", "--pair-poses", "0", "--no-images"});
  EXPECT_EQ(r.status, kExitFailed);
  EXPECT_NE(r.err.find("not both 0"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1);
  EXPECT_EQ(Rigcal({"simulate", "--out", "x", "--target", "chessboard:9"}).status, kExitUsage);
}

}  // namespace
}  // namespace rigcal::cli
