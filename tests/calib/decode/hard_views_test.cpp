// SPDX-License-Identifier: Apache-2.0
// The decoder on the simulator's hard views (calib/sim/hard_views.h): single
// images from anywhere in a room of three walls and a floor, 0-70° incidence,
// any roll, 0.8-4 m, 60-100° lenses, JPEG at quality 85, a wall off the
// lattice, gaps, a door, and four gross errors between the wall and the
// field file. Several seeds. Printed: labelling and centre figures per 10°
// band of incidence at the marker.
//
// Eligible: fully visible markers (4 px inside the image) at incidence
// <= 70° whose code dots are >= 5 px across (coded) or whose cross bars are
// >= 2.5 px wide (common), other than the gross errors' own markers. A label
// is right when the printed marker at the detection (within 1.5 px) has
// that external code.
//
// RIGCAL_HARD_VIEWS_DUMP=DIR writes each view with its detections drawn.
// RIGCAL_HARD_VIEWS_ONLY=SEED:VIEW decodes that one view and lists every
// detection with its label, the printed code there and any reason, and
// every eligible marker it missed (for debugging; the figures' assertions
// then fail).

#include <gtest/gtest.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "calib/decode/detect.h"
#include "calib/model/rig.h"
#include "calib/sim/hard_views.h"
#include "calib/sim/scene.h"

namespace rigcal {
namespace {

// Under the sanitizers every seed decodes three of its views (a gross-error
// view, a fold, one from anywhere); the figures come from the optimised
// build's forty.
#if defined(__SANITIZE_ADDRESS__)
constexpr size_t kViewStride = 13;
#else
constexpr size_t kViewStride = 1;
#endif
constexpr bool kAllViews = kViewStride == 1;
constexpr int kBands = 7;  // 0-10°, ..., 60-70°

struct Band {
  int eligible = 0, right = 0;
  int not_found = 0, left_unlabelled = 0, left_rejected = 0;  // eligible, not labelled
  double sq_coded = 0.0, sq_common = 0.0;
  int n_coded = 0, n_common = 0;
};

struct Outcome {
  int rejected = 0, by_position = 0, wrong = 0, unlabelled = 0;
  int sightings() const { return rejected + by_position + wrong + unlabelled; }
};

struct Tally {
  std::array<Band, kBands> bands{};
  int wrong = 0, labelled = 0, unlabelled = 0, rejected = 0, images = 0;
  Outcome swapped, misprinted;
  int unlisted_labelled = 0;

