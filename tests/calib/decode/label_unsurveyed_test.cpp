// SPDX-License-Identifier: Apache-2.0
// The labeller against an unsurveyed field (calib/decode/label_unsurveyed.cpp)
// on the simulator's hard views (calib/sim/hard_views.h): a room of three
// walls and a floor, with its gross errors (a swapped pair of coded markers,
// a misprinted one, a missing and an unlisted marker). The field file given
// to the labeller has plane rows only: each marker's nominal (u, v) on its
// wall or floor, its surveyed position moved within the plane by up to
// 3 mm, so nominal is not truth. The same measured markers of each image are
// labelled against that file and against the surveyed one.
//
// Eligible and right as in hard_views_test.cpp: fully visible, readable
// markers other than the gross errors'; a label is right when the printed
// marker at the detection (within 1.5 px) has that external code.
//
// RIGCAL_UNSURVEYED_MISSES=1 lists every eligible marker left unlabelled,
// with its reason; RIGCAL_UNSURVEYED_ONLY=SEED:VIEW labels that one view and
// lists its detections both ways (for debugging; the figures' assertions
// then fail).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "calib/decode/detect.h"
#include "calib/decode/label.h"
#include "calib/decode/markers.h"
#include "calib/decode/regions.h"
#include "calib/sim/hard_views.h"
#include "calib/sim/scene.h"

