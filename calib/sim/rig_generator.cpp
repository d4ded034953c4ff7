// SPDX-License-Identifier: Apache-2.0
#include "calib/sim/rig_generator.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <map>
#include <numbers>
#include <optional>

#include "calib/model/lens_models.h"
#include "calib/model/rotation.h"
#include "calib/sim/random.h"
#include "util/atomic_file.h"

namespace rigcal {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> SplitCommas(std::string_view line) {
  std::vector<std::string_view> out;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    out.push_back(
        Trim(line.substr(start, comma == std::string_view::npos ? comma : comma - start)));
    if (comma == std::string_view::npos) return out;
    start = comma + 1;
  }
}

std::optional<double> ParseNumber(std::string_view text) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  double value = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (text.empty() || ec != std::errc() || ptr != text.data() + text.size() ||
      !std::isfinite(value)) {
    return std::nullopt;
  }
  return value;
}

Eigen::Matrix3d SmallRotation(Random& random, double sigma_rad) {
  const Eigen::Vector3d aa(random.Normal(sigma_rad), random.Normal(sigma_rad),
                           random.Normal(sigma_rad));
  return RotationFromAngleAxis(aa.data());
}

}  // namespace

Status RigOptions::Validate() const {
  auto fail = [](const std::string& what) { return MakeError("rig options: " + what); };
  const int m = layout.empty() ? num_cameras : static_cast<int>(layout.size());
  if (m < 1) return fail("a rig needs at least one camera");
  if (master < 0 || master >= m)
    return fail(fmt::format("master {} is not a camera index", master));
  if (geometry.width < 2 || geometry.height < 2 || !(geometry.pixel_size_mm > 0.0)) {
    return fail("image geometry needs width, height >= 2 and pixel_size_mm > 0");
  }
  // Models of a pinhole with distortion cannot see 90 deg off the axis; of
  // them fraser's polynomial folds first.
  const double widest =
      interior.model == LensModelId::kKannalaBrandt || interior.model == LensModelId::kDoubleSphere
          ? 250.0
      : interior.model == LensModelId::kFraser ? 170.0
                                               : 150.0;
  if (!(interior.hfov_deg > 1.0 && interior.hfov_deg < widest)) {
    return fail(fmt::format("hfov_deg must be in (1, {:.0f}) for lens model {}", widest,
                            LensModelName(interior.model)));
  }
  if (!(mounting_sigma_deg >= 0.0) || !(mounting_sigma_mm >= 0.0)) {
    return fail("mounting sigmas must be >= 0");
  }
  return OkStatus();
}

Eigen::Matrix3d BodyFromCamRotation(const CameraMount& mount) {
  const double h = mount.heading_deg * kDegToRad, t = mount.tilt_deg * kDegToRad;
  const Eigen::Vector3d view(std::cos(t) * std::cos(h), std::cos(t) * std::sin(h), std::sin(t));
  // Right of the view direction; for a camera looking straight up or down
  // the heading alone fixes it.
  Eigen::Vector3d x = view.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-9) x = Eigen::Vector3d(std::sin(h), -std::cos(h), 0.0);
  x.normalize();
  const Eigen::Vector3d z = -view;
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  const double roll = mount.roll_deg * kDegToRad;
  return r * Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

std::vector<CameraMount> RingLayout(int num_cameras, double radius_mm, double tilt_deg) {
  std::vector<CameraMount> mounts;
  for (int i = 0; i < num_cameras; ++i) {
    CameraMount m;
    m.heading_deg = 360.0 * i / num_cameras;
    const double h = m.heading_deg * kDegToRad;
    m.position_mm = radius_mm * Eigen::Vector3d(std::cos(h), std::sin(h), 0.0);
    m.tilt_deg = tilt_deg;
    mounts.push_back(m);
  }
  return mounts;
}

