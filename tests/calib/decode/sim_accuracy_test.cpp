// The detector against the simulator's renders (blur 0.7 px, noise 2 DN,
// illumination gradient, vignetting, lens distortion) and their truth:
// recall of fully visible markers whose code dots are at least 5 px across,
// wrong labels, centre error RMS by kind. Figures are printed.

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <map>

#include "calib/decode/detect.h"
#include "calib/model/rig.h"
#include "calib/sim/renderer.h"
#include "calib/sim/scene.h"

namespace rigcal {
namespace {

// Rendering full-HD frames is slow in a sanitizer (Debug) build: there the
// test holds one image to the same rules; the figures come from the
// optimised build's sixteen.
#if defined(__SANITIZE_ADDRESS__)
constexpr size_t kImages = 1;
#else
constexpr size_t kImages = 16;
#endif

struct Tally {
  int eligible = 0, recalled = 0, labelled = 0, wrong = 0, unlabelled = 0, rejected = 0;
  double sq_common = 0, sq_coded = 0;
  int n_common = 0, n_coded = 0;
};

// Smallest image diameter of a code dot (radius 0.09 R) at the marker.
double CodeDotDiameterPx(const sim::SimCamera& cam, const Rigid3d& world_from_cam,
                         const FieldMarker& m, double radius_mm) {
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

TEST(DetectOnSimulatorRenders, RecallLabelsAndCentreAccuracy) {
  sim::SceneOptions options;
  options.network.num_batches = 1;
  options.network.min_stations = options.network.max_stations = 1;
  options.seed = 11;
  const auto scene = sim::MakeSyntheticScene(options);
  ASSERT_TRUE(scene.ok()) << scene.error();
  sim::RenderOptions render;
  render.blur_sigma_px = 0.7;
  render.noise_sigma = 2.0;

  const sim::SimField& field = scene->field;
  const double radius = field.options.coded_radius_mm;
  Tally t;
  int images = 0;
  const auto& epochs = scene->observations[0];
  // Two epochs (headings) of all cameras: 16 images.
  for (size_t e = 0; e < std::min<size_t>(2, epochs.size()); ++e) {
    for (size_t c = 0; c < epochs[e].size() && static_cast<size_t>(images) < kImages; ++c) {
      const sim::SimCamera& cam = scene->rig.cameras[c];
      const Rigid3d world_from_cam = scene->WorldFromCam(0, e, c);
      const auto image = sim::RenderImage(field, cam, world_from_cam, render, 100 + 10 * e + c);
      ASSERT_TRUE(image.ok()) << image.error();
      const auto d = DetectMarkers(*image, field.surveyed);
      ASSERT_TRUE(d.ok()) << d.error();
      ++images;
      std::map<uint16_t, Eigen::Vector2d> truth;
      std::map<uint16_t, bool> eligible;
      for (const sim::ImagePoint& p : epochs[e][c]) {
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
          ASSERT_NE(f, nullptr);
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
  const double recall = t.eligible ? static_cast<double>(t.recalled) / t.eligible : 0.0;
  const double rms_common = t.n_common ? std::sqrt(t.sq_common / t.n_common) : 0.0;
  const double rms_coded = t.n_coded ? std::sqrt(t.sq_coded / t.n_coded) : 0.0;
  std::cout << "simulator renders: " << images << " images, " << t.eligible
            << " eligible markers, recall " << 100.0 * recall << "%, labelled " << t.labelled
            << ", wrong labels " << t.wrong << ", unlabelled " << t.unlabelled << ", rejected "
            << t.rejected << "; centre RMS common " << rms_common << " px (" << t.n_common
            << "), coded " << rms_coded << " px (" << t.n_coded << ")\n";
  EXPECT_GT(t.eligible, static_cast<int>(12 * kImages));
  EXPECT_EQ(t.wrong, 0);
  EXPECT_GE(recall, 0.995);
  EXPECT_LE(rms_common, 0.05);
  EXPECT_LE(rms_coded, 0.10);
}

}  // namespace
}  // namespace rigcal
