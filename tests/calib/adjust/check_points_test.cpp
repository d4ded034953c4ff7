// SPDX-License-Identifier: Apache-2.0
// Check points (issue 11, item 4): the forward intersection and its gross-error
// test on hand-made rays, then a wrong label on a check point of a simulated
// rig, found, removed and reported, the figures back to normal.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "calib/adjust/calibrate.h"
#include "calib/adjust/check_points.h"
#include "calib/present/calibration_result.h"
#include "calib/present/summary.h"
#include "calib/result/result.h"
#include "calib/sim/random.h"
#include "tests/calib/adjust/fixture.h"
#include "tests/calib/adjust/sim_data.h"

namespace rigcal {
namespace {

// Cameras on an arc 2.5 m from a point near the origin, all looking at it.
struct RayFixture {
  ImageGeometry geometry{1920, 1080, 0.0025};
  CameraInterior interior = testing::WebcamInterior(4.1);
  std::vector<Rigid3d> poses;

  explicit RayFixture(int n) {
    for (int k = 0; k < n; ++k) {
      const double a = -0.6 + 1.2 * k / std::max(1, n - 1);
      const Eigen::Vector3d centre(2500.0 * std::sin(a), 300.0 * (k % 2), 2500.0 * std::cos(a));
      poses.push_back(testing::LookAt(centre, {50.0 * k, -40.0, 30.0}));
    }
  }

