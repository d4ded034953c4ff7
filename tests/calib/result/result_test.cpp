// SPDX-License-Identifier: Apache-2.0
#include "calib/result/result.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "calib/model/lens_models.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

namespace fs = std::filesystem;

CalibrationResult Example() {
  CalibrationResult r;
  r.method = "single";
  r.master = 1;
  for (int i = 0; i < 2; ++i) {
    ResultCamera c;
    c.index = i;
    c.geometry = {1920, 1080, 0.0025};
    for (int k = 0; k < kNumInteriorParams; ++k) {
      c.interior[k] = 0.1 * (k + 1) + i;
      c.interior_sigma[static_cast<size_t>(k)] = 1e-4 * (k + 1);
    }
    c.interior_sigma[kB2] = std::numeric_limits<double>::quiet_NaN();
    c.t_mm = {1.5 * i, -2.0, 3.25};
    c.phi_omega_kappa_deg = {45.0 * i, 1.0, -2.0};
    c.spread = ResultSpread{7, {0.1, 0.2, 0.3}, {0.01, 0.02, 0.03}};
    c.rms_x_px = 0.1;
    c.rms_y_px = 0.2;
    c.rms_xy_px = std::hypot(0.1, 0.2);
    c.observations = 100 + i;
    c.extra["sigma_px"] = 0.11;
    r.cameras.push_back(c);
  }
  r.adjustment = {402, 30, 372, 0.101, 17, 2, nlohmann::json::object()};
  r.adjustment.extra["termination"] = "CONVERGENCE";
  r.check_points.count = 12;
  r.check_points.rms_mm = {0.3, 0.2, 0.9};
  r.extra["batches"] = {{"names", {"s1", "s2"}}};
  return r;
}

TEST(Result, RoundTripsEveryKeyOfFormatsMd) {
  const fs::path path = fs::path(RIGCAL_BINARY_DIR) / "test_tmp" / "result_roundtrip.json";
  fs::create_directories(path.parent_path());
  ASSERT_TRUE(WriteCalibrationResult(path, Example()).ok());
  const auto back = ReadCalibrationResult(path);
  ASSERT_TRUE(back.ok()) << back.error();
  const auto json = CalibrationResultToJson(*back);
  EXPECT_EQ(json["format"], "rigcal.calibration/1");
  EXPECT_EQ(json["method"], "single");
  EXPECT_EQ(json["master"], 1);
  for (const char* key : {"index", "width", "height", "pixel_size_mm", "interior", "interior_sigma",
                          "relative", "rms_px", "observations"}) {
    EXPECT_TRUE(json["cameras"][0].contains(key)) << key;
  }
  EXPECT_TRUE(json["cameras"][0]["relative"].contains("spread"));
  EXPECT_TRUE(json["cameras"][0]["interior_sigma"]["b2"].is_null());
  EXPECT_DOUBLE_EQ(back->cameras[1].interior[kF], 1.3);
  EXPECT_TRUE(std::isnan(back->cameras[1].interior_sigma[kB2]));
  EXPECT_EQ(back->cameras[1].t_mm, Eigen::Vector3d(1.5, -2.0, 3.25));
  EXPECT_EQ(back->cameras[0].spread->epochs, 7);
  EXPECT_EQ(back->adjustment.dof, 372);
  EXPECT_EQ(json["adjustment"]["termination"], "CONVERGENCE");
  EXPECT_EQ(back->adjustment.extra.value("termination", std::string()), "CONVERGENCE");
  EXPECT_EQ(back->check_points.count, 12);
  EXPECT_DOUBLE_EQ(back->cameras[0].extra["sigma_px"].get<double>(), 0.11);
  EXPECT_EQ(back->extra["batches"]["names"][1], "s2");
}

TEST(Result, RejectsBrokenFilesNamingTheKey) {
  const fs::path path = fs::path(RIGCAL_BINARY_DIR) / "test_tmp" / "result_broken.json";
  fs::create_directories(path.parent_path());
  auto json = CalibrationResultToJson(Example());
  json["cameras"][1]["interior"].erase("k1");
  ASSERT_TRUE(WriteFileAtomically(path, json.dump()).ok());
  auto r = ReadCalibrationResult(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("cameras[1].interior.k1: is missing"), std::string::npos) << r.error();

  json = CalibrationResultToJson(Example());
  json["method"] = "both";
  ASSERT_TRUE(WriteFileAtomically(path, json.dump()).ok());
  r = ReadCalibrationResult(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("method"), std::string::npos) << r.error();

  // The solver's outcome is a string (report.cpp reads it as one).
  json = CalibrationResultToJson(Example());
  json["adjustment"]["termination"] = 3;
  ASSERT_TRUE(WriteFileAtomically(path, json.dump()).ok());
  r = ReadCalibrationResult(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("adjustment.termination: is not a string"), std::string::npos)
      << r.error();
  json = CalibrationResultToJson(Example());
  json["adjustment"].erase("termination");  // files before it
  ASSERT_TRUE(WriteFileAtomically(path, json.dump()).ok());
  EXPECT_TRUE(ReadCalibrationResult(path).ok());

  ASSERT_TRUE(WriteFileAtomically(path, "{ not json").ok());
  r = ReadCalibrationResult(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("not valid JSON"), std::string::npos);
}

