// SPDX-License-Identifier: Apache-2.0
#include "calib/sim/hard_views.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <opencv2/imgcodecs.hpp>

#include "calib/model/rig.h"
#include "calib/sim/random.h"
#include "calib/sim/scene.h"

namespace rigcal {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

// The room: the default three walls (3 m, 4 m, 3 m, square corners) and
// 1 m of floor in front of the middle one; pitch 250 mm, sheets of 160 mm so
// that an off-lattice marker can move 45 mm. Gaps (about 4 % of the
// positions) and a door (three columns of the bottom four rows) on a random
// wall; one side wall off the lattice.
FieldOptions RoomField(const HardViewsOptions& o, Random& random) {
  FieldOptions f;
  f.coded_radius_mm = o.coded_radius_mm;
  f.common_side_mm = o.common_side_mm;
  f.sheet_side_mm = 160.0;
  f.num_coded = 28 + static_cast<int>(random.Below(21));
  f.irregular_planes = {random.Below(2) == 0 ? "wall0" : "wall2"};
  f.irregular_offset_mm = 0.5 * (f.pitch_mm - f.sheet_side_mm);
  int columns = 0;
  std::vector<int> first_column;
  for (const WallSpec& w : f.walls) {
    first_column.push_back(columns);
    columns += w.columns;
  }
  const int rows = f.wall_rows + f.floor_rows;
  for (int c = 0; c < columns; ++c) {
    for (int r = 0; r < rows; ++r) {
      if (random.Uniform() < 0.04) f.gaps.push_back(MakeExternalCode(c, r));
    }
  }
  const size_t door_wall = random.Below(f.walls.size());
  const int door_column =
      first_column[door_wall] + 1 + static_cast<int>(random.Below(f.walls[door_wall].columns - 4));
  for (int c = door_column; c < door_column + 3; ++c) {
    for (int r = f.wall_rows - 4; r < f.wall_rows; ++r) f.gaps.push_back(MakeExternalCode(c, r));
  }
  return f;
}

bool OnWall(const SimField& field, size_t marker) {
  return field.planes[static_cast<size_t>(field.plane_of_marker[marker])].name != "floor";
}

// A random marker of `kind` on a wall, none of `taken`.
size_t PickMarker(const SimField& field, MarkerKind kind, const std::vector<size_t>& taken,
                  Random& random) {
  std::vector<size_t> candidates;
  for (size_t i = 0; i < field.truth.markers.size(); ++i) {
    if (field.truth.markers[i].kind == kind && OnWall(field, i) &&
        std::find(taken.begin(), taken.end(), i) == taken.end()) {
      candidates.push_back(i);
    }
  }
  return candidates[random.Below(candidates.size())];
}

// Takes marker `index` off the printed field (truth and surveyed), keeping
// the planes' cell indices right.
void RemovePrinted(SimField* field, size_t index) {
  const int removed = static_cast<int>(index);
  for (FieldPlane& plane : field->planes) {
    for (int& m : plane.cell_marker) {
      if (m == removed) {
        m = -1;
      } else if (m > removed) {
        --m;
      }
    }
  }
  field->truth.markers.erase(field->truth.markers.begin() + removed);
  field->surveyed.markers.erase(field->surveyed.markers.begin() + removed);
  field->plane_of_marker.erase(field->plane_of_marker.begin() + removed);
  field->truth.Reindex();
  field->surveyed.Reindex();
}

Rigid3d LookAt(const Eigen::Vector3d& centre, const Eigen::Vector3d& target, double roll_rad) {
  const Eigen::Vector3d z = (centre - target).normalized();  // the camera looks along -z
  Eigen::Vector3d x = (-z).cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r.col(0) = x;
  r.col(1) = y;
  r.col(2) = z;
  Rigid3d world_from_cam;
  world_from_cam.rotation = r * Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ());
  world_from_cam.translation = centre;
  return world_from_cam;
}

// Inside the room: in front of every wall and above the floor by `margin`,
// below the walls' top.
bool InsideRoom(const SimField& field, const Eigen::Vector3d& c, double margin) {
  for (const FieldPlane& p : field.planes) {
    if (p.n.dot(c - p.origin) < margin) return false;
  }
  const FieldOptions& o = field.options;
  return c.z() >= margin &&
         c.z() <= o.grid_bottom_mm + o.wall_rows * o.pitch_mm + o.wall_above_grid_mm;
}