  // The rays of `x`, with Gaussian noise of sigma_px on the pixels.
  std::vector<Ray> Rays(const Eigen::Vector3d& x, double sigma_px, Random* random) const {
    std::vector<Ray> rays;
    for (const Rigid3d& pose : poses) {
      Eigen::Vector2d px;
      EXPECT_TRUE(ProjectToPixel(interior, geometry, pose, x, &px));
      if (random) px += Eigen::Vector2d(random->Normal(sigma_px), random->Normal(sigma_px));
      rays.push_back({&interior, &geometry, pose, px, std::max(sigma_px, 1e-3)});
    }
    return rays;
  }
};

TEST(ForwardIntersection, NoiseFreeRaysMeetAtThePoint) {
  const RayFixture f(5);
  const Eigen::Vector3d x(120.0, -80.0, 210.0);
  const Intersection i = Intersect(f.Rays(x, 0.0, nullptr));
  ASSERT_TRUE(i.point) << i.why;
  EXPECT_LT((*i.point - x).norm(), 1e-6);
  EXPECT_TRUE(i.rejected.empty());
  ASSERT_EQ(i.used.size(), 5u);
  for (const RayTest& t : i.used) {
    EXPECT_LT(t.residual_px.norm(), 1e-6);
    EXPECT_DOUBLE_EQ(t.critical, 3.72);  // five rays control both directions of each
  }
  const auto plain = ForwardIntersect(f.Rays(x, 0.0, nullptr));
  ASSERT_TRUE(plain);
  EXPECT_LT((*plain - x).norm(), 1e-6);
}

TEST(ForwardIntersection, SaysWhyItCannotIntersect) {
  const RayFixture f(3);
  const Eigen::Vector3d x(0.0, 0.0, 0.0);
  std::vector<Ray> rays = f.Rays(x, 0.0, nullptr);
  EXPECT_EQ(Intersect({}).why, "seen in no image with an adjusted orientation");
  EXPECT_EQ(Intersect({rays[0]}).why, "seen in one image only");
  // The same image twice: parallel rays.
  const Intersection same = Intersect({rays[0], rays[0]});
  EXPECT_FALSE(same.point);
  EXPECT_NE(same.why.find("deg apart"), std::string::npos) << same.why;
  EXPECT_FALSE(ForwardIntersect({rays[0], rays[0]}));
}

TEST(ForwardIntersection, TwoRaysThatDisagreeAreNotGuessedBetween) {
  const RayFixture f(2);
  std::vector<Ray> rays = f.Rays({10.0, 20.0, 30.0}, 0.1, nullptr);
  rays[1].pixel.y() += 8.0;  // across the epipolar line (cameras side by side)
  const Intersection i = Intersect(rays);
  EXPECT_FALSE(i.point);
  EXPECT_NE(i.why.find("its 2 rays disagree"), std::string::npos) << i.why;
  EXPECT_NE(i.why.find("> 3.29"), std::string::npos) << i.why;  // one direction checked
  // Without the test the two rays give a point.
  EXPECT_TRUE(ForwardIntersect(rays));
}

TEST(ForwardIntersection, DataSnoopingRemovesTheOneWrongRay) {
  const RayFixture f(6);
  Random random(3);
  const Eigen::Vector3d x(-60.0, 40.0, 100.0);
  for (int wrong = 0; wrong < 6; ++wrong) {
    std::vector<Ray> rays = f.Rays(x, 0.1, &random);
    rays[static_cast<size_t>(wrong)].pixel += Eigen::Vector2d(3.0, -2.0);  // ~36 sigma
    const Intersection i = Intersect(rays);
    ASSERT_TRUE(i.point) << i.why;
    ASSERT_EQ(i.rejected.size(), 1u) << "wrong ray " << wrong;
    EXPECT_EQ(i.rejected[0].ray, static_cast<size_t>(wrong));
    EXPECT_GT(i.rejected[0].normalised, 3.72);
    EXPECT_EQ(i.used.size(), 5u);
    EXPECT_LT((*i.point - x).norm(), 0.5);
    // The plain intersection is pulled off by the wrong ray.
    EXPECT_GT((*ForwardIntersect(rays) - x).norm(), (*i.point - x).norm());
  }
}

// Normalised residuals of good rays follow chi^2 with rank degrees of
// freedom: the mean of w^2 is 2 for a point checked in both directions, and
// about alpha = 0.1 % of them fail.
TEST(ForwardIntersection, NormalisedResidualsOfGoodRaysHaveTheirDistribution) {
  const RayFixture f(4);
  Random random(17);
  double sum_w2 = 0.0;
  int tested = 0, rejected = 0, intersected = 0;
  const int points = testing::kSanitizedBuild ? 200 : 2000;
  for (int k = 0; k < points; ++k) {
    const Eigen::Vector3d x(random.Uniform(-400, 400), random.Uniform(-300, 300),
                            random.Uniform(-300, 300));
    const Intersection i = Intersect(f.Rays(x, 0.2, &random));
    rejected += static_cast<int>(i.rejected.size());
    if (!i.point) continue;
    ++intersected;
    for (const RayTest& t : i.used) {
      ASSERT_EQ(t.critical, 3.72);
      sum_w2 += t.normalised * t.normalised;
      ++tested;
    }
  }
  const double mean_w2 = sum_w2 / tested;
  std::printf("%d points, %d rays tested: mean w^2 %.3f (expected 2), %d rejected\n", points,
              tested, mean_w2, rejected);
  EXPECT_EQ(intersected, points);
  EXPECT_NEAR(mean_w2, 2.0, testing::kSanitizedBuild ? 0.3 : 0.1);
  EXPECT_LE(rejected, 3 + points * 8 / 1000);  // about 4 rays x 0.1 % of the points
}

// The case: a grid shifted by one pitch in one image labels a check
// point's neighbour with the check point's code. The adjustment never sees
// check points, so nothing but the intersection can catch it.
class WrongCheckLabel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // Five cameras, as the rig of the issue.
    SceneOptions scene_options = testing::SmallSceneOptions(5, 1, 3);
    scene_options.rig.num_cameras = 5;
    auto scene = MakeSyntheticScene(scene_options);
    ASSERT_TRUE(scene.ok()) << scene.error();
    data_ = new CalibrationData(
        testing::CalibrationDataFromScene(*scene, NoisyObservations(*scene, 0.1, 11)));
    CalibrateOptions options;
    options.check_points = 12;
    options.adjustment.master = scene->rig.master;
    options.adjustment.compute_covariance = false;
    options.batch_stability = false;
    auto report = Calibrate(*data_, options);
    ASSERT_TRUE(report.ok()) << report.error();
    report_ = new CalibrationReport(std::move(*report));
  }
  static void TearDownTestSuite() {
    delete data_;
    delete report_;
  }

  // In camera `cam`'s first oriented image of check point `code`, the
  // nearest other marker's image point labelled `code` in place of the check
  // point's own. Returns the shot's name.
  static std::string Mislabel(CalibrationData* data, int cam, uint16_t code) {
    for (size_t e = 0; e < data->epochs.size(); ++e) {
      ObservedEpoch& epoch = data->epochs[e];
      for (Shot& shot : epoch.shots) {
        if (shot.camera != cam || !report_->adjustment.world_from_cam[e][static_cast<size_t>(cam)])
          continue;
        auto own = std::find_if(shot.points.begin(), shot.points.end(),
                                [&](const ImagePoint& p) { return p.code == code; });
        if (own == shot.points.end()) continue;
        const ImagePoint* nearest = nullptr;
        for (const ImagePoint& p : shot.points) {
          if (p.code != code &&
              (!nearest || (p.pixel - own->pixel).norm() < (nearest->pixel - own->pixel).norm()))
            nearest = &p;
        }
        if (!nearest) continue;
        own->pixel = nearest->pixel;
        return ShotName(*data, epoch, shot);
      }
    }
    return {};
  }

