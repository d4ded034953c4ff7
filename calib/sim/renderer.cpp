// SPDX-License-Identifier: Apache-2.0
#include "calib/sim/renderer.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "calib/model/camera_model.h"
#include "calib/model/lens_models.h"
#include "calib/sim/random.h"
#include "calib/target/marker_geometry.h"

namespace rigcal {
namespace {

// A pixel is supersampled when an outline comes within this many pixel
// footprints of its centre: a little more than the half diagonal (0.71), so
// that the footprint estimate, which ignores distortion, stays conservative.
constexpr double kEdgeFootprints = 0.9;

// How far any sheet of the plane reaches beyond where a centred, unturned
// sheet would: its offset, the corners its turn swings out, and what a lift
// shifts at grazing incidence (up to 3 lifts).
double MaxSheetShift(const FieldPlane& plane, double half_sheet) {
  double shift = 0.0;
  for (const CellPlacement& p : plane.cell_placement) {
    const double c = std::abs(std::cos(p.turn_rad)), s = std::abs(std::sin(p.turn_rad));
    shift = std::max(shift, p.offset.cwiseAbs().maxCoeff() + half_sheet * (c + s - 1.0) +
                                3.0 * std::abs(p.lift_mm));
  }
  return shift;
}

// One plane, with the products that stay constant over a frame.
struct PlaneFrame {
  const FieldPlane* plane = nullptr;
  double albedo = 0.0;
  double pitch = 0.0;
  double centre_n = 0.0;  // n · (C - origin) > 0: the camera is in front
  double centre_u = 0.0;  // u · (C - origin)
  double centre_v = 0.0;  // v · (C - origin)
  // Nearest that a neighbouring cell's sheet comes to its cell's border.
  double neighbour_gap = 0.0;
};

class FrameSampler {
 public:
  FrameSampler(const SimField& field, const SimCamera& camera, const Rigid3d& world_from_cam,
               const RenderOptions& options)
      : field_(field), camera_(camera), world_from_cam_(world_from_cam), options_(options) {
    const FieldOptions& fo = field.options;
    for (int code = 0; code < kNumInternalCodes; ++code) {
      coded_.push_back(CodedMarkerPrint(code, fo.coded_radius_mm));
    }
    common_ = CommonMarkerPrint(fo.common_side_mm);
    half_sheet_ = 0.5 * fo.sheet_side_mm;
    const double half_gap = 0.5 * (fo.pitch_mm - fo.sheet_side_mm);
    const Eigen::Vector3d& c = world_from_cam.translation;
    for (const FieldPlane& p : field.planes) {
      PlaneFrame f;
      f.plane = &p;
      f.albedo = p.name == "floor" ? options.floor : options.wall;
      f.pitch = fo.pitch_mm;
      f.centre_n = p.n.dot(c - p.origin);
      f.centre_u = p.u.dot(c - p.origin);
      f.centre_v = p.v.dot(c - p.origin);
      f.neighbour_gap = half_gap - MaxSheetShift(p, half_sheet_);
      if (f.centre_n > 0.0) planes_.push_back(f);
    }
    footprint_per_mm_ =
        camera.geometry.pixel_size_mm / PinholeOf(camera.interior, camera.geometry).f;
  }

  // Reflectance at pixel (col, row); when `edge` is given, also whether an
  // outline comes near enough to need supersampling.
  double Sample(double col, double row, bool* edge) const {
    Eigen::Vector3d cam_ray;
    if (!CameraRay(camera_, col, row, &cam_ray)) {
      if (edge) *edge = false;
      return options_.background;
    }
    const Eigen::Vector3d ray = world_from_cam_.rotation * cam_ray;
    double best_t = std::numeric_limits<double>::infinity();
    const PlaneFrame* hit = nullptr;
    double hit_a = 0.0, hit_b = 0.0, hit_denom = 0.0;
    for (const PlaneFrame& f : planes_) {
      const double denom = f.plane->n.dot(ray);
      if (denom >= -1e-12) continue;  // parallel, or seen from behind
      const double t = -f.centre_n / denom;
      if (t >= best_t) continue;
      const double a = f.centre_u + t * f.plane->u.dot(ray);
      const double b = f.centre_v + t * f.plane->v.dot(ray);
      if (!f.plane->SurfaceContains({a, b})) continue;
      best_t = t;
      hit = &f;
      hit_a = a;
      hit_b = b;
      hit_denom = denom;
    }
    if (hit == nullptr) {
      if (edge) *edge = false;
      return options_.background;
    }
    double footprint = 0.0;
    if (edge) {
      // Distance times the pixel's angle, stretched by the incidence.
      const double ray2 = ray.squaredNorm();
      const double cos_incidence = std::max(-hit_denom / std::sqrt(ray2), 0.05);
      footprint = best_t * std::sqrt(ray2) * footprint_per_mm_ / cos_incidence;
    }
    return Reflectance(*hit, hit_a, hit_b, ray, hit_denom, footprint, edge);
  }