  int eligible() const {
    int n = 0;
    for (const Band& b : bands) n += b.eligible;
    return n;
  }
  double recall() const {
    int right = 0;
    for (const Band& b : bands) right += b.right;
    return eligible() ? static_cast<double>(right) / eligible() : 0.0;
  }
  double RmsCommon() const {
    double sq = 0.0;
    int n = 0;
    for (const Band& b : bands) sq += b.sq_common, n += b.n_common;
    return n ? std::sqrt(sq / n) : 0.0;
  }
  double RmsCoded() const {
    double sq = 0.0;
    int n = 0;
    for (const Band& b : bands) sq += b.sq_coded, n += b.n_coded;
    return n ? std::sqrt(sq / n) : 0.0;
  }
};

double Rms(double sq, int n) { return n ? std::sqrt(sq / n) : 0.0; }

double IncidenceDeg(const HardView& view, const FieldMarker& m) {
  const Eigen::Vector3d to_camera = (view.world_from_cam.translation - *m.position).normalized();
  return std::acos(std::clamp(m.normal->dot(to_camera), -1.0, 1.0)) * 180.0 / M_PI;
}

void Record(Outcome* o, const MarkerDetection* labelled, uint16_t code, bool rejected) {
  if (rejected) {
    ++o->rejected;
  } else if (labelled == nullptr) {
    ++o->unlabelled;
  } else if (*labelled->code == code) {
    ++o->by_position;
  } else {
    ++o->wrong;
  }
}

// The field file with no coordinates for the coded markers of the gross
// errors (docs/formats.md allows a coded row without them): the swapped pair
// and the misprinted one are then labelled by their codes alone, among
// common markers labelled from the other coded markers.
Field GrossErrorsWithoutCoordinates(Field field, const HardViewsErrors& e) {
  for (FieldMarker& m : field.markers) {
    if (m.code != e.swapped_a && m.code != e.swapped_b && m.code != e.misprinted) continue;
    m.position.reset();
    m.sigma_mm.reset();
    m.normal.reset();
    m.u_axis.reset();
  }
  field.Reindex();
  return field;
}

void DecodeView(const HardViewsScene& scene, size_t index, Tally* t, const std::string& dump,
                const Field& file) {
  const HardView& view = scene.views[index];
  const auto image = RenderHardView(scene, index);
  ASSERT_TRUE(image.ok()) << image.error();
  const auto d = DetectMarkers(*image, file);
  ASSERT_TRUE(d.ok()) << d.error();
  ++t->images;
  if (!dump.empty()) {
    cv::imwrite(dump + "_view" + std::to_string(index) + ".png", DrawDetections(*image, *d));
  }
  const SimField& field = scene.field;
  VisibilityOptions any;  // every printed marker in the image, for lookups
  any.margin_px = 0.0;
  any.min_radius_px = 0.0;
  any.max_incidence_deg = 89.0;
  const CameraPoints printed = VisibleImagePoints(field, view.camera, view.world_from_cam, any);
  VisibilityOptions full;
  full.max_incidence_deg = 70.0;
  const CameraPoints visible = VisibleImagePoints(field, view.camera, view.world_from_cam, full);

  auto near = [](const std::vector<MarkerDetection>& list, const Eigen::Vector2d& p) {
    const MarkerDetection* best = nullptr;
    for (const MarkerDetection& m : list) {
      if ((m.pixel - p).norm() < 1.5 &&
          (best == nullptr || (m.pixel - p).norm() < (best->pixel - p).norm())) {
        best = &m;
      }
    }
    return best;
  };
  for (const MarkerDetection& m : d->markers) {
    ++t->labelled;
    const TrueImagePoint* at = nullptr;
    for (const TrueImagePoint& p : printed) {
      if ((p.pixel - m.pixel).norm() < 1.5) at = &p;
    }
    if (at == nullptr || at->code != *m.code) {
      ++t->wrong;
      std::cout << "  view " << index << " (" << HardViewKindName(view.kind) << "): wrong label "
                << FormatExternalCode(*m.code) << " at (" << m.pixel.x() << ", " << m.pixel.y()
                << ")" << (at ? " on the printed " + FormatExternalCode(at->code) : std::string())
                << "\n";
    }
  }
  if (std::getenv("RIGCAL_HARD_VIEWS_ONLY") != nullptr) {
    auto list = [&](const char* what, const std::vector<MarkerDetection>& l) {
      for (const MarkerDetection& m : l) {
        const TrueImagePoint* at = nullptr;
        for (const TrueImagePoint& p : printed) {
          if ((p.pixel - m.pixel).norm() < 1.5) at = &p;
        }
        std::cout << "    " << what << (m.kind == MarkerKind::kCoded ? " coded #" : " common #")
                  << m.internal << " at (" << m.pixel.x() << ", " << m.pixel.y() << ") label "
                  << (m.code ? FormatExternalCode(*m.code) : "-") << " truth "
                  << (at ? FormatExternalCode(at->code) : "-") << " " << m.why << "\n";
      }
    };
    list("labelled", d->markers);
    list("unlabelled", d->unlabelled);
    list("rejected", d->rejected);
  }
  t->unlabelled += static_cast<int>(d->unlabelled.size());
  t->rejected += static_cast<int>(d->rejected.size());

  const HardViewsErrors& e = scene.errors;
  int view_eligible = 0, view_right = 0;
  for (const TrueImagePoint& p : visible) {
    const FieldMarker& m = field.truth.markers[static_cast<size_t>(p.marker)];
    if (!MarkerReadable(view, m, scene.options.coded_radius_mm, scene.options.common_side_mm)) {
      continue;
    }
    const MarkerDetection* labelled = near(d->markers, p.pixel);
    const bool rejected = near(d->rejected, p.pixel) != nullptr;
    if (p.code == e.swapped_a || p.code == e.swapped_b) {
      Record(&t->swapped, labelled, p.code, rejected);
      continue;
    }
    if (p.code == e.misprinted) {
      Record(&t->misprinted, labelled, p.code, rejected);
      continue;
    }
    if (p.code == e.unlisted) {
      t->unlisted_labelled += labelled != nullptr;
      continue;
    }
    Band& band = t->bands[static_cast<size_t>(
        std::clamp(static_cast<int>(IncidenceDeg(view, m) / 10.0), 0, kBands - 1))];
    ++band.eligible;
    ++view_eligible;
    view_right += labelled != nullptr && *labelled->code == p.code;
    if (labelled == nullptr) {
      if (rejected) {
        ++band.left_rejected;
      } else if (near(d->unlabelled, p.pixel) != nullptr) {
        ++band.left_unlabelled;
      } else {
        ++band.not_found;
      }
    }
    if (labelled == nullptr || *labelled->code != p.code) {
      if (std::getenv("RIGCAL_HARD_VIEWS_ONLY") != nullptr) {
        const MarkerDetection* seen = near(d->unlabelled, p.pixel);
        if (seen == nullptr) seen = near(d->rejected, p.pixel);
        std::cout << "    missed " << (m.kind == MarkerKind::kCoded ? "coded " : "common ")
                  << FormatExternalCode(p.code) << " at (" << p.pixel.x() << ", " << p.pixel.y()
                  << "), incidence " << IncidenceDeg(view, m) << ": "
                  << (seen == nullptr     ? "not found"
                      : seen->why.empty() ? "unlabelled"
                                          : seen->why)
                  << "\n";
      }
      continue;
    }
    ++band.right;
    const double sq = (labelled->pixel - p.pixel).squaredNorm();
    if (m.kind == MarkerKind::kCoded) {
      band.sq_coded += sq;
      ++band.n_coded;
    } else {
      band.sq_common += sq;
      ++band.n_common;
    }
  }
  if (view_right < view_eligible) {
    std::cout << "  view " << index << " (" << HardViewKindName(view.kind) << ", "
              << view.target_plane << ", incidence " << view.incidence_deg << ", "
              << view.distance_mm << " mm, " << view.hfov_deg << " deg): " << view_right << " of "
              << view_eligible << " labelled right\n";
  }
}

void Print(const std::string& title, const Tally& t) {
  std::cout << title << ": " << t.images << " images, " << t.eligible()
            << " eligible markers, correctly labelled " << 100.0 * t.recall() << " %, labelled "
            << t.labelled << ", wrong " << t.wrong << ", unlabelled " << t.unlabelled
            << ", rejected " << t.rejected << "; centre RMS coded " << t.RmsCoded()
            << " px, common " << t.RmsCommon() << " px\n";
  for (size_t b = 0; b < t.bands.size(); ++b) {
    const Band& band = t.bands[b];
    std::cout << "  " << 10 * b << "-" << 10 * (b + 1) << " deg: correctly labelled " << band.right
              << " of " << band.eligible << " ("
              << (band.eligible ? 100.0 * band.right / band.eligible : 100.0) << " %; not found "
              << band.not_found << ", unlabelled " << band.left_unlabelled << ", rejected "
              << band.left_rejected << "), centre RMS coded " << Rms(band.sq_coded, band.n_coded)
              << " px (" << band.n_coded << "), common " << Rms(band.sq_common, band.n_common)
              << " px (" << band.n_common << ")\n";
  }
  auto outcome = [](const Outcome& o) {
    return std::to_string(o.sightings()) + " sightings: " + std::to_string(o.rejected) +
           " rejected, " + std::to_string(o.by_position) + " labelled by position, " +
           std::to_string(o.wrong) + " wrong, " + std::to_string(o.unlabelled) + " unlabelled";
  };
  std::cout << "  swapped pair: " << outcome(t.swapped)
            << "\n  misprinted: " << outcome(t.misprinted) << "\n  unlisted marker labelled "
            << t.unlisted_labelled << " times\n";
}

Tally DecodeSeed(uint64_t seed, bool coded_without_coordinates = false) {
  Tally t;
  const auto scene = MakeHardViews({}, seed);
  EXPECT_TRUE(scene.ok()) << scene.error();
  if (!scene.ok()) return t;
  const Field file = coded_without_coordinates
                         ? GrossErrorsWithoutCoordinates(scene->field_file, scene->errors)
                         : scene->field_file;
  const char* dir = std::getenv("RIGCAL_HARD_VIEWS_DUMP");
  const std::string dump =
      dir ? (std::filesystem::path(dir) / ("seed" + std::to_string(seed))).string() : "";
  const char* only = std::getenv("RIGCAL_HARD_VIEWS_ONLY");  // "seed:view", for debugging
  for (size_t v = 0; v < scene->views.size(); v += kViewStride) {
    if (only != nullptr && std::string(only) != std::to_string(seed) + ":" + std::to_string(v))
      continue;
    DecodeView(*scene, v, &t, dump, file);
  }
  Print("hard views, seed " + std::to_string(seed), t);
  return t;
}

TEST(DetectOnHardViews, SceneIsDeterministicAndHoldsItsErrors) {
  const auto a = MakeHardViews({}, 5), b = MakeHardViews({}, 5);
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_EQ(a->views.size(), 40u);
  for (size_t v = 0; v < a->views.size(); ++v) {
    EXPECT_EQ(a->views[v].world_from_cam.translation, b->views[v].world_from_cam.translation);
    EXPECT_LE(a->views[v].incidence_deg, 70.0);
    EXPECT_GE(a->views[v].distance_mm, 800.0);
    EXPECT_LE(a->views[v].distance_mm, 4000.0);
    EXPECT_GE(a->views[v].hfov_deg, 60.0);
    EXPECT_LE(a->views[v].hfov_deg, 100.0);
  }
  const HardViewsErrors& e = a->errors;
  const Field& file = a->field_file;
  const Field& printed = a->field.truth;
  EXPECT_EQ(file.FindByCode(e.unlisted), nullptr);
  EXPECT_NE(printed.FindByCode(e.unlisted), nullptr);
  EXPECT_NE(file.FindByCode(e.missing), nullptr);
  EXPECT_EQ(printed.FindByCode(e.missing), nullptr);
  EXPECT_EQ(file.FindByCode(e.swapped_a)->internal, printed.FindByCode(e.swapped_b)->internal);
  EXPECT_EQ(file.FindByCode(e.swapped_b)->internal, printed.FindByCode(e.swapped_a)->internal);
  EXPECT_NE(file.FindByCode(e.misprinted)->internal, e.misprinted_as);
  EXPECT_EQ(printed.FindByCode(e.misprinted)->internal, e.misprinted_as);
}

// The tallies of `seeds`, summed.
Tally DecodeSeeds(const std::vector<uint64_t>& seeds, bool coded_without_coordinates = false) {
  Tally all;
  for (const uint64_t seed : seeds) {
    const Tally t = DecodeSeed(seed, coded_without_coordinates);
    for (size_t b = 0; b < all.bands.size(); ++b) {
      Band& to = all.bands[b];
      const Band& from = t.bands[b];
      to.eligible += from.eligible, to.right += from.right;
      to.not_found += from.not_found, to.left_unlabelled += from.left_unlabelled;
      to.left_rejected += from.left_rejected;
      to.sq_coded += from.sq_coded, to.n_coded += from.n_coded;
      to.sq_common += from.sq_common, to.n_common += from.n_common;
    }
    all.wrong += t.wrong, all.labelled += t.labelled, all.images += t.images;
    all.unlabelled += t.unlabelled, all.rejected += t.rejected;
    for (auto [to, from] :
         {std::pair{&all.swapped, &t.swapped}, {&all.misprinted, &t.misprinted}}) {
      to->rejected += from->rejected, to->by_position += from->by_position;
      to->wrong += from->wrong, to->unlabelled += from->unlabelled;
    }
    all.unlisted_labelled += t.unlisted_labelled;
  }
  return all;
}

TEST(DetectOnHardViews, LabelsNeverLieAndCentresStayFlatWithIncidence) {
  const Tally all = DecodeSeeds({1u, 2u, 3u});
  Print("hard views, all seeds", all);
  // Centres: coded markers flat with incidence, every band; common markers.
  for (size_t b = 0; b < all.bands.size(); ++b) {
    EXPECT_LE(Rms(all.bands[b].sq_coded, all.bands[b].n_coded), 0.10) << 10 * b << " deg";
  }
  EXPECT_LE(all.RmsCommon(), 0.05);
  // Gross errors: a swapped pair is never used with the wrong code, a marker
  // the field file lacks is never labelled.
  EXPECT_EQ(all.swapped.wrong, 0);
  EXPECT_EQ(all.misprinted.wrong, 0);
  EXPECT_EQ(all.unlisted_labelled, 0);
  // Labelling: no wrong label in any view, and at least 99 % of the
  // eligible markers labelled (the printed per-view misses say which).
  EXPECT_EQ(all.wrong, 0);
  if (kAllViews) {
    EXPECT_GT(all.eligible(), static_cast<int>(8 * all.images));
    EXPECT_GE(all.recall(), 0.99);  // 99.2 % measured
  }
}

// More renders of the same contract (seeds 4-9, 240 views): the gross
// errors are never used, no label is wrong and the share labelled holds (with every view; the
// sanitizers' stride decodes too few for a share). Its time is printed.
TEST(DetectOnHardViews, HardViewsMoreSeeds) {
  const auto start = std::chrono::steady_clock::now();
  // RIGCAL_HARD_VIEWS_SEEDS=FIRST-LAST decodes those seeds instead (other
  // renders of the contract, for a check beyond the ones held here).
  std::vector<uint64_t> seeds = {4u, 5u, 6u, 7u, 8u, 9u};
  if (const char* range = std::getenv("RIGCAL_HARD_VIEWS_SEEDS")) {
    unsigned first = 0, last = 0;
    if (std::sscanf(range, "%u-%u", &first, &last) == 2 && first <= last) {
      seeds.clear();
      for (unsigned s = first; s <= last; ++s) seeds.push_back(s);
    }
  }
  const Tally all = DecodeSeeds(seeds);
  Print("hard views, seeds " + std::to_string(seeds.front()) + "-" + std::to_string(seeds.back()),
        all);
  std::cout << "seeds decoded in "
            << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()
            << " s\n";
  EXPECT_EQ(all.swapped.wrong, 0);
  EXPECT_EQ(all.misprinted.wrong, 0);
  EXPECT_EQ(all.unlisted_labelled, 0);
  EXPECT_EQ(all.wrong, 0);
  if (kAllViews) {
    EXPECT_GT(all.eligible(), static_cast<int>(8 * all.images));
    EXPECT_GE(all.recall(), 0.985);  // 98.7 % measured
  }
}

// The same views against a field file in which the swapped pair and the
// misprinted marker have no coordinates: read by their codes alone, they
// name grid positions that the markers labelled around them contradict, and
// are rejected (markers.md, "Decoding", 4); no label is wrong.
TEST(DetectOnHardViews, SwappedCodedMarkersWithoutCoordinatesAreRejected) {
  const char* range = std::getenv("RIGCAL_HARD_VIEWS_SEEDS");
  std::vector<uint64_t> seeds = {1u, 2u, 3u};
  unsigned first = 0, last = 0;
  if (range && std::sscanf(range, "%u-%u", &first, &last) == 2 && first <= last) {
    seeds.clear();
    for (unsigned s = first; s <= last; ++s) seeds.push_back(s);
  }
  const Tally all = DecodeSeeds(seeds, /*coded_without_coordinates=*/true);
  Print("hard views, coded markers without coordinates", all);
  EXPECT_GT(all.swapped.sightings(), 0);
  EXPECT_EQ(all.swapped.wrong, 0);
  EXPECT_EQ(all.misprinted.wrong, 0);
  EXPECT_EQ(all.unlisted_labelled, 0);
  EXPECT_EQ(all.wrong, 0);
}

}  // namespace
}  // namespace rigcal
