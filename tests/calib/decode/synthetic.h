// SPDX-License-Identifier: Apache-2.0
#pragma once
// Test images drawn for the detector's unit tests: markers of docs/markers.md on a
// plane, drawn as fine polygons through a plane-to-image homography on an
// 8x supersampled canvas, area-averaged down, blurred and noised. The true
// image point of a marker is the homography's image of its centre.
//
// (The accuracy figures of the issue come from the simulator's renderer;
// this is only for small, targeted cases.)

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

#include "calib/field/field.h"

namespace rigcal::testing {

struct DrawnMarker {
  MarkerKind kind = MarkerKind::kCommon;
  int internal = -1;
  uint16_t code = 0;
  Eigen::Vector2d centre_mm;  // on the plane; u = +x, v = +y
};

struct PlaneScene {
  int width = 640;
  int height = 480;
  double coded_radius_mm = 10.0;
  double common_side_mm = 20.0;
  double pitch_mm = 40.0;
  Eigen::Matrix3d image_from_plane = Eigen::Matrix3d::Identity();  // mm -> px
  std::vector<DrawnMarker> markers;
  double white = 210.0, black = 25.0;
  double blur_sigma_px = 0.7;
  double noise_sigma = 2.0;
  unsigned seed = 1;
};

// Camera of focal length f px at `centre` (mm; the plane is z = 0, seen from
// z < 0), turned by `tilt_x`, `tilt_y` (degrees, about the plane's x and y
// axes) and `roll` (degrees), looking at the plane point `target`.
inline Eigen::Matrix3d LookAtPlane(double f, int width, int height, const Eigen::Vector2d& target,
                                   double distance, double tilt_x, double tilt_y, double roll) {
  const double d2r = M_PI / 180.0;
  auto rx = [](double a) {
    Eigen::Matrix3d r;
    r << 1, 0, 0, 0, std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a);
    return r;
  };
  auto ry = [](double a) {
    Eigen::Matrix3d r;
    r << std::cos(a), 0, std::sin(a), 0, 1, 0, -std::sin(a), 0, std::cos(a);
    return r;
  };
  auto rz = [](double a) {
    Eigen::Matrix3d r;
    r << std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1;
    return r;
  };
  // cam_from_plane: a camera looking along +z of the plane frame (towards
  // the plane from z < 0), x right, y down: image col ~ x, row ~ y.
  const Eigen::Matrix3d r = rz(roll * d2r) * rx(tilt_x * d2r) * ry(tilt_y * d2r);
  const Eigen::Vector3d target3(target.x(), target.y(), 0.0);
  const Eigen::Vector3d centre = target3 - distance * (r.transpose() * Eigen::Vector3d::UnitZ());
  const Eigen::Vector3d t = -r * centre;
  Eigen::Matrix3d k;
  k << f, 0, 0.5 * (width - 1), 0, f, 0.5 * (height - 1), 0, 0, 1;
  Eigen::Matrix3d m;
  m.col(0) = r.col(0);
  m.col(1) = r.col(1);
  m.col(2) = t;
  return k * m;
}

inline Eigen::Vector2d ApplyH(const Eigen::Matrix3d& h, const Eigen::Vector2d& p) {
  return (h * p.homogeneous()).hnormalized();
}

namespace detail {

inline void FillPolygon(cv::Mat& canvas, const Eigen::Matrix3d& h,
                        const std::vector<Eigen::Vector2d>& poly, double value) {
  constexpr int kShift = 8;
  std::vector<cv::Point> pts;
  for (const auto& p : poly) {
    const Eigen::Vector2d q = ApplyH(h, p) * (1 << kShift);
    pts.emplace_back(static_cast<int>(std::lround(q.x())), static_cast<int>(std::lround(q.y())));
  }
  const cv::Point* data = pts.data();
  const int n = static_cast<int>(pts.size());
  cv::fillPoly(canvas, &data, &n, 1, cv::Scalar(value), cv::LINE_8, kShift);
}

inline std::vector<Eigen::Vector2d> Circle(const Eigen::Vector2d& c, double r, int n = 256) {
  std::vector<Eigen::Vector2d> out;
  for (int i = 0; i < n; ++i) {
    const double t = 2.0 * M_PI * i / n;
    out.push_back(c + r * Eigen::Vector2d(std::cos(t), std::sin(t)));
  }
  return out;
}

inline std::vector<Eigen::Vector2d> Rect(const Eigen::Vector2d& c, double hu, double hv) {
  return {c + Eigen::Vector2d(-hu, -hv), c + Eigen::Vector2d(hu, -hv), c + Eigen::Vector2d(hu, hv),
          c + Eigen::Vector2d(-hu, hv)};
}

}  // namespace detail