 private:
  double Reflectance(const PlaneFrame& f, double a, double b, const Eigen::Vector3d& ray,
                     double denom, double footprint, bool* edge) const {
    const FieldPlane& p = *f.plane;
    const double reach = kEdgeFootprints * footprint;
    double nearest = std::min({a - p.surface_min.x(), p.surface_max.x() - a, b - p.surface_min.y(),
                               p.surface_max.y() - b});
    double reflectance = f.albedo;
    const int ci = static_cast<int>(std::floor(a / f.pitch));
    const int ri = static_cast<int>(std::floor(b / f.pitch));
    if (ci >= 0 && ci < p.num_columns && ri >= 0 && ri < p.num_rows) {
      const int m = p.cell_marker[static_cast<size_t>(ri * p.num_columns + ci)];
      const CellPlacement placement = p.Placement(ci, ri);
      const double lattice_u = a - (ci + 0.5) * f.pitch, lattice_v = b - (ri + 0.5) * f.pitch;
      // A neighbour's sheet is at least this far away: half the gap between
      // centred sheets beyond the cell border, less what an off-lattice
      // neighbour may have moved towards it.
      const double to_cell_border =
          0.5 * f.pitch - std::max(std::abs(lattice_u), std::abs(lattice_v));
      if (m < 0 || !p.cell_placement.empty()) {
        nearest = std::min(nearest, to_cell_border + f.neighbour_gap);
      }
      if (m >= 0) {
        // A sheet standing off the plane: where the ray meets its surface.
        double su = lattice_u, sv = lattice_v;
        if (placement.lift_mm != 0.0) {
          const double dt = placement.lift_mm / denom;
          su += dt * p.u.dot(ray);
          sv += dt * p.v.dot(ray);
        }
        su -= placement.offset.x();
        sv -= placement.offset.y();
        // Into the marker's own (turned) frame.
        const double c = std::cos(placement.turn_rad), s = std::sin(placement.turn_rad);
        const double lu = c * su + s * sv, lv = -s * su + c * sv;
        const double ex = std::abs(lu) - half_sheet_, ey = std::abs(lv) - half_sheet_;
        if (ex <= 0.0 && ey <= 0.0) {
          reflectance = options_.paper;
          nearest = std::min(nearest, std::min(-ex, -ey));
          const FieldMarker& marker = field_.truth.markers[static_cast<size_t>(m)];
          const PrintedMarker& print = marker.kind == MarkerKind::kCoded
                                           ? coded_[static_cast<size_t>(marker.internal)]
                                           : common_;
          const Eigen::Vector2d uv(lu, lv);
          const double extent = print.HalfExtent();
          if (std::max(std::abs(lu), std::abs(lv)) <= extent + reach) {
            if (print.BlackAt(uv)) reflectance = options_.ink;
            if (edge) nearest = std::min(nearest, print.DistanceToNearestOutline(uv));
          }
        } else {
          nearest = std::min(nearest, std::hypot(std::max(ex, 0.0), std::max(ey, 0.0)));
        }
      }
    }
    if (edge) *edge = nearest < reach;
    return reflectance;
  }

