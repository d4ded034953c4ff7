// SPDX-License-Identifier: Apache-2.0
#include "calib/sim/scene.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

#include "calib/model/rig.h"
#include "calib/model/rotation.h"

namespace rigcal {
namespace {

SceneOptions SmallSceneOptions() {
  SceneOptions o;
  o.network.num_batches = 2;
  o.network.min_stations = 3;
  o.network.max_stations = 4;
  o.seed = 11;
  return o;
}

TEST(FieldGenerator, HoldsEveryInternalCodeOnceAndCommonMarkersElsewhere) {
  const auto field = MakeField(FieldOptions{}, 3);
  ASSERT_TRUE(field.ok()) << field.error();
  std::set<int> internals;
  size_t common = 0;
  for (const FieldMarker& m : field->truth.markers) {
    if (m.kind == MarkerKind::kCoded) {
      EXPECT_TRUE(internals.insert(m.internal).second) << m.internal;
    } else {
      ++common;
      EXPECT_EQ(m.internal, -1);
    }
  }
  EXPECT_EQ(internals.size(), 64u);
  EXPECT_EQ(*internals.begin(), 0);
  EXPECT_EQ(*internals.rbegin(), 63);
  // 3 walls of 12 + 16 + 12 columns, 9 rows, and a floor of 12 x 4.
  EXPECT_EQ(field->truth.markers.size(), 40u * 9u + 12u * 4u);
  EXPECT_EQ(common, field->truth.markers.size() - 64u);
}

TEST(FieldGenerator, ColumnsRunOnAcrossFoldsAndRowsOntoTheFloor) {
  const auto field = MakeField(FieldOptions{}, 3);
  ASSERT_TRUE(field.ok());
  const auto& planes = field->planes;
  ASSERT_EQ(planes.size(), 4u);
  EXPECT_EQ(planes[0].first_column, 0);
  EXPECT_EQ(planes[1].first_column, 12);
  EXPECT_EQ(planes[2].first_column, 28);
  EXPECT_EQ(planes[3].name, "floor");
  EXPECT_EQ(planes[3].first_row, 9);
  const double pitch = 250.0;
  for (const FieldPlane& p : planes) {
    EXPECT_NEAR(p.u.norm(), 1.0, 1e-12);
    EXPECT_NEAR(p.u.dot(p.n), 0.0, 1e-12);
    EXPECT_NEAR((p.v - p.u.cross(p.n)).norm(), 0.0, 1e-12) << p.name;  // v = u x n
    const Eigen::Vector3d step =
        p.GridPoint(p.first_column + 1, p.first_row) - p.GridPoint(p.first_column, p.first_row);
    EXPECT_NEAR(step.norm(), pitch, 1e-9);
    EXPECT_NEAR((step / pitch - p.u).norm(), 0.0, 1e-12);
    const Eigen::Vector3d down =
        p.GridPoint(p.first_column, p.first_row + 1) - p.GridPoint(p.first_column, p.first_row);
    EXPECT_NEAR((down / pitch - p.v).norm(), 0.0, 1e-12);
  }
  // Square corners: the last column of a wall and the first of the next are
  // half a pitch from the corner on their planes.
  const Eigen::Vector3d a = planes[0].GridPoint(11, 0), b = planes[1].GridPoint(12, 0);
  EXPECT_NEAR((a - b).norm(), pitch / std::sqrt(2.0), 1e-9);
  // Reference wall faces the origin along -Y, 2.6 m away; the floor at Z = 0.
  EXPECT_NEAR((planes[1].n - Eigen::Vector3d(0, -1, 0)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(planes[1].origin.y(), 2600.0, 1e-9);
  EXPECT_NEAR(planes[3].GridPoint(14, 9).z(), 0.0, 1e-12);
  EXPECT_NEAR((planes[3].n - Eigen::Vector3d(0, 0, 1)).norm(), 0.0, 1e-12);
  // Every marker's stored frame is its plane's.
  for (size_t i = 0; i < field->truth.markers.size(); ++i) {
    const FieldMarker& m = field->truth.markers[i];
    const FieldPlane& p = planes[static_cast<size_t>(field->plane_of_marker[i])];
    EXPECT_EQ(p.MarkerAt(ExternalCodeColumn(m.code), ExternalCodeRow(m.code)), static_cast<int>(i));
    EXPECT_NEAR(
        (*m.position - p.GridPoint(ExternalCodeColumn(m.code), ExternalCodeRow(m.code))).norm(),
        0.0, 1e-9);
  }
}

TEST(FieldGenerator, FoldAnglesAndGapsAreHonoured) {
  FieldOptions o;
  o.walls = {{6, 120.0}, {8, 0.0}};
  o.reference_wall = 0;
  o.wall_rows = 5;
  o.floor_rows = 0;
  o.num_coded = 10;
  o.gaps = {MakeExternalCode(2, 2), MakeExternalCode(7, 4)};
  const auto field = MakeField(o, 5);
  ASSERT_TRUE(field.ok()) << field.error();
  EXPECT_EQ(field->truth.markers.size(), 14u * 5u - 2u);
  EXPECT_EQ(field->truth.FindByCode(MakeExternalCode(2, 2)), nullptr);
  EXPECT_EQ(field->planes[0].MarkerAt(2, 2), -1);
  const double angle = std::acos(-field->planes[0].u.dot(field->planes[1].u)) * 180.0 / M_PI;
  EXPECT_NEAR(angle, 120.0, 1e-9);
}

TEST(FieldGenerator, CodedMarkersAreSpreadEvenly) {
  const auto field = MakeField(FieldOptions{}, 3);
  ASSERT_TRUE(field.ok());
  std::vector<Eigen::Vector3d> coded;
  std::set<int> planes_with_coded;
  for (size_t i = 0; i < field->truth.markers.size(); ++i) {
    if (field->truth.markers[i].kind != MarkerKind::kCoded) continue;
    coded.push_back(*field->truth.markers[i].position);
    planes_with_coded.insert(field->plane_of_marker[i]);
  }
  double closest = INFINITY;
  for (size_t i = 0; i < coded.size(); ++i) {
    for (size_t j = i + 1; j < coded.size(); ++j) {
      closest = std::min(closest, (coded[i] - coded[j]).norm());
    }
  }
  // 408 positions for 64 coded markers: evenly spread means no two coded
  // markers are grid neighbours.
  EXPECT_GT(closest, 1.5 * 250.0);
  EXPECT_EQ(planes_with_coded.size(), 4u);
}

TEST(FieldGenerator, SurveyNoiseHasTheChosenSigmaAndTruthIsKept) {
  FieldOptions o;
  o.survey_sigma_mm = 2.0;
  const auto field = MakeField(o, 9);
  ASSERT_TRUE(field.ok());
  double sum2 = 0.0;
  size_t n = 0;
  for (size_t i = 0; i < field->truth.markers.size(); ++i) {
    const Eigen::Vector3d d =
        *field->surveyed.markers[i].position - *field->truth.markers[i].position;
    sum2 += d.squaredNorm();
    n += 3;
    EXPECT_EQ(field->surveyed.markers[i].sigma_mm, 2.0);
    EXPECT_EQ(field->surveyed.markers[i].code, field->truth.markers[i].code);
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), 2.0, 0.15);
  // The surveyed field is a valid field.csv.
  const auto parsed = ParseField(FormatField(field->surveyed), "field.csv");
  ASSERT_TRUE(parsed.ok()) << parsed.error();
  EXPECT_EQ(parsed->markers.size(), field->truth.markers.size());
  EXPECT_EQ(parsed->coded_radius_mm, 50.0);
}

TEST(FieldGenerator, RejectsBadOptionsWithOneLine) {
  FieldOptions o;
  o.num_coded = 65;
  const auto field = MakeField(o, 1);
  ASSERT_FALSE(field.ok());
  EXPECT_NE(field.error().find("num_coded"), std::string::npos);
  o = FieldOptions{};
  o.walls = {{200, 90}, {100, 90}};
  EXPECT_FALSE(MakeField(o, 1).ok());
}

TEST(RigGenerator, DefaultRingHasEightCamerasFortyFiveDegreesApart) {
  const auto rig = MakeRig(RigOptions{}, 4);
  ASSERT_TRUE(rig.ok()) << rig.error();
  ASSERT_EQ(rig->cameras.size(), 8u);
  EXPECT_TRUE(rig->cameras[0].master_from_cam.rotation.isIdentity(0.0));
  EXPECT_TRUE(rig->cameras[0].master_from_cam.translation.isZero(0.0));
  for (size_t i = 0; i < 8; ++i) {
    const SimCamera& c = rig->cameras[i];
    EXPECT_EQ(c.geometry.width, 1920);
    EXPECT_EQ(c.geometry.height, 1080);
    EXPECT_EQ(c.geometry.pixel_size_mm, 0.0025);
    const double hfov = 2.0 * std::atan(0.5 * 1920 * 0.0025 / c.interior[kF]) * 180.0 / M_PI;
    EXPECT_NEAR(hfov, 60.0, 2.0);
    EXPECT_LT(c.interior[kK1], 0.0);  // barrel
    EXPECT_TRUE((c.master_from_cam * c.cam_from_master).rotation.isIdentity(1e-12));
    // Viewing directions (-z) of neighbours 45° apart, up to mounting error.
    const SimCamera& next = rig->cameras[(i + 1) % 8];
    const Eigen::Vector3d a = -c.body_from_cam.rotation.col(2);
    const Eigen::Vector3d b = -next.body_from_cam.rotation.col(2);
    const Eigen::Vector2d ah = a.head<2>().normalized(), bh = b.head<2>().normalized();
    EXPECT_NEAR(std::acos(ah.dot(bh)) * 180.0 / M_PI, 45.0, 3.0);
    EXPECT_NEAR(c.body_from_cam.translation.head<2>().norm(), 120.0, 5.0);
  }
  EXPECT_NE(rig->cameras[1].interior[kF], rig->cameras[2].interior[kF]);
}

TEST(RigGenerator, LayoutFromAFile) {
  const auto layout = ParseLayout(
      "# two cameras, stereo\nx_mm,y_mm,z_mm,heading_deg,tilt_deg\n0,0,0,90,0\n200,0,0,90,0\n",
      "rig.csv");
  ASSERT_TRUE(layout.ok()) << layout.error();
  RigOptions o;
  o.layout = *layout;
  o.mounting_sigma_deg = 0.0;
  o.mounting_sigma_mm = 0.0;
  const auto rig = MakeRig(o, 1);
  ASSERT_TRUE(rig.ok());
  ASSERT_EQ(rig->cameras.size(), 2u);
  // Both look along +Y with x to the right (+X): the slave sits 200 mm along
  // the master's x axis.
  EXPECT_NEAR((rig->cameras[1].master_from_cam.translation - Eigen::Vector3d(200, 0, 0)).norm(),
              0.0, 1e-9);
  EXPECT_TRUE(rig->cameras[1].master_from_cam.rotation.isIdentity(1e-12));

  const auto bad = ParseLayout("x_mm,y_mm,z_mm,heading_deg,tilt_deg\n0,0,zero,0,0\n", "rig.csv");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error(), "rig.csv:2: 'z_mm' is not a number: 'zero'");
  const auto no_header = ParseLayout("x_mm,y_mm\n", "rig.csv");
  ASSERT_FALSE(no_header.ok());
  EXPECT_EQ(no_header.error(), "rig.csv:1: header lacks the column 'z_mm'");
}

TEST(NetworkGenerator, BatchesOfStationsWithFourHeadings) {
  const auto scene = MakeSyntheticScene(SmallSceneOptions());
  ASSERT_TRUE(scene.ok()) << scene.error();
  ASSERT_EQ(scene->batches.size(), 2u);
  EXPECT_EQ(scene->batches[0].name, "s1");
  for (const SimBatch& b : scene->batches) {
    EXPECT_GE(b.epochs.size(), 12u);
    EXPECT_LE(b.epochs.size(), 16u);
    EXPECT_EQ(b.epochs.size() % 4, 0u);
    for (size_t e = 0; e < b.epochs.size(); ++e) {
      EXPECT_EQ(b.epochs[e].heading, static_cast<int>(e % 4));
      const double distance = 2600.0 - b.epochs[e].world_from_master.translation.y();
      EXPECT_GT(distance, 1900.0);
      EXPECT_LT(distance, 3300.0);
    }
    EXPECT_LT(b.epochs[0].id, b.epochs[1].id);
  }
}

TEST(SyntheticScene, ObservationsAreTheProjectionsOfVisibleMarkers) {
  const auto scene = MakeSyntheticScene(SmallSceneOptions());
  ASSERT_TRUE(scene.ok());
  std::vector<size_t> per_camera(scene->rig.cameras.size(), 0);
  for (size_t b = 0; b < scene->batches.size(); ++b) {
    for (size_t e = 0; e < scene->batches[b].epochs.size(); ++e) {
      for (size_t c = 0; c < scene->rig.cameras.size(); ++c) {
        const SimCamera& cam = scene->rig.cameras[c];
        const Rigid3d world_from_cam = scene->WorldFromCam(b, e, c);
        // eq. 3 of the spec: world_from_cam = world_from_master * master_from_cam.
        const Rigid3d expected =
            WorldFromCam(scene->batches[b].epochs[e].world_from_master, cam.master_from_cam);
        EXPECT_NEAR((expected.translation - world_from_cam.translation).norm(), 0.0, 1e-9);
        for (const TrueImagePoint& p : scene->observations[b][e][c]) {
          const FieldMarker& m = scene->field.truth.markers[static_cast<size_t>(p.marker)];
          EXPECT_EQ(m.code, p.code);
          EXPECT_EQ(m.internal, p.internal);
          EXPECT_GE(p.pixel.x(), 4.0);
          EXPECT_LE(p.pixel.x(), 1915.0);
          EXPECT_GE(p.pixel.y(), 4.0);
          EXPECT_LE(p.pixel.y(), 1075.0);
          // Back through the model: the pixel's ray passes through the marker.
          double x, y;
          ImagePlaneFromPixel(cam.geometry, p.pixel.x(), p.pixel.y(), &x, &y);
          const Eigen::Vector3d ray =
              world_from_cam.rotation * RayFromMeasured(cam.interior.data(), x, y);
          const Eigen::Vector3d to_marker = (*m.position - world_from_cam.translation).normalized();
          EXPECT_NEAR((ray - to_marker).norm(), 0.0, 1e-8);
          EXPECT_GT(m.normal->dot(world_from_cam.translation - *m.position), 0.0);
        }
        per_camera[c] += scene->observations[b][e][c].size();
      }
    }
  }
  // Every camera sees the field at some headings.
  for (size_t c = 0; c < per_camera.size(); ++c) EXPECT_GT(per_camera[c], 200u) << "camera " << c;
  EXPECT_GT(scene->NumImagePoints(), 5000u);
}

TEST(SyntheticScene, IsDeterministicFromItsSeed) {
  const auto a = MakeSyntheticScene(SmallSceneOptions());
  const auto b = MakeSyntheticScene(SmallSceneOptions());
  SceneOptions other = SmallSceneOptions();
  other.seed = 12;
  const auto c = MakeSyntheticScene(other);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  ASSERT_EQ(a->NumImagePoints(), b->NumImagePoints());
  EXPECT_EQ(a->rig.cameras[3].interior.params, b->rig.cameras[3].interior.params);
  EXPECT_EQ(FormatField(a->field.surveyed), FormatField(b->field.surveyed));
  EXPECT_EQ(a->observations[1][2][5].size(), b->observations[1][2][5].size());
  for (size_t i = 0; i < a->observations[1][2][5].size(); ++i) {
    EXPECT_EQ(a->observations[1][2][5][i].pixel, b->observations[1][2][5][i].pixel);
  }
  EXPECT_NE(a->rig.cameras[3].interior.params, c->rig.cameras[3].interior.params);
  EXPECT_NE(FormatField(a->field.surveyed), FormatField(c->field.surveyed));
}

TEST(SyntheticScene, NoisyObservationsHaveTheChosenSigma) {
  const auto scene = MakeSyntheticScene(SmallSceneOptions());
  ASSERT_TRUE(scene.ok());
  const Observations noisy = NoisyObservations(*scene, 0.5, 3);
  double sum2 = 0.0;
  size_t n = 0;
  for (size_t b = 0; b < noisy.size(); ++b) {
    for (size_t e = 0; e < noisy[b].size(); ++e) {
      for (size_t c = 0; c < noisy[b][e].size(); ++c) {
        for (size_t i = 0; i < noisy[b][e][c].size(); ++i) {
          sum2 += (noisy[b][e][c][i].pixel - scene->observations[b][e][c][i].pixel).squaredNorm();
          n += 2;
        }
      }
    }
  }
  EXPECT_NEAR(std::sqrt(sum2 / n), 0.5, 0.02);
}

TEST(SyntheticScene, AnyNumberOfCamerasFromTwo) {
  SceneOptions o = SmallSceneOptions();
  o.rig.num_cameras = 3;
  o.network.num_batches = 1;
  const auto scene = MakeSyntheticScene(o);
  ASSERT_TRUE(scene.ok());
  EXPECT_EQ(scene->rig.cameras.size(), 3u);
  EXPECT_EQ(scene->observations[0][0].size(), 3u);
  o.rig.num_cameras = 0;
  EXPECT_FALSE(MakeSyntheticScene(o).ok());
}

}  // namespace
}  // namespace rigcal
