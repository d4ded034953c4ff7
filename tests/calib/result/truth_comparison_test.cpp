// SPDX-License-Identifier: Apache-2.0
#include "calib/result/truth_comparison.h"

#include <gtest/gtest.h>

#include <cmath>

namespace rigcal {
namespace {

using nlohmann::json;

json TruthCamera(double f, const Eigen::Vector3d& t, const Eigen::Vector3d& angles) {
  json interior;
  for (const auto name : kInteriorParamNames) interior[std::string(name)] = 0.0;
  interior["f"] = f;
  return {{"interior", interior},
          {"relative",
           {{"T_mm", {t.x(), t.y(), t.z()}},
            {"phi_omega_kappa_deg", {angles.x(), angles.y(), angles.z()}}}}};
}

class TruthComparisonTest : public ::testing::Test {
 protected:
  void SetUp() override {
    truth_ = {{"format", "rigcal.sim-truth/1"},
              {"master", 0},
              {"cameras",
               {TruthCamera(4.0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()),
                TruthCamera(4.1, {100.0, 0.0, 0.0}, {179.9, 0.0, 10.0})}}};
    for (int i = 0; i < 2; ++i) {
      ResultCamera c;
      c.index = i;
      c.interior_sigma.fill(0.0);  // fixed, left out
      c.interior_sigma[kF] = 0.01;
      result_.cameras.push_back(c);
    }
    result_.cameras[0].interior[kF] = 4.025;  // +2.5 sigma
    result_.cameras[1].interior[kF] = 4.1;
    result_.cameras[1].t_mm = {100.35, 0.0, 0.0};                   // +3.5 sigma
    result_.cameras[1].phi_omega_kappa_deg = {-179.95, 0.0, 10.0};  // 0.15 degrees across the wrap
    result_.cameras[1].extra["relative_sigma"] = {{"T_mm", {0.1, 0.1, 0.1}},
                                                  {"phi_omega_kappa_deg", {0.1, 0.1, 0.1}}};
  }
  json truth_;
  CalibrationResult result_;
};

TEST_F(TruthComparisonTest, EveryAdjustedParameterAgainstItsSigma) {
  const auto c = CompareWithTruth(result_, truth_, "truth.json");
  ASSERT_TRUE(c.ok()) << c.error();
  // f of both cameras, and the six relative elements of the slave.
  ASSERT_EQ(c->parameters.size(), 8u);
  EXPECT_EQ(c->parameters[0].name, "f");
  EXPECT_NEAR(c->parameters[0].z(), 2.5, 1e-9);
  const ParameterError& tx = c->parameters[2];
  EXPECT_EQ(tx.name, "Tx");
  EXPECT_NEAR(tx.z(), 3.5, 1e-9);
  const ParameterError& phi = c->parameters[5];
  EXPECT_EQ(phi.name, "phi");
  EXPECT_NEAR(phi.error(), 0.15, 1e-9);
  EXPECT_EQ(c->Within(1.0), 5);
  EXPECT_EQ(c->Within(2.0), 6);
  EXPECT_EQ(c->Within(3.0), 7);
  EXPECT_EQ(c->Largest()->name, "Tx");
  const std::string text = FormatTruthComparison(*c);
  EXPECT_NE(text.find("8 parameters: within 1 sigma 62.5 %, 2 sigma 75.0 %, 3 sigma 87.5 %"),
            std::string::npos)
      << text;
  for (size_t start = 0, end; (end = text.find('\n', start)) != std::string::npos;
       start = end + 1) {
    EXPECT_LE(end - start, 100u) << text.substr(start, end - start);
  }
}

TEST_F(TruthComparisonTest, AMismatchNamesTheKey) {
  json bad = truth_;
  bad["cameras"].erase(1);
  auto c = CompareWithTruth(result_, bad, "truth.json");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("truth.json: cameras: has 1, no camera 1"), std::string::npos)
      << c.error();
  bad = truth_;
  bad["cameras"][1]["interior"].erase("k1");
  c = CompareWithTruth(result_, bad, "truth.json");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("truth.json: cameras[1].interior.k1: is missing"), std::string::npos)
      << c.error();
  bad = truth_;
  bad["format"] = "rigcal.calibration/1";
  EXPECT_FALSE(CompareWithTruth(result_, bad, "truth.json").ok());
}

}  // namespace
}  // namespace rigcal