  const SimField& field_;
  const SimCamera& camera_;
  const Rigid3d& world_from_cam_;
  const RenderOptions& options_;
  std::vector<PrintedMarker> coded_;
  PrintedMarker common_;
  double half_sheet_ = 0.0;
  std::vector<PlaneFrame> planes_;
  double footprint_per_mm_ = 0.0;
};

}  // namespace

Status RenderOptions::Validate() const {
  auto fail = [](const std::string& what) { return MakeError("render options: " + what); };
  if (supersampling < 1 || supersampling > 16) return fail("supersampling must be in 1..16");
  for (const double r : {ink, paper, wall, floor, background}) {
    if (!(r >= 0.0 && r <= 1.0)) return fail("reflectances must be in [0, 1]");
  }
  if (!(gain > 0.0)) return fail("gain must be > 0");
  if (!(illumination_gradient >= 0.0 && illumination_gradient < 1.0) ||
      !(vignetting >= 0.0 && vignetting < 1.0)) {
    return fail("illumination_gradient and vignetting must be in [0, 1)");
  }
  if (!(blur_sigma_px >= 0.0) || !(noise_sigma >= 0.0)) return fail("blur and noise must be >= 0");
  return OkStatus();
}

Expected<cv::Mat> RenderReflectance(const ImageGeometry& geometry, const RenderOptions& options,
                                    uint64_t seed, const ReflectanceSampler& sample) {
  if (const Status s = options.Validate(); !s.ok()) return s.failure();
  const int width = geometry.width, height = geometry.height;
  if (width < 1 || height < 1) return MakeError("render: the camera has no image size");
  Random random(MixSeed(seed, 5));

  // Illumination gradient direction and the shading constants.
  const double angle = random.Uniform(0.0, 2.0 * std::numbers::pi);
  const double gx = std::cos(angle), gy = std::sin(angle);
  const double cx = 0.5 * (width - 1), cy = 0.5 * (height - 1);
  const double corner2 = cx * cx + cy * cy;
  const double corner = std::sqrt(corner2);

  const int n = options.supersampling;
  const double inv_samples = 1.0 / (n * n);
  cv::Mat irradiance(height, width, CV_32F);
  for (int row = 0; row < height; ++row) {
    auto* out = irradiance.ptr<float>(row);
    const double dy = row - cy;
    for (int col = 0; col < width; ++col) {
      bool edge = false;
      double r = sample(col, row, &edge);
      if (edge && n > 1) {
        double sum = 0.0;
        for (int j = 0; j < n; ++j) {
          for (int i = 0; i < n; ++i) {
            sum += sample(col - 0.5 + (i + 0.5) / n, row - 0.5 + (j + 0.5) / n, nullptr);
          }
        }
        r = sum * inv_samples;
      }
      const double dx = col - cx;
      const double shading =
          (1.0 + options.illumination_gradient * (gx * dx + gy * dy) / (2.0 * corner)) *
          (1.0 - options.vignetting * (dx * dx + dy * dy) / corner2);
      out[col] = static_cast<float>(options.gain * r * shading);
    }
  }
  if (options.blur_sigma_px > 0.0) {
    cv::GaussianBlur(irradiance, irradiance, cv::Size(0, 0), options.blur_sigma_px, 0.0,
                     cv::BORDER_REPLICATE);
  }
  cv::Mat image(height, width, CV_8U);
  for (int row = 0; row < height; ++row) {
    const auto* in = irradiance.ptr<float>(row);
    auto* out = image.ptr<uint8_t>(row);
    for (int col = 0; col < width; ++col) {
      const double v =
          in[col] + (options.noise_sigma > 0.0 ? random.Normal(options.noise_sigma) : 0.0);
      out[col] = cv::saturate_cast<uint8_t>(v);
    }
  }
  return image;
}

Expected<cv::Mat> RenderImage(const SimField& field, const SimCamera& camera,
                              const Rigid3d& world_from_cam, const RenderOptions& options,
                              uint64_t seed) {
  if (const Status s = options.Validate(); !s.ok()) return s.failure();
  const FrameSampler sampler(field, camera, world_from_cam, options);
  return RenderReflectance(
      camera.geometry, options, seed,
      [&sampler](double col, double row, bool* edge) { return sampler.Sample(col, row, edge); });
}

std::string ImageFormatExtension(ImageFormat format) {
  switch (format) {
    case ImageFormat::kPng:
      return "png";
    case ImageFormat::kJpeg:
      return "jpg";
    case ImageFormat::kPgm:
      return "pgm";
  }
  return "png";
}

Expected<std::vector<unsigned char>> EncodeImage(const cv::Mat& image, ImageFormat format,
                                                 int jpeg_quality) {
  std::vector<unsigned char> bytes;
  std::vector<int> params;
  if (format == ImageFormat::kJpeg) params = {cv::IMWRITE_JPEG_QUALITY, jpeg_quality};
  if (format == ImageFormat::kPng) params = {cv::IMWRITE_PNG_COMPRESSION, 3};
  try {
    if (!cv::imencode("." + ImageFormatExtension(format), image, bytes, params)) {
      return MakeError("cannot encode the image as " + ImageFormatExtension(format));
    }
  } catch (const cv::Exception& e) {
    return MakeError(
        fmt::format("cannot encode the image as {}: {}", ImageFormatExtension(format), e.what()));
  }
  return bytes;
}

}  // namespace rigcal