Expected<std::vector<CameraMount>> ParseLayout(std::string_view text, const std::string& source) {
  std::vector<CameraMount> mounts;
  std::map<std::string, size_t> column;
  int line_number = 0;
  size_t start = 0;
  while (start <= text.size()) {
    const size_t end = std::min(text.find('\n', start), text.size());
    const std::string_view line = Trim(text.substr(start, end - start));
    start = end + 1;
    ++line_number;
    if (line.empty() || line.front() == '#') continue;
    const std::vector<std::string_view> cells = SplitCommas(line);
    if (column.empty()) {
      for (size_t i = 0; i < cells.size(); ++i) column[std::string(cells[i])] = i;
      for (const char* required : {"x_mm", "y_mm", "z_mm", "heading_deg", "tilt_deg"}) {
        if (!column.count(required)) {
          return MakeError(
              fmt::format("{}:{}: header lacks the column '{}'", source, line_number, required));
        }
      }
      continue;
    }
    auto value = [&](const char* name, double fallback) -> Expected<double> {
      const auto it = column.find(name);
      if (it == column.end()) return fallback;
      if (it->second >= cells.size()) {
        return MakeError(fmt::format("{}:{}: missing value for '{}'", source, line_number, name));
      }
      const auto v = ParseNumber(cells[it->second]);
      if (!v) {
        return MakeError(fmt::format("{}:{}: '{}' is not a number: '{}'", source, line_number, name,
                                     cells[it->second]));
      }
      return *v;
    };
    CameraMount m;
    double* targets[] = {&m.position_mm.x(), &m.position_mm.y(), &m.position_mm.z(),
                         &m.heading_deg,     &m.tilt_deg,        &m.roll_deg};
    const char* names[] = {"x_mm", "y_mm", "z_mm", "heading_deg", "tilt_deg", "roll_deg"};
    for (size_t i = 0; i < 6; ++i) {
      const Expected<double> v = value(names[i], 0.0);
      if (!v.ok()) return v.failure();
      *targets[i] = *v;
    }
    mounts.push_back(m);
  }
  if (column.empty()) return MakeError(source + ": no header line");
  if (mounts.empty()) return MakeError(source + ": no camera in the layout");
  return mounts;
}

Expected<std::vector<CameraMount>> ReadLayoutFile(const std::filesystem::path& path) {
  const Expected<std::string> text = ReadFile(path);
  if (!text.ok()) return text.failure();
  return ParseLayout(*text, path.string());
}

namespace {

// A lens of model prior.model for the simulator: typical distortion of its
// kind with a little spread, the principal point of `fraser`'s draw, and fx
// such that the image's half width sees half of hfov_deg.
CameraInterior OtherLens(const InteriorPrior& prior, const ImageGeometry& g,
                         const CameraInterior& fraser, Random& random) {
  const PinholeInterior pinhole = PinholeOf(fraser, g);
  CameraInterior c = InteriorFromPinhole(prior.model, g, pinhole);
  if (prior.model == LensModelId::kFraserK3) {
    c = fraser;
    c.model = prior.model;
    c[kK3] = -4e-6 + random.Normal(1e-6);
    return c;
  }
  const auto set = [&](int k, double v) { c[k] = v; };
  switch (prior.model) {
    case LensModelId::kOpenCv:
      set(4, -0.24 + random.Normal(0.02));
      set(5, 0.06 + random.Normal(0.01));
      set(6, random.Normal(2e-4));
      set(7, random.Normal(2e-4));
      set(8, -0.004 + random.Normal(0.001));
      break;
    case LensModelId::kOpenCvRational:
      set(4, 0.1 + random.Normal(0.01));
      set(5, 0.002 + random.Normal(3e-4));
      set(6, random.Normal(2e-4));
      set(7, random.Normal(2e-4));
      set(9, 0.4 + random.Normal(0.02));
      set(10, 0.003 + random.Normal(5e-4));
      break;
    case LensModelId::kKannalaBrandt:
      set(4, 0.02 + random.Normal(0.004));
      set(5, -0.006 + random.Normal(0.001));
      set(6, 0.001 + random.Normal(2e-4));
      set(7, -2e-4 + random.Normal(4e-5));
      break;
    case LensModelId::kDoubleSphere:
      set(4, -0.2 + random.Normal(0.02));
      set(5, 0.59 + random.Normal(0.01));
      break;
    case LensModelId::kFraser:
    case LensModelId::kFraserK3:
      break;
  }
  // fx from the pixel at half the width that a unit-fx lens puts the ray at
  // half the field of view; fy alike (square pixels, a little spread).
  const double half = 0.5 * prior.hfov_deg * kDegToRad;
  CameraInterior unit = c;
  unit[0] = unit[1] = 1.0;
  unit[2] = unit[3] = 0.0;
  Eigen::Vector2d at;
  const Eigen::Vector3d ray(std::sin(half), 0.0, -std::cos(half));
  const double f_scale = 1.0 + random.Normal(prior.f_sigma_rel);
  if (ProjectCameraPoint(unit, ImageGeometry{g.width, g.height, 1.0}, ray, &at) && at.x() > 0.0) {
    c[0] = c[1] = 0.5 * (g.width - 1) / at.x() * f_scale;
  }
  return c;
}

}  // namespace

