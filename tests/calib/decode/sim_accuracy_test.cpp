// SPDX-License-Identifier: Apache-2.0
// The detector against the simulator's renders (blur 0.7 px, noise 2 DN,
// illumination gradient, vignetting, lens distortion) and their truth:
// recall of fully visible markers whose code dots are at least 5 px across,
// wrong labels, centre error RMS by kind. Figures are printed.

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <map>
#include <optional>
#include <string>

#include "calib/decode/detect.h"
#include "calib/model/rig.h"
#include "calib/sim/renderer.h"
#include "calib/sim/scene.h"

namespace rigcal {
namespace {

// Rendering full-HD frames is slow in a sanitizer (Debug) build: there the
// tests hold their first images to the same rules (the wide-angle one needs
// its second, the one a grid once grew wrong in); the figures come from the
// optimised build's sixteen.
#if defined(__SANITIZE_ADDRESS__)
constexpr size_t kImages = 1;
constexpr size_t kWideAngleImages = 2;
#else
constexpr size_t kImages = 16;
constexpr size_t kWideAngleImages = 16;
#endif

struct Tally {
  int eligible = 0, recalled = 0, labelled = 0, wrong = 0, unlabelled = 0, rejected = 0;
  double sq_common = 0, sq_coded = 0;
  int n_common = 0, n_coded = 0;