  static CalibrationData* data_;
  static CalibrationReport* report_;
};

CalibrationData* WrongCheckLabel::data_ = nullptr;
CalibrationReport* WrongCheckLabel::report_ = nullptr;

void Print(const char* label, const CheckPointReport& r, int cam) {
  std::printf(
      "%s: all cameras RMS X/Y/Z %.3f %.3f %.3f mm; camera %d %.3f %.3f %.3f mm; %d rejected\n",
      label, r.rms_mm(0), r.rms_mm(1), r.rms_mm(2), cam, r.camera_rms_mm[cam](0),
      r.camera_rms_mm[cam](1), r.camera_rms_mm[cam](2), r.NumRejected());
}

TEST_F(WrongCheckLabel, CleanDataRejectsNothing) {
  ASSERT_TRUE(report_->check_points);
  const CheckPointReport& r = *report_->check_points;
  Print("clean", r, 0);
  EXPECT_EQ(r.NumRejected(), 0);
  ASSERT_EQ(r.points.size(), 12u);
  EXPECT_EQ(r.count, 12);
  for (const CheckPointResult& p : r.points) {
    ASSERT_TRUE(p.intersected_mm) << FormatExternalCode(p.code) << ": " << p.why;
    EXPECT_GE(p.rays, 2);
    EXPECT_LT((*p.intersected_mm - p.surveyed_mm).norm(), 2.0);
  }
  EXPECT_LT(r.rms_mm.maxCoeff(), 1.0);
  // One camera's own rays of a point come from a few stations only.
  for (const Eigen::Vector3d& c : r.camera_rms_mm) EXPECT_LT(c.maxCoeff(), 3.0);
}

// Every check point camera 0 sees, mislabelled in turn.
TEST_F(WrongCheckLabel, IsFoundRemovedAndReported) {
  const CheckPointReport& clean = *report_->check_points;
  IntersectionOptions plain;
  plain.snoop = false;
  int tried = 0;
  double worst_camera0 = 0.0;
  for (const uint16_t code : clean.codes) {
    CalibrationData wrong = *data_;
    const std::string image = Mislabel(&wrong, 0, code);
    if (image.empty()) continue;
    // The sanitizer build's slow autodiff: three cases there.
    if (testing::kSanitizedBuild && tried == 3) break;
    ++tried;
    const CheckPointReport before =
        EvaluateCheckPoints(wrong, report_->adjustment, clean.codes, clean.mode, plain);
    const CheckPointReport after =
        EvaluateCheckPoints(wrong, report_->adjustment, clean.codes, clean.mode);
    std::printf("%s mislabelled in %s\n", FormatExternalCode(code).c_str(), image.c_str());
    Print("  no test", before, 0);
    Print("  data snooping", after, 0);
    worst_camera0 = std::max(worst_camera0, before.camera_rms_mm[0].maxCoeff());
    // Without the test the one ray spoils the overall figure.
    EXPECT_GT(before.rms_mm.maxCoeff(), 1.5 * clean.rms_mm.maxCoeff());

    ASSERT_EQ(after.NumRejected(), 1) << FormatExternalCode(code);
    const auto point = std::find_if(after.points.begin(), after.points.end(),
                                    [&](const CheckPointResult& p) { return p.code == code; });
    ASSERT_NE(point, after.points.end());
    ASSERT_EQ(point->rejected.size(), 1u);
    EXPECT_EQ(point->rejected[0].image, image);
    EXPECT_EQ(point->rejected[0].camera, 0);
    EXPECT_GT(point->rejected[0].normalised, 10.0);
    ASSERT_TRUE(point->intersected_mm) << point->why;
    EXPECT_EQ(point->rays, [&] {
      for (const CheckPointResult& p : clean.points)
        if (p.code == code) return p.rays - 1;
      return -1;
    }());
    // The figures are those of the data without the wrong image point.
    CalibrationData without = wrong;
    for (size_t e = 0; e < without.epochs.size(); ++e) {
      for (Shot& shot : without.epochs[e].shots) {
        if (ShotName(without, without.epochs[e], shot) != image) continue;
        std::erase_if(shot.points, [&](const ImagePoint& p) { return p.code == code; });
      }
    }
    const CheckPointReport never =
        EvaluateCheckPoints(without, report_->adjustment, clean.codes, clean.mode);
    EXPECT_EQ(never.NumRejected(), 0);
    EXPECT_EQ(after.count, never.count);
    EXPECT_LT((after.rms_mm - never.rms_mm).cwiseAbs().maxCoeff(), 1e-9);
    for (size_t cam = 0; cam < after.camera_rms_mm.size(); ++cam) {
      EXPECT_EQ(after.camera_count[cam], never.camera_count[cam]);
      if (after.camera_count[cam] > 0) {
        EXPECT_LT((after.camera_rms_mm[cam] - never.camera_rms_mm[cam]).cwiseAbs().maxCoeff(), 1e-9)
            << "camera " << cam;
      }
    }
    EXPECT_LT(after.rms_mm.maxCoeff(), 1.1 * clean.rms_mm.maxCoeff());
  }
  EXPECT_GE(tried, 3);
  // As in the issue, some wrong label spoils camera 0's own figure too.
  if (!testing::kSanitizedBuild) {
    EXPECT_GT(worst_camera0, 10.0 * clean.camera_rms_mm[0].maxCoeff());
  }
}