Expected<SimRig> MakeRig(const RigOptions& options, uint64_t seed) {
  if (const Status s = options.Validate(); !s.ok()) return s.failure();
  const std::vector<CameraMount> mounts =
      options.layout.empty()
          ? RingLayout(options.num_cameras, options.ring_radius_mm, options.ring_tilt_deg)
          : options.layout;
  Random random(MixSeed(seed, 2));
  const InteriorPrior& prior = options.interior;
  const ImageGeometry& g = options.geometry;
  const double f_mean =
      0.5 * g.width * g.pixel_size_mm / std::tan(0.5 * prior.hfov_deg * kDegToRad);

  SimRig rig;
  rig.master = options.master;
  for (const CameraMount& mount : mounts) {
    SimCamera cam;
    cam.geometry = g;
    cam.nominal = mount;
    CameraInterior& in = cam.interior;
    in[kF] = f_mean * (1.0 + random.Normal(prior.f_sigma_rel));
    in[kX0] = random.Normal(prior.principal_point_sigma_px) * g.pixel_size_mm;
    in[kY0] = random.Normal(prior.principal_point_sigma_px) * g.pixel_size_mm;
    in[kK1] = prior.k1_mm2 + random.Normal(prior.k1_sigma);
    in[kK2] = prior.k2_mm4 + random.Normal(prior.k2_sigma);
    in[kP1] = random.Normal(prior.p_sigma);
    in[kP2] = random.Normal(prior.p_sigma);
    in[kB1] = random.Normal(prior.b_sigma);
    in[kB2] = random.Normal(prior.b_sigma);
    if (prior.model != LensModelId::kFraser) in = OtherLens(prior, g, in, random);
    cam.body_from_cam.rotation =
        BodyFromCamRotation(mount) * SmallRotation(random, options.mounting_sigma_deg * kDegToRad);
    cam.body_from_cam.translation =
        mount.position_mm + Eigen::Vector3d(random.Normal(options.mounting_sigma_mm),
                                            random.Normal(options.mounting_sigma_mm),
                                            random.Normal(options.mounting_sigma_mm));
    rig.cameras.push_back(cam);
  }
  rig.body_from_master = rig.cameras[static_cast<size_t>(rig.master)].body_from_cam;
  const Rigid3d master_from_body = rig.body_from_master.Inverse();
  for (SimCamera& cam : rig.cameras) {
    cam.master_from_cam = master_from_body * cam.body_from_cam;
    cam.cam_from_master = cam.master_from_cam.Inverse();
  }
  // The master's own transform is the identity exactly, not to rounding.
  rig.cameras[static_cast<size_t>(rig.master)].master_from_cam = Rigid3d();
  rig.cameras[static_cast<size_t>(rig.master)].cam_from_master = Rigid3d();
  return rig;
}

bool CameraRay(const SimCamera& camera, double col, double row, Eigen::Vector3d* ray) {
  if (camera.interior.model != LensModelId::kFraser)
    return UnprojectPixel(camera.interior, camera.geometry, Eigen::Vector2d(col, row), ray);
  double x, y, xc, yc;
  ImagePlaneFromPixel(camera.geometry, col, row, &x, &y);
  CorrectedFromMeasured(camera.interior.data(), x, y, &xc, &yc);
  *ray = Eigen::Vector3d(xc, yc, -camera.interior[kF]);
  return true;
}

}  // namespace rigcal