SimCamera MakeCamera(const HardViewsOptions& o, double hfov_deg, Random& random) {
  SimCamera cam;
  cam.geometry = o.geometry;
  CameraInterior& in = cam.interior;
  const double half_width_mm = 0.5 * o.geometry.width * o.geometry.pixel_size_mm;
  in[kF] = half_width_mm / std::tan(0.5 * hfov_deg * kDegToRad);
  in[kX0] = random.Normal(8.0) * o.geometry.pixel_size_mm;
  in[kY0] = random.Normal(8.0) * o.geometry.pixel_size_mm;
  // Barrel distortion growing with the field of view: about 3 % at the
  // corner for 60°, 10 % for 100° (on the 1080p sensor of 2.4 mm half width).
  const double wide = (hfov_deg - 60.0) / 40.0;
  const double scale = 2.4 / half_width_mm;
  in[kK1] = -(4e-3 + 6e-3 * wide) * (1.0 + random.Normal(0.1)) * scale * scale;
  in[kK2] = (1.5e-4 + 1.5e-4 * wide) * std::pow(scale, 4);
  in[kP1] = random.Normal(4e-5);
  in[kP2] = random.Normal(4e-5);
  in[kB1] = random.Normal(1e-4);
  in[kB2] = random.Normal(1e-4);
  return cam;
}

// A point of the plane's grid area: anywhere, or (fold) near one of its
// edges, where it meets another plane.
Eigen::Vector3d PlanePoint(const FieldPlane& p, bool near_edge, Random& random) {
  double a = random.Uniform(0.0, p.width_mm), b = random.Uniform(0.0, p.height_mm);
  if (near_edge) {
    const double d = random.Uniform(0.0, 0.6 * 250.0);
    switch (random.Below(p.name == "floor" ? 1 : 3)) {
      case 0:  // the wall's foot, or the floor's edge at the wall
        b = p.name == "floor" ? d : p.height_mm - d;
        break;
      case 1:
        a = d;
        break;
      default:
        a = p.width_mm - d;
        break;
    }
  }
  return p.origin + a * p.u + b * p.v;
}

// Smallest image length of the segment `half` either side of `centre` along
// each of `directions`; 0 when an end does not project.
double SmallestImageLength(const HardView& view, const Eigen::Vector3d& centre,
                           const std::vector<Eigen::Vector3d>& directions, double half) {
  double smallest = INFINITY;
  for (const Eigen::Vector3d& d : directions) {
    Eigen::Vector2d a, b;
    if (!ProjectToPixel(view.camera.interior, view.camera.geometry, view.world_from_cam,
                        Eigen::Vector3d(centre + half * d), &a) ||
        !ProjectToPixel(view.camera.interior, view.camera.geometry, view.world_from_cam,
                        Eigen::Vector3d(centre - half * d), &b)) {
      return 0.0;
    }
    smallest = std::min(smallest, (a - b).norm());
  }
  return smallest;
}

int ReadableCodedMarkers(const SimField& field, const HardView& view,
                         const std::vector<uint16_t>& except, double max_incidence_deg) {
  VisibilityOptions full;
  full.max_incidence_deg = max_incidence_deg;
  int n = 0;
  for (const TrueImagePoint& p :
       VisibleImagePoints(field, view.camera, view.world_from_cam, full)) {
    if (p.kind != MarkerKind::kCoded ||
        std::find(except.begin(), except.end(), p.code) != except.end()) {
      continue;
    }
    n += MarkerReadable(view, field.truth.markers[static_cast<size_t>(p.marker)],
                        field.options.coded_radius_mm, field.options.common_side_mm);
  }
  return n;
}

}  // namespace

bool MarkerReadable(const HardView& view, const FieldMarker& marker, double coded_radius_mm,
                    double common_side_mm) {
  const Eigen::Vector3d& u = *marker.u_axis;
  const Eigen::Vector3d v = u.cross(*marker.normal);
  if (marker.kind == MarkerKind::kCoded) {
    std::vector<Eigen::Vector3d> directions;
    for (int k = 0; k < 8; ++k) {
      const double t = std::numbers::pi * k / 8;
      directions.push_back(std::cos(t) * u + std::sin(t) * v);
    }
    return SmallestImageLength(view, *marker.position, directions, 0.09 * coded_radius_mm) >= 5.0;
  }
  return SmallestImageLength(view, *marker.position, {u, v}, 0.025 * common_side_mm) >= 2.5;
}