// result.json carries every check point with its rejected observations and
// the per-camera figures (docs/formats.md), and the summary names the rejection.
TEST_F(WrongCheckLabel, ResultJsonAndSummaryNameTheRejectedObservation) {
  const CheckPointReport& clean = *report_->check_points;
  CalibrationData wrong = *data_;
  uint16_t code = 0;
  std::string image;
  for (const uint16_t c : clean.codes) {
    image = Mislabel(&wrong, 0, c);
    if (!image.empty()) {
      code = c;
      break;
    }
  }
  ASSERT_FALSE(image.empty());
  CalibrationReport report = *report_;
  report.check_points = EvaluateCheckPoints(wrong, report.adjustment, clean.codes, clean.mode);
  ASSERT_EQ(report.check_points->NumRejected(), 1);

  const nlohmann::json j = CalibrationResultToJson(MakeCalibrationResult(wrong, report));
  auto back = CalibrationResultFromJson(j, "result.json");
  ASSERT_TRUE(back.ok()) << back.error();
  const nlohmann::json& cp = j.at("check_points");
  ASSERT_EQ(cp.at("points").size(), clean.codes.size());
  int rejected = 0;
  for (const nlohmann::json& p : cp.at("points")) {
    ASSERT_TRUE(p.at("intersected_mm").is_array()) << p.dump();
    EXPECT_EQ(p.at("surveyed_mm").size(), 3u);
    EXPECT_GE(p.at("rays").get<int>(), 2);
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(p.at("diff_mm")[k].get<double>(),
                  p.at("intersected_mm")[k].get<double>() - p.at("surveyed_mm")[k].get<double>(),
                  1e-9);
    }
    for (const nlohmann::json& r : p.at("rejected")) {
      ++rejected;
      EXPECT_EQ(p.at("code").get<std::string>(), FormatExternalCode(code));
      EXPECT_EQ(r.at("image").get<std::string>(), image);
      EXPECT_EQ(r.at("camera").get<int>(), 0);
      EXPECT_GT(r.at("normalised").get<double>(), r.at("critical").get<double>());
      EXPECT_EQ(r.at("residual_px").size(), 2u);
    }
  }
  EXPECT_EQ(rejected, 1);
  ASSERT_EQ(cp.at("per_camera").size(), 5u);
  for (size_t cam = 0; cam < 5; ++cam) {
    const nlohmann::json& c = cp.at("per_camera")[cam];
    EXPECT_EQ(c.at("index").get<size_t>(), cam);
    EXPECT_EQ(c.at("count").get<int>(), report.check_points->camera_count[cam]);
    if (c.at("count").get<int>() > 0) {
      EXPECT_NEAR(c.at("rms_mm").at("X").get<double>(), report.check_points->camera_rms_mm[cam](0),
                  1e-12);
    }
  }
  // Read back, the list survives for the report.
  EXPECT_EQ(CalibrationResultToJson(*back).at("check_points"), cp);

  const std::string summary = FormatSummary(wrong, report);
  const std::string line = "check point " + FormatExternalCode(code) + ": rejected in " + image;
  const size_t at = summary.find(line);
  ASSERT_NE(at, std::string::npos) << summary;
  std::printf("summary: %s\n", summary.substr(at, summary.find('\n', at) - at).c_str());
  EXPECT_NE(summary.find("1 observation rejected by the gross-error test"), std::string::npos);
}

}  // namespace
}  // namespace rigcal
