// SPDX-License-Identifier: Apache-2.0
// rigcal demo prints the calibration against the virtual rig's truth.
#include <gtest/gtest.h>

#include <filesystem>

#include "tests/testing/test_directory.h"
#include "tests/tools/rigcal/run_rigcal.h"

namespace rigcal::cli {
namespace {

TEST(DemoCommand, ComparesTheResultWithTheTruth) {
  testing::TestDirectory tmp("demo_cli");
  const CliRun r = Rigcal({"demo", "--out", tmp.path().string(), "--cameras", "3", "--width",
                           "1280", "--height", "720", "--poses", "4", "--seed", "2"});
  ASSERT_EQ(r.status, 0) << r.err << r.out;
  EXPECT_NE(r.out.find("Against the truth (error = estimate - truth"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("parameters: within 1 sigma"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("  2 kappa "), std::string::npos) << r.out;
  EXPECT_TRUE(std::filesystem::exists(tmp.path() / "truth.json"));
  EXPECT_NE(r.out.find("truth:       " + (tmp.path() / "truth.json").string()), std::string::npos);
}

}  // namespace
}  // namespace rigcal::cli