Status HardViewsOptions::Validate() const {
  auto fail = [](const std::string& what) { return MakeError("hard views: " + what); };
  if (num_views < 1) return fail("num_views must be >= 1");
  if (geometry.width < 64 || geometry.height < 64 || !(geometry.pixel_size_mm > 0.0)) {
    return fail("the image must be at least 64 x 64 px with a pixel size > 0");
  }
  if (!(min_hfov_deg > 1.0 && min_hfov_deg <= max_hfov_deg && max_hfov_deg < 150.0)) {
    return fail("need 1 < min_hfov_deg <= max_hfov_deg < 150");
  }
  if (!(max_incidence_deg >= 0.0 && max_incidence_deg < 85.0)) {
    return fail("max_incidence_deg must be in [0, 85)");
  }
  if (!(min_distance_mm > 0.0 && min_distance_mm <= max_distance_mm)) {
    return fail("need 0 < min_distance_mm <= max_distance_mm");
  }
  if (jpeg_quality < 0 || jpeg_quality > 100) return fail("jpeg_quality must be in 0..100");
  return OkStatus();
}

std::string_view HardViewKindName(HardViewKind kind) {
  switch (kind) {
    case HardViewKind::kAnywhere:
      return "anywhere";
    case HardViewKind::kFold:
      return "fold";
    case HardViewKind::kClose:
      return "close";
    case HardViewKind::kGrossError:
      return "gross error";
  }
  return "?";
}