  double recall() const { return eligible ? static_cast<double>(recalled) / eligible : 0.0; }
  double rms_common() const { return n_common ? std::sqrt(sq_common / n_common) : 0.0; }
  double rms_coded() const { return n_coded ? std::sqrt(sq_coded / n_coded) : 0.0; }
};

// Smallest image diameter of a code dot (radius 0.09 R) at the marker.
double CodeDotDiameterPx(const SimCamera& cam, const Rigid3d& world_from_cam, const FieldMarker& m,
                         double radius_mm) {
  const Eigen::Vector3d v = m.u_axis->cross(*m.normal);
  double smallest = 1e9;
  for (int k = 0; k < 8; ++k) {
    const double t = M_PI * k / 8;
    const Eigen::Vector3d d = 0.09 * radius_mm * (std::cos(t) * *m.u_axis + std::sin(t) * v);
    Eigen::Vector2d a, b;
    if (!ProjectToPixel(cam.interior, cam.geometry, world_from_cam,
                        Eigen::Vector3d(*m.position + d), &a) ||
        !ProjectToPixel(cam.interior, cam.geometry, world_from_cam,
                        Eigen::Vector3d(*m.position - d), &b)) {
      return 0.0;
    }
    smallest = std::min(smallest, (a - b).norm());
  }
  return smallest;
}

// Renders up to `max_images` images (two epochs of every camera) of the scene,
// decodes them and tallies the outcome against the truth; prints the figures
// under `title`.
Tally DecodeRenders(const SceneOptions& options, size_t max_images, const std::string& title) {
  const auto scene = MakeSyntheticScene(options);
  EXPECT_TRUE(scene.ok()) << scene.error();
  Tally t;
  if (!scene.ok()) return t;
  RenderOptions render;
  render.blur_sigma_px = 0.7;
  render.noise_sigma = 2.0;

  const SimField& field = scene->field;
  const double radius = field.options.coded_radius_mm;
  int images = 0;
  const auto& epochs = scene->observations[0];
  // Two epochs (headings) of all cameras: 16 images.
  for (size_t e = 0; e < std::min<size_t>(2, epochs.size()); ++e) {
    for (size_t c = 0; c < epochs[e].size() && static_cast<size_t>(images) < max_images; ++c) {
      const SimCamera& cam = scene->rig.cameras[c];
      const Rigid3d world_from_cam = scene->WorldFromCam(0, e, c);
      const auto image = RenderImage(field, cam, world_from_cam, render, 100 + 10 * e + c);
      EXPECT_TRUE(image.ok()) << image.error();
      if (!image.ok()) return t;
      const auto d = DetectMarkers(*image, field.surveyed);
      EXPECT_TRUE(d.ok()) << d.error();
      if (!d.ok()) return t;
      ++images;
      std::map<uint16_t, Eigen::Vector2d> truth;
      std::map<uint16_t, bool> eligible;
      for (const TrueImagePoint& p : epochs[e][c]) {
        truth[p.code] = p.pixel;
        const FieldMarker& m = field.truth.markers[static_cast<size_t>(p.marker)];
        eligible[p.code] = CodeDotDiameterPx(cam, world_from_cam, m, radius) >= 5.0;
        t.eligible += eligible[p.code];
      }
      for (const MarkerDetection& m : d->markers) {
        ++t.labelled;
        // A marker the visibility rules left out (a few px from the border)
        // is checked against its projection.
        Eigen::Vector2d expected;
        const auto it = truth.find(*m.code);
        if (it != truth.end()) {
          expected = it->second;
        } else {
          const FieldMarker* f = field.truth.FindByCode(*m.code);
          if (f == nullptr) {
            ++t.wrong;
            continue;
          }
          if (!ProjectToPixel(cam.interior, cam.geometry, world_from_cam, *f->position,
                              &expected)) {
            ++t.wrong;
            continue;
          }
        }
        const double err = (m.pixel - expected).norm();
        if (err > 1.5) {
          ++t.wrong;
          std::cout << "wrong label " << FormatExternalCode(*m.code) << " in image " << images
                    << " off by " << err << " px\n";
          continue;
        }
        if (it == truth.end() || !eligible[*m.code]) continue;
        ++t.recalled;
        if (m.kind == MarkerKind::kCommon) {
          t.sq_common += err * err;
          ++t.n_common;
        } else {
          t.sq_coded += err * err;
          ++t.n_coded;
        }
      }
      t.unlabelled += static_cast<int>(d->unlabelled.size());
      t.rejected += static_cast<int>(d->rejected.size());
    }
  }
  std::cout << title << ": " << images << " images, " << t.eligible << " eligible markers, recall "
            << 100.0 * t.recall() << "%, labelled " << t.labelled << ", wrong labels " << t.wrong
            << ", unlabelled " << t.unlabelled << ", rejected " << t.rejected
            << "; centre RMS common " << t.rms_common() << " px (" << t.n_common << "), coded "
            << t.rms_coded() << " px (" << t.n_coded << ")\n";
  return t;
}

SceneOptions RenderScene() {
  SceneOptions options;
  options.network.num_batches = 1;
  options.network.min_stations = options.network.max_stations = 1;
  options.seed = 11;
  return options;
}

TEST(DetectOnSimulatorRenders, RecallLabelsAndCentreAccuracy) {
  const Tally t = DecodeRenders(RenderScene(), kImages, "simulator renders");
  EXPECT_GT(t.eligible, static_cast<int>(12 * kImages));
  EXPECT_EQ(t.wrong, 0);
  EXPECT_GE(t.recall(), 0.995);
  EXPECT_LE(t.rms_common(), 0.05);
  EXPECT_LE(t.rms_coded(), 0.10);
}

// Wide-angle webcams: 80 degrees across and about 10 % of barrel distortion
// at the corners. A grid grown one column off under this distortion once
// gave six markers the codes of their neighbours; the resection check takes
// such a group out and guided matching labels it again.
TEST(DetectOnSimulatorRenders, WideAngleWebcamsGetNoWrongLabels) {
  SceneOptions options = RenderScene();
  options.rig.interior.hfov_deg = 80.0;
  options.rig.interior.k1_mm2 = -1e-2;
  options.rig.interior.k2_mm4 = 3e-4;
  const Tally t = DecodeRenders(options, kWideAngleImages, "wide-angle renders");
  EXPECT_GT(t.eligible, static_cast<int>(4 * kWideAngleImages));
  EXPECT_EQ(t.wrong, 0);
  EXPECT_GE(t.recall(), 0.98);
}

// Issue 29, item 7: one coded marker's field row off by metres (a typo in a
// survey) made the resection refuse every label of each image that showed
// it. In each image, the first labelled coded marker is moved 8 m, then
// 1 km, along its wall in the field file: the image keeps its other labels, the moved
// marker loses its own, and no label is wrong.
TEST(DetectOnSimulatorRenders, ACodedMarkerMetresOffInTheFieldFileCostsOnlyItself) {
  const auto scene = MakeSyntheticScene(RenderScene());
  ASSERT_TRUE(scene.ok()) << scene.error();
  RenderOptions render;
  render.blur_sigma_px = 0.7;
  render.noise_sigma = 2.0;
  const SimField& field = scene->field;
  int clean_labels = 0, kept_labels = 0, moved_labelled = 0, wrong = 0, images = 0;
  for (size_t c = 0; c < std::min<size_t>(kImages, scene->rig.cameras.size()); ++c) {
    const auto image =
        RenderImage(field, scene->rig.cameras[c], scene->WorldFromCam(0, 0, c), render, 100 + c);
    ASSERT_TRUE(image.ok()) << image.error();
    const auto clean = DetectMarkers(*image, field.surveyed);
    ASSERT_TRUE(clean.ok()) << clean.error();
    std::map<uint16_t, Eigen::Vector2d> right;
    std::optional<uint16_t> moved;
    for (const MarkerDetection& m : clean->markers) {
      right[*m.code] = m.pixel;
      if (!moved && m.kind == MarkerKind::kCoded) moved = *m.code;
    }
    if (!moved || right.size() < 10) continue;
    for (const double offset_mm : {8000.0, 1e6}) {
      Field typo = field.surveyed;
      for (FieldMarker& f : typo.markers) {
        // Along its wall: a point moved along the line of sight would
        // still be seen where it is.
        if (f.code == *moved) f.position = *f.position + offset_mm * *f.u_axis;
      }
      typo.Reindex();
      const auto d = DetectMarkers(*image, typo);
      ASSERT_TRUE(d.ok()) << d.error();
      ++images;
      clean_labels += static_cast<int>(right.size()) - 1;
      for (const MarkerDetection& m : d->markers) {
        if (*m.code == *moved) {
          ++moved_labelled;
          std::cout << "  image " << c << ": " << FormatExternalCode(*moved) << " moved "
                    << offset_mm << " mm is still labelled\n";
          continue;
        }
        const auto it = right.find(*m.code);
        if (it == right.end() || (it->second - m.pixel).norm() > 0.5) {
          ++wrong;
        } else {
          ++kept_labels;
        }
      }
    }
  }
  std::cout << "a coded marker metres off in the field file: " << images << " decodes, "
            << kept_labels << " of " << clean_labels << " other labels kept, the moved marker "
            << "labelled " << moved_labelled << " times, " << wrong << " wrong labels\n";
  ASSERT_GT(images, 0);
  EXPECT_EQ(wrong, 0);
  EXPECT_EQ(moved_labelled, 0);
  EXPECT_GE(kept_labels, 0.97 * clean_labels);
}

}  // namespace
}  // namespace rigcal