// Issue 29, 6: report said PASS, compare exited 0 and export wrote camera_-1
// on files like these; each is refused naming the key and the value.
TEST(Result, RejectsValuesNoCalibrationHas) {
  const fs::path path = fs::path(RIGCAL_BINARY_DIR) / "test_tmp" / "result_values.json";
  fs::create_directories(path.parent_path());
  using Mutation = std::function<void(nlohmann::json&)>;
  const std::vector<std::pair<Mutation, std::string>> cases = {
      {[](auto& j) { j["cameras"] = nlohmann::json::array(); }, "cameras: is empty"},
      {[](auto& j) { j["cameras"][1]["interior"]["f"] = 0.0; }, "cameras[1].interior.f: 0 is not"},
      {[](auto& j) { j["cameras"][0]["width"] = 0; }, "cameras[0].width: 0 px"},
      {[](auto& j) { j["cameras"][0]["height"] = 1 << 20; }, "cameras[0].height: 1048576 px"},
      {[](auto& j) { j["cameras"][0]["pixel_size_mm"] = -0.0025; },
       "cameras[0].pixel_size_mm: -0.0025"},
      {[](auto& j) { j["master"] = 5; }, "master: 5 is not the index"},
      {[](auto& j) { j["cameras"][1]["index"] = -1; }, "cameras[1].index: -1 is negative"},
      {[](auto& j) { j["cameras"][1]["index"] = 0; }, "cameras[1].index: 0 is another"},
      {[](auto& j) {
         j["cameras"][1]["relative"]["R"] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
       },
       "cameras[1].relative.R: is not a rotation"},
      {[](auto& j) {
         j["cameras"][1]["relative"]["R"] = {{-1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
       },
       "cameras[1].relative.R: is not a rotation"},
      {[](auto& j) { j["cameras"][0]["interior_sigma"]["k1"] = -1e-5; },
       "cameras[0].interior_sigma.k1: -1e-05 is not a sigma"},
      {[](auto& j) { j["cameras"][0]["rms_px"]["xy"] = -1; }, "cameras[0].rms_px.xy: -1"},
      {[](auto& j) { j["cameras"][0]["observations"] = -3; }, "cameras[0].observations: -3"},
      {[](auto& j) { j["adjustment"]["sigma0_px"] = -0.1; }, "adjustment.sigma0_px: -0.1"},
      {[](auto& j) { j["adjustment"]["rejected"] = -2; }, "adjustment.rejected: -2"},
      {[](auto& j) { j["check_points"]["count"] = -1; }, "check_points.count: -1"},
      {[](auto& j) { j["check_points"]["rms_mm"]["Z"] = -0.5; }, "check_points.rms_mm.Z: -0.5"},
  };
  for (const auto& [mutate, expected] : cases) {
    auto json = CalibrationResultToJson(Example());
    mutate(json);
    ASSERT_TRUE(WriteFileAtomically(path, json.dump()).ok());
    const auto r = ReadCalibrationResult(path);
    ASSERT_FALSE(r.ok()) << expected;
    EXPECT_NE(r.error().find(expected), std::string::npos) << r.error();
    EXPECT_LT(r.error().size(), 200u) << r.error();
  }
  // A pixel model's focal lengths, fx and fy.
  auto pixel = Example();
  for (ResultCamera& c : pixel.cameras) {
    c.interior = InteriorFromPinhole(LensModelId::kKannalaBrandt, c.geometry, {2.0, 0.0, 0.0});
    c.interior_sigma.fill(0.0);
  }
  auto json = CalibrationResultToJson(pixel);
  ASSERT_TRUE(WriteFileAtomically(path, json.dump()).ok());
  ASSERT_TRUE(ReadCalibrationResult(path).ok()) << ReadCalibrationResult(path).error();
  json["cameras"][0]["interior"]["fy"] = -800.0;
  ASSERT_TRUE(WriteFileAtomically(path, json.dump()).ok());
  const auto r = ReadCalibrationResult(path);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("cameras[0].interior.fy: -800 is not a focal length"), std::string::npos)
      << r.error();
}

}  // namespace
}  // namespace rigcal
