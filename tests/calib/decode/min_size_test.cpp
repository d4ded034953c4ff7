// SPDX-License-Identifier: Apache-2.0
// The smallest markers the detector reads (issue 11, item 5): a wall of the
// simulator's field rendered (blur 0.7 px, noise 2 DN, illumination gradient,
// vignetting) by a distortion-free camera, head-on and turned 45 degrees,
// at decreasing marker sizes. Per size and kind: the share of fully visible
// markers detected, read (coded: internal code; common: labelled with the
// right external code) and the centre error. Prints the table the README
// gives and checks the limits too_small.h states against it; and that markers
// too small to read are reported as such.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "calib/decode/detect.h"
#include "calib/decode/too_small.h"
#include "calib/model/rig.h"
#include "calib/sim/renderer.h"

namespace rigcal {
namespace {

// One bin of marker sizes: [size_px, the next bin's size_px).
struct Row {
  double size_px = 0.0;
  int visible = 0, detected = 0, read = 0, centre_n = 0;
  // Of the visible markers in images that label too few markers for the
  // too-small search to run (too_small.h): how many, and reported.
  int searched = 0, too_small = 0;
  double centre_sq = 0.0;
  double Detected() const { return visible ? static_cast<double>(detected) / visible : 0.0; }
  double Read() const { return visible ? static_cast<double>(read) / visible : 0.0; }
  double CentreRms() const { return centre_n ? std::sqrt(centre_sq / centre_n) : NAN; }
  double TooSmall() const { return searched ? static_cast<double>(too_small) / searched : NAN; }
};

const std::vector<double> kBins = {6, 8, 10, 12, 14, 16, 20, 24, 28, 32, 40, 48, 56, 64, 80};

struct Table {
  std::vector<Row> coded, common;
  Table() {
    for (double b : kBins) {
      coded.push_back({b});
      common.push_back({b});
    }
  }
  Row* Bin(MarkerKind kind, double size) {
    std::vector<Row>& rows = kind == MarkerKind::kCoded ? coded : common;
    for (size_t k = rows.size(); k-- > 0;) {
      if (size >= rows[k].size_px) return &rows[k];
    }
    return nullptr;
  }
};

const SimField& Wall() {
  static const SimField field = [] {
    FieldOptions options;
    options.walls = {{16, 180.0}};
    options.reference_wall = 0;
    options.wall_rows = 9;
    options.floor_rows = 0;
    options.survey_sigma_mm = 0.0;
    auto f = MakeField(options, 3);
    EXPECT_TRUE(f.ok()) << f.error();
    return f.ok() ? *f : SimField{};
  }();
  return field;
}

// The camera whose coded markers at the middle of the wall are `coded_px`
// across, looking at the wall's centre from 2.6 m, turned `yaw_deg` about
// the vertical.
struct View {
  SimCamera camera;
  Rigid3d world_from_cam;
};

View MakeView(double coded_px, double yaw_deg) {
  const SimField& field = Wall();
  const FieldPlane& wall = field.planes.front();
  const Eigen::Vector3d centre =
      wall.origin + 0.5 * wall.width_mm * wall.u + 0.5 * wall.height_mm * wall.v;
  View view;
  view.camera.geometry = {960, 540, 0.005};
  view.camera.interior = {};
  const double distance = 2600.0;
  view.camera.interior[kF] = coded_px * distance * view.camera.geometry.pixel_size_mm /
                             (2.0 * field.options.coded_radius_mm);
  // Image space: x right (wall +u), y up (wall -v), z towards the viewer (wall n).
  const double a = yaw_deg * M_PI / 180.0;
  const Eigen::Vector3d back = std::cos(a) * wall.n + std::sin(a) * wall.u;
  const Eigen::Vector3d up = -wall.v;
  view.world_from_cam.rotation.col(0) = up.cross(back);
  view.world_from_cam.rotation.col(1) = up;
  view.world_from_cam.rotation.col(2) = back;
  view.world_from_cam.translation = centre + distance * back;
  return view;
}

// The marker's outline in the image: the longest distance across a coded
// marker's disk, the longest side of a common marker's square (px).
double ImageSizePx(const View& view, const FieldMarker& m, const FieldOptions& options) {
  const Eigen::Vector3d u = *m.u_axis, v = u.cross(*m.normal);
  std::vector<Eigen::Vector2d> outline;
  const bool coded = m.kind == MarkerKind::kCoded;
  const int n = coded ? 32 : 4;
  for (int k = 0; k < n; ++k) {
    const double t = 2.0 * M_PI * k / n + (coded ? 0.0 : M_PI / 4.0);
    const double r = coded ? options.coded_radius_mm : options.common_side_mm / std::sqrt(2.0);
    Eigen::Vector2d px;
    if (!ProjectToPixel(view.camera.interior, view.camera.geometry, view.world_from_cam,
                        Eigen::Vector3d(*m.position + r * (std::cos(t) * u + std::sin(t) * v)),
                        &px))
      return 0.0;
    outline.push_back(px);
  }
  double size = 0.0;
  for (int i = 0; i < n; ++i) {
    if (coded) {
      for (int j = i + 1; j < n; ++j) size = std::max(size, (outline[i] - outline[j]).norm());
    } else {
      size = std::max(size, (outline[i] - outline[(i + 1) % n]).norm());
    }
  }
  return size;
}

// Renders, decodes and tallies one view into `table`, each marker in the
// bin of its own image size.
void Tally(double coded_px, double yaw_deg, Table* table) {
  const SimField& field = Wall();
  const View view = MakeView(coded_px, yaw_deg);
  RenderOptions render;
  render.blur_sigma_px = 0.7;
  render.noise_sigma = 2.0;
  const auto image = RenderImage(field, view.camera, view.world_from_cam, render, 7);
  ASSERT_TRUE(image.ok()) << image.error();
  const auto found = DetectMarkers(*image, field.surveyed);
  ASSERT_TRUE(found.ok()) << found.error();
  const int w = view.camera.geometry.width, h = view.camera.geometry.height;
  for (const FieldMarker& m : field.truth.markers) {
    const double size = ImageSizePx(view, m, field.options);
    Row* row = table->Bin(m.kind, size);
    if (!row) continue;
    Eigen::Vector2d truth;
    if (!ProjectToPixel(view.camera.interior, view.camera.geometry, view.world_from_cam,
                        *m.position, &truth))
      continue;
    // Fully visible, with a margin of the marker's own size.
    if (truth.x() < size || truth.y() < size || truth.x() > w - 1 - size ||
        truth.y() > h - 1 - size)
      continue;
    ++row->visible;
    row->searched += static_cast<int>(found->markers.size()) < kTooSmallSearchBelowLabelled;
    const double tolerance = std::max(1.5, 0.25 * size);
    const MarkerDetection* hit = nullptr;
    for (const auto* list : {&found->markers, &found->unlabelled, &found->rejected}) {
      for (const MarkerDetection& d : *list) {
        if (d.kind == m.kind && (d.pixel - truth).norm() < tolerance) hit = &d;
      }
    }
    for (const TooSmallMarker& t : found->too_small) {
      if ((t.pixel - truth).norm() < tolerance) ++row->too_small;
    }
    if (!hit) continue;
    ++row->detected;
    const bool read =
        m.kind == MarkerKind::kCoded ? hit->internal == m.internal : hit->code == m.code;
    row->read += read;
    row->centre_sq += (hit->pixel - truth).squaredNorm();
    ++row->centre_n;
  }
}

// The smallest bin from which on (it and every larger bin with markers in
// it) `ok` holds.
template <typename Ok>
double Limit(const std::vector<Row>& rows, Ok ok) {
  double limit = NAN;
  for (size_t k = rows.size(); k-- > 0;) {
    if (rows[k].visible == 0) continue;
    if (!ok(rows[k])) break;
    limit = rows[k].size_px;
  }
  return limit;
}

void PrintRows(const char* kind, const char* read, const std::vector<Row>& rows) {
  std::printf(
      "  %s: size px  visible  detected  %s  centre RMS  reported too small (where searched)\n",
      kind, read);
  for (const Row& r : rows) {
    if (r.visible == 0) continue;
    std::printf("    %5.0f %7d %8.1f%% %8.1f%% %8.3f px %8.1f%%\n", r.size_px, r.visible,
                100 * r.Detected(), 100 * r.Read(), r.CentreRms(), 100 * r.TooSmall());
  }
}

// Where the limits are for a camera: the farthest distance, head-on, at
// which a lens of horizontal field of view `hfov` on `width` pixels images a
// coded marker (2 R) or a common marker (S) at the size it is read from
// (principal distance W / (2 tan(hfov / 2)) px, marker size f D / Z px).
void PrintFarthest(double coded_px, double common_px) {
  std::printf(
      "  farthest distance head-on at which markers are read, m (coded 2R from %.0f px, common S "
      "from %.0f px):\n"
      "    width  hfov  coded R=50 mm  coded R=60 mm  common S=80 mm\n",
      coded_px, common_px);
  for (const auto& [width, hfov] : std::vector<std::pair<int, double>>{{640, 60},
                                                                       {960, 90},
                                                                       {960, 120},
                                                                       {1280, 60},
                                                                       {1280, 90},
                                                                       {1920, 60},
                                                                       {1920, 90},
                                                                       {1920, 120}}) {
    const double f = width / (2.0 * std::tan(hfov * M_PI / 360.0));
    std::printf("    %5d  %3.0f  %13.2f  %13.2f  %14.2f\n", width, hfov, f * 100.0 / coded_px / 1e3,
                f * 120.0 / coded_px / 1e3, f * 80.0 / common_px / 1e3);
  }
}

#if defined(__SANITIZE_ADDRESS__)
const std::vector<double> kCodedSizes = {36, 28, 20, 12};
#else
const std::vector<double> kCodedSizes = {72, 56, 44, 36, 32, 28, 24, 20, 16, 12, 10, 8};
#endif

TEST(MarkerSize, SmallestMarkersDetectedReadAndMeasured) {
  for (const double yaw : {0.0, 45.0}) {
    Table table;
    for (const double size : kCodedSizes) Tally(size, yaw, &table);
    std::printf(
        "turned %.0f deg from head-on (size: coded disk diameter, common square side, "
        "the longer way, px):\n",
        yaw);
    PrintRows("coded", "code read", table.coded);
    PrintRows("common", " labelled", table.common);
    const auto detected = [](const Row& r) { return r.Detected() >= 0.9; };
    const auto read = [](const Row& r) { return r.Read() >= 0.9; };
    const auto centre = [](const Row& r) { return r.Detected() >= 0.9 && r.CentreRms() <= 0.05; };
    std::printf(
        "  minimum size (90 %% of markers from there on), px:\n"
        "    coded  detected %.0f, code read %.0f, centre to 0.05 px %.0f\n"
        "    common detected %.0f, labelled %.0f, centre to 0.05 px %.0f\n",
        Limit(table.coded, detected), Limit(table.coded, read), Limit(table.coded, centre),
        Limit(table.common, detected), Limit(table.common, read), Limit(table.common, centre));
    if (yaw != 0.0) continue;
    PrintFarthest(Limit(table.coded, read), Limit(table.common, read));
    // too_small.h's limits hold head-on: codes are read and common markers
    // detected from its sizes on...
    const double coded_read = Limit(table.coded, read);
    const double common_detected = Limit(table.common, detected);
    ASSERT_TRUE(std::isfinite(coded_read));
    ASSERT_TRUE(std::isfinite(common_detected));
    EXPECT_LE(coded_read, kReadableCodedPx);
    EXPECT_LE(common_detected, kReadableCommonPx);
    // ... and markers below them that are seen but not read are reported
    // too small.
    for (const auto* rows : {&table.coded, &table.common}) {
      const double readable = rows == &table.coded ? kReadableCodedPx : kReadableCommonPx;
      for (const Row& r : *rows) {
        if (r.visible == 0) continue;
        if (r.searched > 0 && r.size_px >= kSeenMarkerPx + 2 && r.size_px + 4 < readable &&
            r.Read() < 0.1) {
          EXPECT_GE(r.TooSmall(), 0.8) << r.size_px << " px";
        }
        if (r.size_px >= readable) {
          EXPECT_EQ(r.too_small, 0) << r.size_px << " px";
        }
      }
    }
  }
}

// A 960x540 camera whose markers are 16 px across: seen, too small, said so,
// and kept through the JSON.
TEST(MarkerSize, TooSmallMarkersAreReportedAndWritten) {
  const View view = MakeView(16.0, 0.0);
  RenderOptions render;
  render.blur_sigma_px = 0.7;
  const auto image = RenderImage(Wall(), view.camera, view.world_from_cam, render, 9);
  ASSERT_TRUE(image.ok()) << image.error();
  auto found = DetectMarkers(*image, Wall().surveyed);
  ASSERT_TRUE(found.ok()) << found.error();
  EXPECT_LT(found->markers.size(), 6u);
  ASSERT_GT(found->too_small.size(), 50u);
  for (const TooSmallMarker& m : found->too_small) {
    EXPECT_GE(m.size_px, kSeenMarkerPx);
    EXPECT_LT(m.size_px, m.kind == MarkerKind::kCoded ? kReadableCodedPx : kReadableCommonPx);
  }
  const std::string warning = TooSmallWarning(*found);
  std::printf("%s\n", warning.c_str());
  EXPECT_NE(warning.find("seen but too small to read"), std::string::npos);
  found->image = "cam0.png";
  const auto back = ParseDetections(FormatDetections({{*found}}), "detections");
  ASSERT_TRUE(back.ok()) << back.error();
  ASSERT_EQ(back->images[0].too_small.size(), found->too_small.size());
  for (size_t k = 0; k < found->too_small.size(); ++k) {
    EXPECT_EQ(back->images[0].too_small[k].kind, found->too_small[k].kind);
    EXPECT_NEAR(back->images[0].too_small[k].size_px, found->too_small[k].size_px, 0.05);
    EXPECT_NEAR((back->images[0].too_small[k].pixel - found->too_small[k].pixel).norm(), 0.0, 1e-3);
  }
}

}  // namespace
}  // namespace rigcal