// Lattice positions (units of p) by bit, then D1, D2, D3.
inline constexpr double kDrawLattice[9][2] = {{0, -1}, {-1, 0}, {0, 0},  {-1, 1}, {0, 1},
                                              {1, 1},  {1, 0},  {1, -1}, {-1, -1}};

inline cv::Mat Render(const PlaneScene& s,
                      const std::vector<std::vector<Eigen::Vector2d>>& clutter = {}) {
  constexpr int kSs = 8;
  cv::Mat canvas(s.height * kSs, s.width * kSs, CV_8U, cv::Scalar(s.white));
  Eigen::Matrix3d ss;
  ss << kSs, 0, 0.5 * (kSs - 1), 0, kSs, 0.5 * (kSs - 1), 0, 0, 1;
  const Eigen::Matrix3d h = ss * s.image_from_plane;
  using detail::Circle;
  using detail::FillPolygon;
  using detail::Rect;
  for (const auto& poly : clutter) FillPolygon(canvas, h, poly, s.black);
  for (const DrawnMarker& m : s.markers) {
    const Eigen::Vector2d c = m.centre_mm;
    if (m.kind == MarkerKind::kCoded) {
      const double r = s.coded_radius_mm, p = 0.5 * r;
      FillPolygon(canvas, h, Circle(c, r), s.black);
      for (int k = 0; k < 9; ++k) {
        const bool orientation = k >= 6;
        if (!orientation && (m.internal >> k) & 1) continue;  // bit 1 = dot absent
        const Eigen::Vector2d q = c + p * Eigen::Vector2d(kDrawLattice[k][0], kDrawLattice[k][1]);
        FillPolygon(canvas, h, Circle(q, (orientation ? 0.15 : 0.09) * r, 96), s.white);
      }
    } else {
      const double a = s.common_side_mm;
      FillPolygon(canvas, h, Rect(c, 0.5 * a, 0.5 * a), s.black);
      FillPolygon(canvas, h, Circle(c, 0.3 * a), s.white);
      FillPolygon(canvas, h, Rect(c, 0.2 * a, 0.025 * a), s.black);
      FillPolygon(canvas, h, Rect(c, 0.025 * a, 0.2 * a), s.black);
    }
  }
  cv::Mat small;
  cv::resize(canvas, small, cv::Size(s.width, s.height), 0, 0, cv::INTER_AREA);
  cv::Mat f;
  small.convertTo(f, CV_32F);
  if (s.blur_sigma_px > 0) cv::GaussianBlur(f, f, cv::Size(0, 0), s.blur_sigma_px);
  if (s.noise_sigma > 0) {
    std::mt19937 rng(s.seed);
    std::normal_distribution<float> noise(0.0f, static_cast<float>(s.noise_sigma));
    for (int r = 0; r < f.rows; ++r) {
      float* row = f.ptr<float>(r);
      for (int c = 0; c < f.cols; ++c) row[c] += noise(rng);
    }
  }
  cv::Mat out;
  f.convertTo(out, CV_8U);
  return out;
}

inline Eigen::Vector2d TruePixel(const PlaneScene& s, const DrawnMarker& m) {
  return ApplyH(s.image_from_plane, m.centre_mm);
}

// A planar grid field of `cols` x `rows` with coded markers where `coded`
// says (col, row, internal); the rest common. Drawn markers match it.
inline Field GridField(PlaneScene* scene, int cols, int rows,
                       const std::vector<std::array<int, 3>>& coded) {
  Field field;
  field.pitch_mm = scene->pitch_mm;
  field.coded_radius_mm = scene->coded_radius_mm;
  field.common_side_mm = scene->common_side_mm;
  for (int c = 0; c < cols; ++c) {
    for (int r = 0; r < rows; ++r) {
      FieldMarker f;
      f.code = MakeExternalCode(c, r);
      f.position = Eigen::Vector3d(c * scene->pitch_mm, r * scene->pitch_mm, 0.0);
      f.normal = Eigen::Vector3d(0, 0, -1);
      f.u_axis = Eigen::Vector3d(1, 0, 0);
      for (const auto& k : coded) {
        if (k[0] == c && k[1] == r) {
          f.kind = MarkerKind::kCoded;
          f.internal = k[2];
        }
      }
      field.markers.push_back(f);
      DrawnMarker d;
      d.kind = f.kind;
      d.internal = f.internal;
      d.code = f.code;
      d.centre_mm = f.position->head<2>();
      scene->markers.push_back(d);
    }
  }
  field.Reindex();
  return field;
}

}  // namespace rigcal::testing
