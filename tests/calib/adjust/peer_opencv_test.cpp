// SPDX-License-Identifier: Apache-2.0
// rigcal beside OpenCV on the same corners (issue 30, "Peers, side by side").
//
// A stereo pair at 640x480, 100 mm apart (the layout of OpenCV's stereo
// sample), and a 9x6 chessboard of 25 mm squares; the true corners get
// 0.2 px of noise. Both tools fit the same model to the same corners by
// least squares:
//   - `--model opencv` against calibrateCamera per camera, then
//     stereoCalibrate refining everything (OpenCV's stereo sample), on the
//     views both cameras see, k1 k2 p1 p2 k3;
//   - `--model kannala-brandt` on 120° lenses against fisheye::calibrate,
//     camera by camera, on every view.
// One least-squares problem each, so rigcal's reprojection RMS must be no
// higher than OpenCV's, and its lens and relative orientation no further
// from the truth than OpenCV's beyond a small share.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <random>

#include "calib/adjust/adjustment.h"
#include "calib/adjust/initialise.h"
#include "calib/board/board.h"
#include "calib/model/frames.h"
#include "calib/model/lens_models.h"
#include "calib/sim/board_scene.h"
#include "tests/calib/adjust/lens_error.h"

namespace rigcal {
namespace {

constexpr double kNoisePx = 0.2;

struct View {
  int epoch = 0;  // into CalibrationData::epochs
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
};

struct PairData {
  BoardScene scene;
  CalibrationData data;
  std::vector<View> views[2];  // per camera, as OpenCV takes them
};

PairData MakePair(LensModelId model, double hfov_deg, bool both_cameras_only, uint64_t seed) {
  BoardSceneOptions o;
  o.rig.num_cameras = 2;
  o.rig.layout = {CameraMount{}, CameraMount{Eigen::Vector3d(100.0, 0.0, 0.0), 0.0, 0.0, 0.0}};
  o.rig.geometry = ImageGeometry{640, 480, 0.0025};
  o.rig.interior.model = model;
  o.rig.interior.hfov_deg = hfov_deg;
  o.poses_per_camera = both_cameras_only ? 1 : 10;
  o.poses_per_pair = 14;
  o.seed = seed;
  auto scene = MakeBoardScene(o);
  EXPECT_TRUE(scene.ok()) << scene.error();
  PairData out;
  if (!scene.ok()) return out;
  out.scene = std::move(*scene);
  out.data.planar_target = true;
  out.data.control =
      BoardControlPoints(BoardSpec{o.board.columns, o.board.rows, o.board.square_mm});
  out.data.batch_names = {"s1"};
  for (const SimCamera& c : out.scene.rig.cameras) out.data.cameras.push_back(c.geometry);
  std::mt19937_64 random(seed + 7);
  std::normal_distribution<double> noise(0.0, kNoisePx);
  const auto& epochs = out.scene.batches[0];
  for (size_t e = 0; e < epochs.size(); ++e) {
    const EpochPoints& per_camera = out.scene.corners[0][e];
    if (both_cameras_only && (per_camera[0].empty() || per_camera[1].empty())) continue;
    ObservedEpoch epoch;
    epoch.id = epochs[e].id;
    for (int cam = 0; cam < 2; ++cam) {
      const CameraPoints& corners = per_camera[static_cast<size_t>(cam)];
      if (corners.empty()) continue;
      Shot shot;
      shot.camera = cam;
      View view;
      view.epoch = static_cast<int>(out.data.epochs.size());
      for (const TrueImagePoint& p : corners) {
        const Eigen::Vector2d pixel = p.pixel + Eigen::Vector2d(noise(random), noise(random));
        shot.points.push_back({p.code, pixel});
        const Eigen::Vector3d& x = out.data.control.at(p.code).position;
        view.object.emplace_back(x.x(), x.y(), x.z());
        view.image.emplace_back(pixel.x(), pixel.y());
      }
      epoch.shots.push_back(std::move(shot));
      out.views[cam].push_back(std::move(view));
    }
    out.data.epochs.push_back(std::move(epoch));
  }
  return out;
}

struct RigcalFit {
  double rms_px = 0.0;  // sqrt(mean squared residual per coordinate)
  double camera_rms_px[2] = {0.0, 0.0};
  std::vector<CameraAdjustment> cameras;
};

RigcalFit CalibrateWithRigcal(const PairData& pair, LensModelId model, Method method) {
  RigcalFit out;
  const auto start = Initialise(pair.data, 0, {}, {model, model});
  EXPECT_TRUE(start.ok()) << start.error();
  if (!start.ok()) return out;
  AdjustmentOptions options;
  options.master = 0;
  options.method = method;
  options.robust = false;  // plain least squares, as OpenCV's
  const auto result = Adjust(pair.data, *start, options);
  EXPECT_TRUE(result.ok()) << result.error();
  if (!result.ok()) return out;
  double sum[2] = {0.0, 0.0};
  size_t n[2] = {0, 0};
  for (const ObservationResidual& r : result->residuals) {
    sum[r.camera] += r.residual_px.squaredNorm();
    n[r.camera] += 2;
  }
  out.rms_px = std::sqrt((sum[0] + sum[1]) / static_cast<double>(n[0] + n[1]));
  for (int cam = 0; cam < 2; ++cam)
    out.camera_rms_px[cam] = std::sqrt(sum[cam] / static_cast<double>(std::max<size_t>(n[cam], 1)));
  out.cameras = result->cameras;
  return out;
}

// The lens against the truth over the camera's own corners, after the
// rotation that best maps the true rays onto the estimated ones
// (lens_error.h): on one camera alone a principal point and a turn of the
// camera trade against each other.
double LensErrorPx(const CameraInterior& estimate, const SimCamera& truth,
                   const std::vector<View>& views) {
  std::vector<Eigen::Vector2d> pixels;
  for (const View& v : views)
    for (const cv::Point2d& p : v.image) pixels.emplace_back(p.x, p.y);
  return testing::ModelRmsPx(estimate, truth, pixels);
}

// OpenCV's camera matrix and distortion as rigcal's opencv or
// kannala-brandt parameters (the same numbers: lens_models.h).
CameraInterior InteriorFromOpenCv(LensModelId model, const cv::Mat& k, const cv::Mat& dist) {
  CameraInterior c;
  c.model = model;
  c[0] = k.at<double>(0, 0);
  c[1] = k.at<double>(1, 1);
  c[2] = k.at<double>(0, 2);
  c[3] = k.at<double>(1, 2);
  for (int i = 0; i < static_cast<int>(dist.total()); ++i) c[4 + i] = dist.at<double>(i);
  return c;
}

std::vector<std::vector<cv::Point3d>> Objects(const std::vector<View>& views) {
  std::vector<std::vector<cv::Point3d>> out;
  for (const View& v : views) out.push_back(v.object);
  return out;
}
std::vector<std::vector<cv::Point2d>> Images(const std::vector<View>& views) {
  std::vector<std::vector<cv::Point2d>> out;
  for (const View& v : views) out.push_back(v.image);
  return out;
}

TEST(PeerOpenCv, StereoPairOpenCvModelAgainstStereoCalibrate) {
  for (const uint64_t seed : {3u, 4u, 5u}) {
    SCOPED_TRACE(seed);
    const PairData pair = MakePair(LensModelId::kOpenCv, 60.0, true, seed);
    ASSERT_GE(pair.views[0].size(), 10u);
    ASSERT_EQ(pair.views[0].size(), pair.views[1].size());
    const cv::Size size(640, 480);
    const auto object = Objects(pair.views[0]);
    // OpenCV wants float corners for calibrateCamera's planar start.
    std::vector<std::vector<cv::Point3f>> object_f;
    std::vector<std::vector<cv::Point2f>> image_f[2];
    for (const auto& v : object) object_f.emplace_back(v.begin(), v.end());
    for (int cam = 0; cam < 2; ++cam)
      for (const auto& v : Images(pair.views[cam])) image_f[cam].emplace_back(v.begin(), v.end());
    cv::Mat k[2], dist[2];
    for (int cam = 0; cam < 2; ++cam) {
      std::vector<cv::Mat> rvecs, tvecs;
      cv::calibrateCamera(object_f, image_f[cam], size, k[cam], dist[cam], rvecs, tvecs);
    }
    cv::Mat r, t, e, f;
    const cv::TermCriteria criteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12);
    const double opencv_rms_per_point =
        cv::stereoCalibrate(object_f, image_f[0], image_f[1], k[0], dist[0], k[1], dist[1], size, r,
                            t, e, f, cv::CALIB_USE_INTRINSIC_GUESS, criteria);
    // stereoCalibrate's figure is per point (x and y together); as rigcal's,
    // per coordinate.
    const double opencv_rms = opencv_rms_per_point / std::sqrt(2.0);

    const RigcalFit rigcal = CalibrateWithRigcal(pair, LensModelId::kOpenCv, Method::kRig);
    ASSERT_EQ(rigcal.cameras.size(), 2u);
    ASSERT_TRUE(rigcal.cameras[1].master_from_cam.has_value());
    const Rigid3d cv_rel = CvCamFromCvMaster(*rigcal.cameras[1].master_from_cam);
    const Eigen::Vector3d t_cv(t.at<double>(0), t.at<double>(1), t.at<double>(2));
    const Rigid3d true_rel = CvCamFromCvMaster(pair.scene.rig.cameras[1].master_from_cam);
    const double rigcal_t_error = (cv_rel.translation - true_rel.translation).norm();
    const double opencv_t_error = (t_cv - true_rel.translation).norm();
    double lens_error[2][2];
    for (int cam = 0; cam < 2; ++cam) {
      lens_error[cam][0] = LensErrorPx(rigcal.cameras[static_cast<size_t>(cam)].interior,
                                       pair.scene.rig.cameras[cam], pair.views[cam]);
      lens_error[cam][1] = LensErrorPx(InteriorFromOpenCv(LensModelId::kOpenCv, k[cam], dist[cam]),
                                       pair.scene.rig.cameras[cam], pair.views[cam]);
    }
    std::printf(
        "seed %d: RMS rigcal %.5f px, OpenCV %.5f px; T error rigcal %.3f mm, OpenCV %.3f mm; "
        "lens error cam0 %.3f / %.3f px, cam1 %.3f / %.3f px\n",
        static_cast<int>(seed), rigcal.rms_px, opencv_rms, rigcal_t_error, opencv_t_error,
        lens_error[0][0], lens_error[0][1], lens_error[1][0], lens_error[1][1]);
    EXPECT_LE(rigcal.rms_px, opencv_rms * (1.0 + 1e-4));
    EXPECT_LE(rigcal_t_error, 1.1 * opencv_t_error + 0.05);
    for (int cam = 0; cam < 2; ++cam)
      EXPECT_LE(lens_error[cam][0], 1.05 * lens_error[cam][1] + 0.01) << "camera " << cam;
  }
}

TEST(PeerOpenCv, WideLensKannalaBrandtAgainstFisheyeCalibrate) {
  for (const uint64_t seed : {3u, 4u}) {
    SCOPED_TRACE(seed);
    const PairData pair = MakePair(LensModelId::kKannalaBrandt, 120.0, false, seed);
    const RigcalFit rigcal =
        CalibrateWithRigcal(pair, LensModelId::kKannalaBrandt, Method::kSingle);
    ASSERT_EQ(rigcal.cameras.size(), 2u);
    for (int cam = 0; cam < 2; ++cam) {
      const auto& views = pair.views[cam];
      ASSERT_GE(views.size(), 10u);
      const cv::Size size(640, 480);
      cv::Mat k, dist;
      std::vector<cv::Mat> rvecs, tvecs;
      const cv::TermCriteria criteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12);
      double opencv_rms_per_point = NAN;
      try {
        opencv_rms_per_point = cv::fisheye::calibrate(
            Objects(views), Images(views), size, k, dist, rvecs, tvecs,
            cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW, criteria);
      } catch (const cv::Exception& error) {
        // OpenCV's fisheye calibration fails on some sets (opencv #23962);
        // rigcal must not.
        std::printf("seed %d camera %d: fisheye::calibrate failed: %s\n", static_cast<int>(seed),
                    cam, error.what());
      }
      const double rigcal_lens = LensErrorPx(rigcal.cameras[static_cast<size_t>(cam)].interior,
                                             pair.scene.rig.cameras[cam], views);
      // At the noise, and the lens as close as ~18 views of a 9x6 board
      // with 0.2 px noise determine it (about 0.05-0.2 px).
      EXPECT_LT(rigcal.camera_rms_px[cam], 1.05 * kNoisePx) << "camera " << cam;
      EXPECT_LT(rigcal_lens, 0.3) << "camera " << cam;
      if (!std::isfinite(opencv_rms_per_point)) continue;
      const double opencv_lens =
          LensErrorPx(InteriorFromOpenCv(LensModelId::kKannalaBrandt, k, dist),
                      pair.scene.rig.cameras[cam], views);
      std::printf(
          "seed %d camera %d: lens error rigcal %.4f px, OpenCV fisheye %.4f px (its RMS "
          "%.4f px per point)\n",
          static_cast<int>(seed), cam, rigcal_lens, opencv_lens, opencv_rms_per_point);
      EXPECT_LE(rigcal.camera_rms_px[cam], opencv_rms_per_point / std::sqrt(2.0) * (1.0 + 1e-4))
          << "camera " << cam;
      EXPECT_LE(rigcal_lens, 1.05 * opencv_lens + 0.01) << "camera " << cam;
    }
  }
}

}  // namespace
}  // namespace rigcal
