#include "calib/result/result.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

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

}  // namespace
}  // namespace rigcal
