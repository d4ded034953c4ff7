// SPDX-License-Identifier: Apache-2.0
#include "calib/field/field_layout.h"

#include <gtest/gtest.h>

#include <set>

namespace rigcal {
namespace {

FieldLayout TwoWalls() {
  FieldLayout layout;
  layout.planes = {{"north", 8, 5, 200.0, 0, 0, {}}, {"east", 4, 4, 250.0, 10, 0, {}}};
  layout.sigma_mm = 3.0;
  layout.sigma_n_mm = 1.5;
  layout.coded_every = 4;
  return layout;
}

TEST(FieldLayout, PlaneRowsAtTheirGridPositionsWithUniqueCodes) {
  const auto field = LayOutField(TwoWalls());
  ASSERT_TRUE(field.ok()) << field.error();
  EXPECT_EQ(field->planes, (std::vector<std::string>{"north", "east"}));
  EXPECT_EQ(field->markers.size(), 8u * 5u + 4u * 4u);
  EXPECT_FALSE(field->surveyed());
  EXPECT_FALSE(field->pitch_mm);  // the planes' pitches differ
  EXPECT_EQ(field->coded_radius_mm, 40.0);
  EXPECT_EQ(field->common_side_mm, 64.0);
  std::set<uint16_t> codes;
  std::set<int> internals;
  for (const FieldMarker& m : field->markers) {
    ASSERT_TRUE(m.on_plane);
    EXPECT_TRUE(codes.insert(m.code).second);
    if (m.kind == MarkerKind::kCoded) {
      EXPECT_TRUE(internals.insert(m.internal).second);
    }
    EXPECT_EQ(m.on_plane->sigma_mm, 3.0);
    EXPECT_EQ(m.on_plane->sigma_n_mm, 1.5);
  }
  // north: columns 0, 4 x rows 0, 4 coded; east: column 10 x rows 0 (its offsets 0 only).
  EXPECT_EQ(internals.size(), 4u + 1u);
  const FieldMarker* m = field->FindByCode(MakeExternalCode(5, 3));
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(m->on_plane->plane, 0u);
  EXPECT_EQ(m->on_plane->uv_mm, Eigen::Vector2d(1000.0, 600.0));
  EXPECT_EQ(m->kind, MarkerKind::kCommon);
  const FieldMarker* first_east = field->FindByCode(MakeExternalCode(10, 0));
  ASSERT_NE(first_east, nullptr);
  EXPECT_EQ(first_east->on_plane->plane, 1u);
  EXPECT_EQ(first_east->on_plane->uv_mm, Eigen::Vector2d(0.0, 0.0));  // each plane's own origin
  EXPECT_EQ(first_east->kind, MarkerKind::kCoded);
  EXPECT_EQ(field->FindByCode(MakeExternalCode(13, 3))->on_plane->uv_mm,
            Eigen::Vector2d(750.0, 750.0));

  // What is laid out is a field file that reads back the same.
  const auto back = ParseField(FormatField(*field), "field.csv");
  ASSERT_TRUE(back.ok()) << back.error();
  EXPECT_EQ(back->markers.size(), field->markers.size());
  EXPECT_EQ(back->planes, field->planes);
}

TEST(FieldLayout, GapsListedCodedFreeMarkersAndDistances) {
  FieldLayout layout = TwoWalls();
  layout.planes[0].gaps = {{2, 3, 0, 4}};  // a door: columns 2-3, every row
  layout.coded = {MakeExternalCode(6, 2)};
  layout.free_coded = {0x6401, 0x6402};
  layout.distances = {{0x6401, 0x6402, 1000.0, 0.05}};
  const auto field = LayOutField(layout);
  ASSERT_TRUE(field.ok()) << field.error();
  EXPECT_EQ(field->markers.size(), 8u * 5u - 10u + 16u + 2u);
  EXPECT_EQ(field->FindByCode(MakeExternalCode(2, 1)), nullptr);
  EXPECT_EQ(field->FindByCode(MakeExternalCode(6, 2))->kind, MarkerKind::kCoded);
  const FieldMarker* bar = field->FindByCode(0x6402);
  ASSERT_NE(bar, nullptr);
  EXPECT_TRUE(bar->free());
  EXPECT_EQ(bar->kind, MarkerKind::kCoded);
  EXPECT_EQ(field->FindByInternal(bar->internal), bar);
  ASSERT_EQ(field->distances.size(), 1u);
  EXPECT_TRUE(ParseField(FormatField(*field), "field.csv").ok());
}

TEST(FieldLayout, SamePitchEverywhereIsTheFieldPitch) {
  FieldLayout layout = TwoWalls();
  layout.planes[1].pitch_mm = 200.0;
  const auto field = LayOutField(layout);
  ASSERT_TRUE(field.ok()) << field.error();
  EXPECT_EQ(field->pitch_mm, 200.0);
}

struct BadLayout {
  const char* name;
  void (*change)(FieldLayout*);
  const char* expected;
};

class FieldLayoutRule : public ::testing::TestWithParam<BadLayout> {};

TEST_P(FieldLayoutRule, RefusedInOneLine) {
  FieldLayout layout = TwoWalls();
  GetParam().change(&layout);
  const auto field = LayOutField(layout);
  ASSERT_FALSE(field.ok());
  EXPECT_EQ(field.error().find('\n'), std::string::npos);
  EXPECT_NE(field.error().find(GetParam().expected), std::string::npos) << field.error();
}

INSTANTIATE_TEST_SUITE_P(
    Rules, FieldLayoutRule,
    ::testing::Values(
        BadLayout{"NoPlanes", [](FieldLayout* l) { l->planes.clear(); }, "at least one plane"},
        BadLayout{"Overlapping", [](FieldLayout* l) { l->planes[1].first_column = 7; },
                  "planes 'north' and 'east' both hold grid position 0700"},
        BadLayout{"TooManyCoded",
                  [](FieldLayout* l) {
                    l->planes[0].columns = 40;
                    l->planes[0].rows = 40;
                    l->planes[1].first_column = 50;
                    l->coded_every = 2;
                  },
                  "more than 64 coded markers"},
        BadLayout{"PastColumn255", [](FieldLayout* l) { l->planes[1].first_column = 253; },
                  "do not fit external codes"},
        BadLayout{"GapOutside",
                  [](FieldLayout* l) {
                    l->planes[0].gaps = {{7, 9, 0, 0}};
                  },
                  "is not inside its columns 0-7"},
        BadLayout{"GapLeavesTooFew",
                  [](FieldLayout* l) {
                    l->planes[0].gaps = {{0, 7, 0, 4}};
                  },
                  "plane 'north' keeps 0 marker(s)"},
        BadLayout{"NameTwice", [](FieldLayout* l) { l->planes[1].name = "north"; },
                  "plane 'north' is given twice"},
        BadLayout{"PitchZero", [](FieldLayout* l) { l->planes[0].pitch_mm = 0.0; }, "pitch 0 mm"},
        BadLayout{"NoSigma", [](FieldLayout* l) { l->sigma_mm = 0.0; }, "sigma_mm must be"},
        BadLayout{"MarkersTooLarge", [](FieldLayout* l) { l->coded_radius_mm = 100.0; },
                  "do not fit a pitch of 200 mm"},
        BadLayout{"CodedOffThePlanes", [](FieldLayout* l) { l->coded = {0x6401}; },
                  "coded position 6401 is on no plane"},
        BadLayout{"FreeOnAPlane", [](FieldLayout* l) { l->free_coded = {0x0101}; },
                  "free coded marker 0101 is also a grid position of plane 'north'"},
        BadLayout{"FreeTwice",
                  [](FieldLayout* l) {
                    l->free_coded = {0x6401, 0x6401};
                  },
                  "free coded marker 6401 is given twice"},
        BadLayout{"DistanceToNothing",
                  [](FieldLayout* l) {
                    l->distances = {{0x0101, 0x6401, 100.0, 1.0}};
                  },
                  "distance 0101-6401: marker 6401 is not in the layout"}),
    [](const ::testing::TestParamInfo<BadLayout>& param_info) {
      return std::string(param_info.param.name);
    });

}  // namespace
}  // namespace rigcal