Expected<HardViewsScene> MakeHardViews(const HardViewsOptions& options, uint64_t seed) {
  if (const Status s = options.Validate(); !s.ok()) return s.failure();
  HardViewsScene scene;
  scene.options = options;
  Random random(MixSeed(seed, 20));
  const FieldOptions field_options = RoomField(options, random);
  auto field = MakeField(field_options, MixSeed(seed, 21));
  if (!field.ok()) return field.failure();
  scene.field = std::move(field).value();
  SimField& sim = scene.field;

  // Gross errors. The swapped pair: a coded marker and the nearest other
  // one on its plane.
  std::vector<size_t> taken;
  const size_t a = PickMarker(sim, MarkerKind::kCoded, taken, random);
  size_t b = a;
  double nearest = INFINITY;
  for (size_t i = 0; i < sim.truth.markers.size(); ++i) {
    const FieldMarker& m = sim.truth.markers[i];
    if (i == a || m.kind != MarkerKind::kCoded || sim.plane_of_marker[i] != sim.plane_of_marker[a])
      continue;
    const double d = (*m.position - *sim.truth.markers[a].position).norm();
    if (d < nearest) nearest = d, b = i;
  }
  if (b == a) return MakeError("hard views: no second coded marker on the swapped one's plane");
  taken = {a, b};
  const size_t misprinted = PickMarker(sim, MarkerKind::kCoded, taken, random);
  taken.push_back(misprinted);
  const size_t printed_as = PickMarker(sim, MarkerKind::kCoded, taken, random);
  taken.push_back(printed_as);
  const size_t missing = PickMarker(sim, MarkerKind::kCommon, taken, random);
  taken.push_back(missing);
  const size_t unlisted = PickMarker(sim, MarkerKind::kCommon, taken, random);

  HardViewsErrors& e = scene.errors;
  e.swapped_a = sim.truth.markers[a].code;
  e.swapped_b = sim.truth.markers[b].code;
  e.misprinted = sim.truth.markers[misprinted].code;
  e.misprinted_as = sim.truth.markers[printed_as].internal;
  e.missing = sim.truth.markers[missing].code;
  e.unlisted = sim.truth.markers[unlisted].code;

  scene.field_file = sim.surveyed;
  std::swap(scene.field_file.markers[a].internal, scene.field_file.markers[b].internal);
  scene.field_file.markers.erase(scene.field_file.markers.begin() +
                                 static_cast<std::ptrdiff_t>(unlisted));
  scene.field_file.Reindex();
  sim.truth.markers[misprinted].internal = e.misprinted_as;  // two printed with one code
  RemovePrinted(&sim, missing);

  // Views: a quarter at folds, a sixth from close by, two at each gross
  // error, the rest anywhere.
  const std::vector<uint16_t> error_codes = {e.swapped_a, e.swapped_b, e.misprinted, e.missing,
                                             e.unlisted};
  const int n = options.num_views;
  const int folds = n / 4, close = n / 6, gross = std::min<int>(n - folds - close, 10);
  for (int v = 0; v < n; ++v) {
    HardView view;
    view.kind = v < gross                   ? HardViewKind::kGrossError
                : v < gross + folds         ? HardViewKind::kFold
                : v < gross + folds + close ? HardViewKind::kClose
                                            : HardViewKind::kAnywhere;
    view.hfov_deg = random.Uniform(options.min_hfov_deg, options.max_hfov_deg);
    view.camera = MakeCamera(options, view.hfov_deg, random);
    const double max_distance =
        view.kind == HardViewKind::kClose
            ? std::min(options.max_distance_mm, options.min_distance_mm + 700.0)
            : options.max_distance_mm;
    // Draw until the camera is inside the room (a few tries at most).
    bool placed = false;
    for (int attempt = 0; attempt < 500 && !placed; ++attempt) {
      const FieldPlane* plane = nullptr;
      if (view.kind == HardViewKind::kGrossError) {
        const uint16_t code = error_codes[static_cast<size_t>(v) % error_codes.size()];
        const FieldMarker* m = scene.field_file.FindByCode(code);
        if (m == nullptr) m = sim.truth.FindByCode(code);
        const FieldPlane* found = nullptr;
        for (const FieldPlane& p : sim.planes) {
          if (std::abs(p.n.dot(*m->position - p.origin)) < 10.0) found = &p;
        }
        if (found == nullptr) return MakeError("hard views: a gross error lies on no plane");
        plane = found;
        // Not quite centred on it: the error may be anywhere in the image.
        view.target = *m->position + random.Uniform(-300.0, 300.0) * plane->u +
                      random.Uniform(-300.0, 300.0) * plane->v;
      } else {
        plane = &sim.planes[random.Below(sim.planes.size())];
        view.target = PlanePoint(*plane, view.kind == HardViewKind::kFold, random);
      }
      view.target_plane = plane->name;
      view.incidence_deg = random.Uniform(0.0, options.max_incidence_deg);
      view.distance_mm = random.Uniform(options.min_distance_mm, max_distance);
      const double azimuth = random.Uniform(0.0, 2.0 * std::numbers::pi);
      const double t = view.incidence_deg * kDegToRad;
      const Eigen::Vector3d direction =
          std::cos(t) * plane->n +
          std::sin(t) * (std::cos(azimuth) * plane->u + std::sin(azimuth) * plane->v);
      const Eigen::Vector3d centre = view.target + view.distance_mm * direction;
      if (!InsideRoom(sim, centre, 150.0)) continue;
      view.roll_deg = random.Uniform(0.0, 360.0);
      view.world_from_cam = LookAt(centre, view.target, view.roll_deg * kDegToRad);
      placed = ReadableCodedMarkers(sim, view, error_codes, options.max_incidence_deg) > 0;
    }
    if (!placed)
      return MakeError(
          fmt::format("hard views: view {} finds no place in the room with a readable code", v));
    view.render.illumination_gradient = random.Uniform(0.1, 0.4);
    view.render.vignetting = random.Uniform(0.15, 0.4);
    view.render.blur_sigma_px = random.Uniform(0.5, 0.9);
    view.render.noise_sigma = random.Uniform(1.5, 3.0);
    view.render_seed = MixSeed(seed, 100 + static_cast<uint64_t>(v));
    scene.views.push_back(std::move(view));
  }
  return scene;
}

Expected<cv::Mat> RenderHardView(const HardViewsScene& scene, size_t view) {
  if (view >= scene.views.size()) return MakeError(fmt::format("hard views: no view {}", view));
  const HardView& v = scene.views[view];
  auto image = RenderImage(scene.field, v.camera, v.world_from_cam, v.render, v.render_seed);
  if (!image.ok() || scene.options.jpeg_quality == 0) return image;
  const auto jpeg = EncodeImage(*image, ImageFormat::kJpeg, scene.options.jpeg_quality);
  if (!jpeg.ok()) return jpeg.failure();
  cv::Mat decoded = cv::imdecode(*jpeg, cv::IMREAD_GRAYSCALE);
  if (decoded.empty()) return MakeError("hard views: the JPEG round trip failed");
  return decoded;
}

}  // namespace rigcal