namespace rigcal {
namespace {

constexpr double kNominalOffMm = 3.0;

// The plane of field point `x`: the nearest in distance along its normal.
size_t PlaneOf(const SimField& sim, const Eigen::Vector3d& x) {
  size_t best = 0;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t p = 0; p < sim.planes.size(); ++p) {
    const double d = std::abs((x - sim.planes[p].origin).dot(sim.planes[p].n));
    if (d < best_d) best_d = d, best = p;
  }
  return best;
}

// `file` (surveyed) as plane rows: per marker its plane and the (u, v) of its
// surveyed position there, each moved by up to kNominalOffMm.
Field Unsurveyed(const SimField& sim, const Field& file, uint64_t seed) {
  std::mt19937_64 random(seed);
  std::uniform_real_distribution<double> off(-kNominalOffMm, kNominalOffMm);
  Field out;
  out.pitch_mm = file.pitch_mm;
  out.coded_radius_mm = file.coded_radius_mm;
  out.common_side_mm = file.common_side_mm;
  for (const FieldPlane& p : sim.planes) out.planes.push_back(p.name);
  for (const FieldMarker& m : file.markers) {
    FieldMarker row;
    row.code = m.code;
    row.kind = m.kind;
    row.internal = m.internal;
    const size_t plane = PlaneOf(sim, *m.position);
    const Eigen::Vector2d uv = sim.planes[plane].PlaneCoordinates(*m.position);
    row.on_plane = PlanePosition{plane, uv + Eigen::Vector2d(off(random), off(random)),
                                 kNominalOffMm, kNominalOffMm};
    out.markers.push_back(row);
  }
  out.Reindex();
  return out;
}

struct Figures {
  int eligible = 0, right = 0, labelled = 0, wrong = 0;
  // Eligible markers whose plane shows a readable coded marker of its own
  // in the image (other than the gross errors'): all an unsurveyed field's
  // labels can rest on. Without one, only a surveyed field's resection
  // across a fold labels a plane.
  int eligible_on_coded_plane = 0, right_on_coded_plane = 0;
  int swapped_seen = 0, swapped_rejected = 0, swapped_wrong = 0, misprinted_wrong = 0;
  std::vector<std::string> swapped_why;  // the reasons given for the swapped pair
  uint16_t free_code = 0;                // a coded marker made free in the field file, or 0
  int free_seen = 0, free_labelled = 0;
  double recall() const { return eligible ? static_cast<double>(right) / eligible : 0.0; }
  double recall_on_coded_plane() const {
    return eligible_on_coded_plane
               ? static_cast<double>(right_on_coded_plane) / eligible_on_coded_plane
               : 0.0;
  }
};

std::string Describe(const Figures& f) {
  return std::to_string(f.eligible) + " eligible, labelled right " +
         std::to_string(100.0 * f.recall()) + " % (of the " +
         std::to_string(f.eligible_on_coded_plane) + " on a plane with a coded marker in view " +
         std::to_string(100.0 * f.recall_on_coded_plane()) + " %), labels " +
         std::to_string(f.labelled) + ", wrong " + std::to_string(f.wrong) +
         "; swapped pair seen " + std::to_string(f.swapped_seen) + " times, rejected " +
         std::to_string(f.swapped_rejected) + ", wrong " + std::to_string(f.swapped_wrong) +
         "; misprinted wrong " + std::to_string(f.misprinted_wrong);
}

const MarkerDetection* Near(const std::vector<MarkerDetection>& list, const Eigen::Vector2d& p) {
  const MarkerDetection* best = nullptr;
  for (const MarkerDetection& m : list) {
    if ((m.pixel - p).norm() < 1.5 &&
        (best == nullptr || (m.pixel - p).norm() < (best->pixel - p).norm())) {
      best = &m;
    }
  }
  return best;
}

// Tallies `d`, the labelling of view `index`, into `f`.
void Tally(const HardViewsScene& scene, size_t index, const ImageDetections& d,
           const std::string& what, Figures* f) {
  const HardView& view = scene.views[index];
  VisibilityOptions any;
  any.margin_px = 0.0;
  any.min_radius_px = 0.0;
  any.max_incidence_deg = 89.0;
  const CameraPoints printed =
      VisibleImagePoints(scene.field, view.camera, view.world_from_cam, any);
  VisibilityOptions full;
  full.max_incidence_deg = 70.0;
  const CameraPoints visible =
      VisibleImagePoints(scene.field, view.camera, view.world_from_cam, full);
  const HardViewsErrors& e = scene.errors;
  for (const MarkerDetection& m : d.markers) {
    ++f->labelled;
    const TrueImagePoint* at = nullptr;
    for (const TrueImagePoint& p : printed) {
      if ((p.pixel - m.pixel).norm() < 1.5) at = &p;
    }
    if (at == nullptr || at->code != *m.code) {
      ++f->wrong;
      std::cout << "  " << what << ", view " << index << ": wrong label "
                << FormatExternalCode(*m.code) << " at (" << m.pixel.x() << ", " << m.pixel.y()
                << ")" << (at ? " on the printed " + FormatExternalCode(at->code) : std::string())
                << "\n";
      if (at != nullptr && (at->code == e.swapped_a || at->code == e.swapped_b)) {
        ++f->swapped_wrong;
      }
      if (at != nullptr && at->code == e.misprinted) ++f->misprinted_wrong;
    }
  }
  auto plane_of = [&](const TrueImagePoint& p) {
    return scene.field.plane_of_marker[static_cast<size_t>(p.marker)];
  };
  auto readable = [&](const TrueImagePoint& p) {
    return MarkerReadable(view, scene.field.truth.markers[static_cast<size_t>(p.marker)],
                          scene.options.coded_radius_mm, scene.options.common_side_mm);
  };
  auto gross = [&](uint16_t code) {
    return code == e.swapped_a || code == e.swapped_b || code == e.misprinted || code == e.unlisted;
  };
  std::vector<bool> coded_in_view(scene.field.planes.size(), false);
  for (const TrueImagePoint& p : visible) {
    if (p.kind == MarkerKind::kCoded && !gross(p.code) && readable(p)) {
      coded_in_view[static_cast<size_t>(plane_of(p))] = true;
    }
  }
  for (const TrueImagePoint& p : visible) {
    const FieldMarker& m = scene.field.truth.markers[static_cast<size_t>(p.marker)];
    if (!readable(p)) continue;
    if (p.code == e.swapped_a || p.code == e.swapped_b) {
      ++f->swapped_seen;
      const MarkerDetection* r = Near(d.rejected, p.pixel);
      if (r != nullptr && !r->why.empty()) {
        ++f->swapped_rejected;
        f->swapped_why.push_back(FormatExternalCode(p.code) + " in view " + std::to_string(index) +
                                 ": " + r->why);
      }
      continue;
    }
    if (p.code == e.misprinted || p.code == e.unlisted) continue;
    if (f->free_code != 0 && p.code == f->free_code) {
      ++f->free_seen;
      const MarkerDetection* labelled = Near(d.markers, p.pixel);
      f->free_labelled += labelled != nullptr && *labelled->code == p.code;
    }
    ++f->eligible;
    const MarkerDetection* labelled = Near(d.markers, p.pixel);
    const bool right = labelled != nullptr && *labelled->code == p.code;
    f->right += right;
    if (coded_in_view[static_cast<size_t>(plane_of(p))]) {
      ++f->eligible_on_coded_plane;
      f->right_on_coded_plane += right;
    }
    if (labelled == nullptr && std::getenv("RIGCAL_UNSURVEYED_MISSES") != nullptr) {
      const MarkerDetection* seen = Near(d.unlabelled, p.pixel);
      if (seen == nullptr) seen = Near(d.rejected, p.pixel);
      std::cout << "  " << what << ", view " << index << " (" << HardViewKindName(view.kind) << ", "
                << view.target_plane << "): missed "
                << (m.kind == MarkerKind::kCoded ? "coded " : "common ")
                << FormatExternalCode(p.code) << " on "
                << scene.field
                       .planes[static_cast<size_t>(
                           scene.field.plane_of_marker[static_cast<size_t>(p.marker)])]
                       .name
                << ": "
                << (seen == nullptr     ? "not found"
                    : seen->why.empty() ? "unlabelled"
                                        : seen->why)
                << "\n";
    }
  }
}

// The measured markers of a rendered view (DetectMarkers' stages 1-2).
std::vector<decode::MeasuredMarker> Measure(const cv::Mat& gray, const DecodeOptions& options) {
  std::vector<decode::MeasuredMarker> found;
  const int downscale = gray.cols >= 1280 && gray.rows >= 720 ? 2 : 1;
  for (const decode::RegionCandidate& c : decode::FindMarkerRegions(gray, options, downscale)) {
    auto m = c.kind == MarkerKind::kCoded ? decode::MeasureCodedMarker(gray, c.ellipse, options)
                                          : decode::MeasureCommonMarker(gray, c.corners, options);
    if (m) found.push_back(std::move(*m));
  }
  return found;
}

struct Both {
  Figures surveyed, unsurveyed;
};

// Views `views` of seed `seed`, each labelled against both files.
// With `free_code`, that coded marker is a free one in the plane rows.
Both LabelViews(uint64_t seed, const std::vector<size_t>& views, uint16_t free_code = 0) {
  Both both;
  both.unsurveyed.free_code = free_code;
  const auto scene = MakeHardViews({}, seed);
  EXPECT_TRUE(scene.ok()) << scene.error();
  if (!scene.ok()) return both;
  Field plane_rows = Unsurveyed(scene->field, scene->field_file, seed);
  if (free_code != 0) {
    for (FieldMarker& m : plane_rows.markers) {
      if (m.code == free_code) m.on_plane.reset();
    }
    plane_rows.Reindex();
  }
  // As rigcal decode reads it: through field.csv's text.
  const auto parsed = ParseField(FormatField(plane_rows), "plane_rows.csv");
  EXPECT_TRUE(parsed.ok()) << parsed.error();
  if (!parsed.ok()) return both;
  plane_rows = *parsed;
  EXPECT_FALSE(plane_rows.surveyed());
  const DecodeOptions options;
  const char* only = std::getenv("RIGCAL_UNSURVEYED_ONLY");  // "seed:view", for debugging
  for (const size_t v : views) {
    if (only != nullptr && std::string(only) != std::to_string(seed) + ":" + std::to_string(v))
      continue;
    const auto image = RenderHardView(*scene, v);
    EXPECT_TRUE(image.ok()) << image.error();
    if (!image.ok()) continue;
    const auto found = Measure(*image, options);
    const ImageDetections surveyed =
        decode::LabelMarkers(found, scene->field_file, options, image->size());
    const ImageDetections unsurveyed =
        decode::LabelMarkers(found, plane_rows, options, image->size());
    if (only != nullptr) {
      for (const auto* d : {&surveyed, &unsurveyed}) {
        std::cout << (d == &surveyed ? "surveyed:\n" : "unsurveyed:\n");
        for (const auto& [what, list] : {std::pair{"labelled", &d->markers},
                                         {"unlabelled", &d->unlabelled},
                                         {"rejected", &d->rejected}}) {
          for (const MarkerDetection& m : *list) {
            std::cout << "  " << what << (m.kind == MarkerKind::kCoded ? " coded #" : " common #")
                      << m.internal << " at (" << m.pixel.x() << ", " << m.pixel.y() << ") "
                      << (m.code ? FormatExternalCode(*m.code) : "-") << " " << m.why << "\n";
          }
        }
      }
    }
    const std::string of_seed = ", seed " + std::to_string(seed);
    Tally(*scene, v, surveyed, "surveyed" + of_seed, &both.surveyed);
    Tally(*scene, v, unsurveyed, "unsurveyed" + of_seed, &both.unsurveyed);
  }
  return both;
}

std::vector<size_t> Stride(size_t first, size_t stride, size_t n) {
  std::vector<size_t> views;
  for (size_t v = first; v < n; v += stride) views.push_back(v);
  return views;
}

// Seeds 1 and 2, every fourth view (20 views). RIGCAL_UNSURVEYED_SEEDS=FIRST-LAST
// labels every view of those seeds instead. Seeds 3-9 (280 views): 94.0 %
// against 98.8 %, 99.8 % against 99.7 % on planes with a coded marker in
// view, and 25 wrong labels in 5 views, every one from a swapped or
// misprinted coded marker that is the only coded marker of its plane in
// the view (docs/unsurveyed-fields.md, what decoding cannot do).
TEST(LabelUnsurveyed, RecallCloseToTheSurveyedPathAndNoWrongLabel) {
  std::vector<uint64_t> seeds = {1u, 2u};
  size_t stride = 4;
  if (const char* range = std::getenv("RIGCAL_UNSURVEYED_SEEDS")) {
    unsigned first = 0, last = 0;
    if (std::sscanf(range, "%u-%u", &first, &last) == 2 && first <= last) {
      seeds.clear();
      for (unsigned s = first; s <= last; ++s) seeds.push_back(s);
      stride = 1;
    }
  }
  Figures surveyed, unsurveyed;
  for (const uint64_t seed : seeds) {
    const Both b = LabelViews(seed, Stride(stride == 1 ? 0 : seed, stride, 40));
    for (auto [to, from] : {std::pair{&surveyed, &b.surveyed}, {&unsurveyed, &b.unsurveyed}}) {
      to->eligible += from->eligible, to->right += from->right;
      to->eligible_on_coded_plane += from->eligible_on_coded_plane;
      to->right_on_coded_plane += from->right_on_coded_plane;
      to->labelled += from->labelled, to->wrong += from->wrong;
      to->swapped_seen += from->swapped_seen, to->swapped_rejected += from->swapped_rejected;
      to->swapped_wrong += from->swapped_wrong, to->misprinted_wrong += from->misprinted_wrong;
    }
  }
  std::cout << "surveyed field:   " << Describe(surveyed) << "\n";
  std::cout << "unsurveyed field: " << Describe(unsurveyed) << "\n";
  EXPECT_GT(unsurveyed.eligible, 100);
  EXPECT_EQ(unsurveyed.wrong, 0);
  EXPECT_EQ(unsurveyed.swapped_wrong, 0);
  EXPECT_EQ(unsurveyed.misprinted_wrong, 0);
  // Where the plane shows a coded marker, as many as the surveyed path
  // labels (100 % of 275 measured, both); a plane without one is labelled
  // only by a surveyed field's resection across the fold (94.2 % against
  // 99.7 % of all 312 measured).
  EXPECT_GE(unsurveyed.recall_on_coded_plane(), surveyed.recall_on_coded_plane() - 0.01);
  EXPECT_GE(unsurveyed.recall(), 0.9);
}

// The coded markers swapped on the wall (the field file has each one's
// internal code at the other's position) are never labelled, and every
// sighting of them is rejected with its reason, as on the surveyed path.
TEST(LabelUnsurveyed, SwappedCodedMarkersAreRejectedWithAReason) {
  const auto scene = MakeHardViews({}, 1);
  ASSERT_TRUE(scene.ok()) << scene.error();
  std::vector<size_t> views;
  for (size_t v = 0; v < scene->views.size(); ++v) {
    if (scene->views[v].kind == HardViewKind::kGrossError) views.push_back(v);
  }
  const Both b = LabelViews(1, views);
  for (const std::string& why : b.unsurveyed.swapped_why) std::cout << "  " << why << "\n";
  EXPECT_GE(b.unsurveyed.swapped_seen, 2);
  EXPECT_EQ(b.unsurveyed.swapped_rejected, b.unsurveyed.swapped_seen);
  EXPECT_EQ(b.unsurveyed.swapped_wrong, 0);
  EXPECT_EQ(b.unsurveyed.wrong, 0);
}

// A coded marker made free (a row with neither a position nor a plane) is
// labelled by its code wherever it is seen, and the rest stays right.
TEST(LabelUnsurveyed, FreeCodedMarkerIsLabelledByItsCode) {
  const auto scene = MakeHardViews({}, 1);
  ASSERT_TRUE(scene.ok()) << scene.error();
  const HardViewsErrors& e = scene->errors;
  // The coded marker readable in the most views that show no gross error
  // (with one, the free marker's plane may be left with a swapped marker
  // as its only coded one: docs/unsurveyed-fields.md, what decoding cannot
  // do).
  std::map<uint16_t, std::vector<size_t>> seen_in;
  for (size_t v = 0; v < scene->views.size(); ++v) {
    const HardView& view = scene->views[v];
    VisibilityOptions any;
    any.margin_px = 0.0;
    any.min_radius_px = 0.0;
    any.max_incidence_deg = 89.0;
    const CameraPoints all =
        VisibleImagePoints(scene->field, view.camera, view.world_from_cam, any);
    if (std::any_of(all.begin(), all.end(), [&](const TrueImagePoint& p) {
          return p.code == e.swapped_a || p.code == e.swapped_b || p.code == e.misprinted;
        })) {
      continue;
    }
    VisibilityOptions full;
    full.max_incidence_deg = 70.0;
    for (const TrueImagePoint& p :
         VisibleImagePoints(scene->field, view.camera, view.world_from_cam, full)) {
      const FieldMarker& m = scene->field.truth.markers[static_cast<size_t>(p.marker)];
      if (p.kind == MarkerKind::kCoded &&
          MarkerReadable(view, m, scene->options.coded_radius_mm, scene->options.common_side_mm)) {
        seen_in[p.code].push_back(v);
      }
    }
  }
  ASSERT_FALSE(seen_in.empty());
  auto most = seen_in.begin();
  for (auto it = seen_in.begin(); it != seen_in.end(); ++it) {
    if (it->second.size() > most->second.size()) most = it;
  }
  std::vector<size_t> views = most->second;
  if (views.size() > 6) views.resize(6);
  const Both b = LabelViews(1, views, most->first);
  std::cout << "free coded marker " << FormatExternalCode(most->first) << ": seen "
            << b.unsurveyed.free_seen << " times, labelled " << b.unsurveyed.free_labelled << "; "
            << Describe(b.unsurveyed) << "\n";
  EXPECT_GE(b.unsurveyed.free_seen, 3);
  EXPECT_EQ(b.unsurveyed.free_labelled, b.unsurveyed.free_seen);
  EXPECT_EQ(b.unsurveyed.wrong, 0);
}

}  // namespace
}  // namespace rigcal
