// SPDX-License-Identifier: Apache-2.0
#include "calib/field/field.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

namespace rigcal {
namespace {

constexpr const char* kHeader = "code,kind,internal,x_mm,y_mm,z_mm,sigma_mm,nx,ny,nz,ux,uy,uz\n";

TEST(ExternalCode, FormatAndParse) {
  EXPECT_EQ(FormatExternalCode(MakeExternalCode(10, 3)), "0A03");
  EXPECT_EQ(FormatExternalCode(0xFFFF), "FFFF");
  EXPECT_EQ(ExternalCodeColumn(0x0A03), 10);
  EXPECT_EQ(ExternalCodeRow(0x0A03), 3);
  EXPECT_EQ(ParseExternalCode("0A03"), 0x0A03);
  EXPECT_EQ(ParseExternalCode("0a03"), 0x0A03);
  EXPECT_FALSE(ParseExternalCode("A03"));
  EXPECT_FALSE(ParseExternalCode("0A03F"));
  EXPECT_FALSE(ParseExternalCode("0G03"));
  EXPECT_FALSE(ParseExternalCode(""));
}

TEST(FieldFile, ParsesAGoodFile) {
  const std::string text = std::string(
                               "# a small field\n"
                               "# pitch_mm=100\n"
                               "# coded_radius_mm=25\n"
                               "# common_side_mm=40\n"
                               "# surveyed_by=someone\n") +
                           kHeader +
                           "0101,coded,17,,,,,0,0,1,1,0,0\n"
                           "0102,common,,0,100,0,0.05,0,0,1,1,0,0\n"
                           "\n"
                           "0A03,common,,1000.5,300,-2.25,,,,,,,\n"
                           "0204,coded,63,200,400,0,,,,,,,\n";
  const auto field = ParseField(text, "field.csv");
  ASSERT_TRUE(field.ok()) << field.error();
  ASSERT_EQ(field->markers.size(), 4u);
  EXPECT_EQ(field->pitch_mm, 100.0);
  EXPECT_EQ(field->coded_radius_mm, 25.0);
  EXPECT_EQ(field->common_side_mm, 40.0);
  const FieldMarker* coded = field->FindByInternal(17);
  ASSERT_NE(coded, nullptr);
  EXPECT_EQ(coded->code, 0x0101);
  EXPECT_EQ(coded->kind, MarkerKind::kCoded);
  EXPECT_FALSE(coded->position);
  ASSERT_TRUE(coded->normal);
  EXPECT_EQ(*coded->normal, Eigen::Vector3d(0, 0, 1));
  const FieldMarker* common = field->FindByCode(0x0A03);
  ASSERT_NE(common, nullptr);
  EXPECT_EQ(*common->position, Eigen::Vector3d(1000.5, 300, -2.25));
  EXPECT_FALSE(common->sigma_mm);
  EXPECT_EQ(field->FindByCode(0x0102)->sigma_mm, 0.05);
  EXPECT_TRUE(field->FindByInternal(63)->position);
  EXPECT_EQ(field->FindByCode(0x7777), nullptr);
}

TEST(FieldFile, ColumnsInAnyOrderUnknownOnesIgnoredCrlfAndBom) {
  const std::string text =
      "\xEF\xBB\xBF"
      "z_mm,note,kind,y_mm,code,x_mm,internal\r\n"
      "3,\"hello, world\",common,2,0101,1,\r\n"
      ",x,coded,,0202,,5\r\n";
  const auto field = ParseField(text, "f.csv");
  ASSERT_TRUE(field.ok()) << field.error();
  EXPECT_EQ(*field->FindByCode(0x0101)->position, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(field->FindByCode(0x0202)->internal, 5);
}

TEST(FieldFile, WriteThenReadRoundTrips) {
  Field field;
  field.pitch_mm = 120.0;
  field.coded_radius_mm = 30.0;
  field.common_side_mm = 48.0;
  FieldMarker a;
  a.code = MakeExternalCode(3, 4);
  a.position = Eigen::Vector3d(0.1 + 0.2, -1.0 / 3.0, 1e-7);
  a.sigma_mm = 0.3;
  a.normal = Eigen::Vector3d(0, 1, 0);
  a.u_axis = Eigen::Vector3d(1, 0, 0);
  FieldMarker b;
  b.code = MakeExternalCode(4, 4);
  b.kind = MarkerKind::kCoded;
  b.internal = 42;
  field.markers = {a, b};
  field.Reindex();

  const auto dir = std::filesystem::temp_directory_path() / "rigcal_field_roundtrip";
  std::filesystem::create_directories(dir);
  ASSERT_TRUE(WriteFieldFile(dir / "field.csv", field).ok());
  const auto back = ReadFieldFile(dir / "field.csv");
  ASSERT_TRUE(back.ok()) << back.error();
  ASSERT_EQ(back->markers.size(), 2u);
  EXPECT_EQ(back->pitch_mm, 120.0);
  EXPECT_EQ(*back->markers[0].position, *a.position);  // exact: shortest round-trip digits
  EXPECT_EQ(back->markers[0].sigma_mm, 0.3);
  EXPECT_EQ(*back->markers[0].u_axis, *a.u_axis);
  EXPECT_EQ(back->FindByInternal(42)->code, b.code);
  EXPECT_FALSE(back->FindByInternal(42)->position);
  std::filesystem::remove_all(dir);
}

constexpr const char* kPlaneHeader = "code,kind,internal,plane,u_mm,v_mm,sigma_mm,sigma_n_mm\n";

TEST(UnsurveyedField, PlaneRowsFreeCodedMarkersAndDistances) {
  const std::string text = std::string(
                               "# pitch_mm=200\n"
                               "# distance=0101,6401,1000.25,0.05\n") +
                           kPlaneHeader +
                           "0101,coded,3,north,0,0,2,1\n"
                           "0102,common,,north,0,200,2,\n"
                           "0A01,common,,east,10.5,-3,0.1,0.2\n"
                           "6401,coded,9,,,,,\n"
                           "# distance= 0102 , 0A01 , 500 , 1\n";
  const auto field = ParseField(text, "field.csv");
  ASSERT_TRUE(field.ok()) << field.error();
  EXPECT_FALSE(field->surveyed());
  EXPECT_EQ(field->planes, (std::vector<std::string>{"north", "east"}));
  const FieldMarker& coded = *field->FindByCode(0x0101);
  ASSERT_TRUE(coded.on_plane);
  EXPECT_EQ(coded.on_plane->plane, 0u);
  EXPECT_EQ(coded.on_plane->uv_mm, Eigen::Vector2d(0, 0));
  EXPECT_EQ(coded.on_plane->sigma_mm, 2.0);
  EXPECT_EQ(coded.on_plane->sigma_n_mm, 1.0);
  EXPECT_FALSE(coded.sigma_mm);  // the survey's sigma: there is none
  EXPECT_FALSE(coded.position);
  EXPECT_EQ(field->FindByCode(0x0102)->on_plane->sigma_n_mm, 2.0);  // default: sigma_mm
  const FieldMarker& east = *field->FindByCode(0x0A01);
  EXPECT_EQ(east.on_plane->plane, 1u);
  EXPECT_EQ(east.on_plane->uv_mm, Eigen::Vector2d(10.5, -3));
  EXPECT_TRUE(field->FindByCode(0x6401)->free());
  EXPECT_FALSE(east.free());
  ASSERT_EQ(field->distances.size(), 2u);
  EXPECT_EQ(field->distances[0].a, 0x0101);
  EXPECT_EQ(field->distances[0].b, 0x6401);
  EXPECT_EQ(field->distances[0].length_mm, 1000.25);
  EXPECT_EQ(field->distances[0].sigma_mm, 0.05);
  EXPECT_EQ(field->distances[1].a, 0x0102);  // a code of a row above the line
  const Status refused = RequireSurveyed(*field, "field.csv", "not yet");
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error(), "field.csv: unsurveyed field (3 plane rows on 2 planes): not yet");
}

TEST(UnsurveyedField, SurveyedAndPlaneRowsMixed) {
  const auto field = ParseField(
      "code,kind,internal,x_mm,y_mm,z_mm,sigma_mm,plane,u_mm,v_mm\n"
      "0101,common,,1,2,3,0.3,,,\n"
      "0201,common,,,,,3,wall,100,0\n"
      "0301,coded,4,,,,,,,\n",
      "mixed.csv");
  ASSERT_TRUE(field.ok()) << field.error();
  EXPECT_FALSE(field->surveyed());
  EXPECT_EQ(field->FindByCode(0x0101)->sigma_mm, 0.3);
  EXPECT_FALSE(field->FindByCode(0x0101)->on_plane);
  EXPECT_EQ(field->FindByCode(0x0201)->on_plane->sigma_mm, 3.0);
}

TEST(UnsurveyedField, SurveyedFieldIsSurveyedAndWrittenAsBefore) {
  const std::string text = std::string("# rigcal field file (rigcal.field/1)\n") + kHeader +
                           "0101,coded,17,,,,,0,0,1,1,0,0\n"
                           "0102,common,,0,100,0,0.05,0,0,1,1,0,0\n";
  const auto field = ParseField(text, "field.csv");
  ASSERT_TRUE(field.ok()) << field.error();
  EXPECT_TRUE(field->surveyed());
  EXPECT_TRUE(field->planes.empty());
  EXPECT_TRUE(RequireSurveyed(*field, "field.csv", "x").ok());
  EXPECT_EQ(FormatField(*field), text);  // byte for byte
}

TEST(UnsurveyedField, WriteThenReadRoundTrips) {
  const std::string text =
      std::string("# coded_radius_mm=25\n# distance=0101,6401,1000.25,0.05\n") +
      "code,kind,internal,plane,u_mm,v_mm,sigma_mm,sigma_n_mm,x_mm,y_mm,z_mm\n"
      "0101,coded,3,\"wall, north\",0.1,0.2,2,1,,,\n"
      "0102,common,,\" floor \",-1e-7,200,0.5,,,,\n"
      "0103,common,,x,1,2,0.5,,,,\n"
      "0201,common,,,,,0.3,,7,8,9\n"
      "6401,coded,9,,,,,,,,\n";
  const auto field = ParseField(text, "f.csv");
  ASSERT_TRUE(field.ok()) << field.error();
  const std::string written = FormatField(*field);
  const auto back = ParseField(written, "again.csv");
  ASSERT_TRUE(back.ok()) << back.error() << "\n" << written;
  EXPECT_EQ(back->planes, (std::vector<std::string>{"wall, north", " floor ", "x"}));
  ASSERT_EQ(back->markers.size(), field->markers.size());
  for (size_t i = 0; i < field->markers.size(); ++i) {
    const FieldMarker &a = field->markers[i], &b = back->markers[i];
    EXPECT_EQ(a.code, b.code);
    EXPECT_EQ(a.position, b.position);
    EXPECT_EQ(a.sigma_mm, b.sigma_mm);
    ASSERT_EQ(a.on_plane.has_value(), b.on_plane.has_value());
    if (!a.on_plane) continue;
    EXPECT_EQ(a.on_plane->plane, b.on_plane->plane);
    EXPECT_EQ(a.on_plane->uv_mm, b.on_plane->uv_mm);  // exact: shortest round-trip digits
    EXPECT_EQ(a.on_plane->sigma_mm, b.on_plane->sigma_mm);
    EXPECT_EQ(a.on_plane->sigma_n_mm, b.on_plane->sigma_n_mm);
  }
  ASSERT_EQ(back->distances.size(), 1u);
  EXPECT_EQ(back->distances[0].length_mm, 1000.25);
  EXPECT_EQ(FormatField(*back), written);
}

// Every rule of docs/formats.md: the file is rejected with one line that names
// the file, the line and the problem.
struct BadFile {
  const char* name;
  std::string text;
  std::string expected_location;  // "bad.csv:<line>:" or "bad.csv:"
  std::string expected_problem;
};

class FieldFileRule : public ::testing::TestWithParam<BadFile> {};

TEST_P(FieldFileRule, RejectedWithOneLineNamingFileLineAndProblem) {
  const BadFile& bad = GetParam();
  const auto field = ParseField(bad.text, "bad.csv");
  ASSERT_FALSE(field.ok()) << bad.name;
  const std::string& message = field.error();
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  EXPECT_EQ(message.rfind(bad.expected_location, 0), 0u) << message;
  EXPECT_NE(message.find(bad.expected_problem), std::string::npos) << message;
  EXPECT_LT(message.size(), 200u) << message;
}

INSTANTIATE_TEST_SUITE_P(
    Rules, FieldFileRule,
    ::testing::Values(
        BadFile{"Empty", "", "bad.csv:", "no header"},
        BadFile{"OnlyComments", "# pitch_mm=100\n# nothing else\n", "bad.csv:", "no header"},
        BadFile{"NoMarkers", kHeader, "bad.csv:", "no markers"},
        BadFile{"MissingCodeColumn", "kind,x_mm,y_mm,z_mm\ncommon,0,0,0\n",
                "bad.csv:1:", "required column 'code'"},
        BadFile{"MissingKindColumn", "code,x_mm,y_mm,z_mm\n0101,0,0,0\n",
                "bad.csv:1:", "required column 'kind'"},
        BadFile{"DuplicateColumn", "code,kind,x_mm,x_mm,y_mm,z_mm\n", "bad.csv:1:", "'x_mm' twice"},
        BadFile{"WrongFieldCount", std::string(kHeader) + "0101,common,,1,2,3\n",
                "bad.csv:2:", "6 fields, but the header has 13"},
        BadFile{"UnterminatedQuote", "code,kind,x_mm,y_mm,z_mm\n\"0101,common,1,2,3\n",
                "bad.csv:2:", "unterminated quote"},
        BadFile{"CodeNotHex", "code,kind,x_mm,y_mm,z_mm\n01G1,common,1,2,3\n",
                "bad.csv:2:", "code '01G1' is not four hex digits"},
        BadFile{"CodeTooShort", "code,kind,x_mm,y_mm,z_mm\n101,common,1,2,3\n",
                "bad.csv:2:", "code '101'"},
        BadFile{"UnknownKind", "code,kind,x_mm,y_mm,z_mm\n0101,special,1,2,3\n",
                "bad.csv:2:", "kind 'special' is neither"},
        BadFile{"CodedWithoutInternal", "code,kind,internal\n0101,coded,\n",
                "bad.csv:2:", "coded marker 0101 has no internal code"},
        BadFile{"CodedWithoutInternalColumn", "code,kind\n0101,coded\n",
                "bad.csv:2:", "no internal code"},
        BadFile{"InternalOutOfRange", "code,kind,internal\n0101,coded,64\n",
                "bad.csv:2:", "internal code '64' is not an integer in 0-63"},
        BadFile{"InternalNegative", "code,kind,internal\n0101,coded,-1\n",
                "bad.csv:2:", "internal code '-1'"},
        BadFile{"InternalNotAnInteger", "code,kind,internal\n0101,coded,2.5\n",
                "bad.csv:2:", "internal code '2.5'"},
        BadFile{"CommonWithoutCoordinates", "code,kind,x_mm,y_mm,z_mm\n0101,common,,,\n",
                "bad.csv:2:", "common marker 0101 has no x_mm, y_mm, z_mm"},
        BadFile{"CommonWithoutCoordinateColumns", "code,kind\n0101,common\n",
                "bad.csv:2:", "has no x_mm"},
        BadFile{"PartialCoordinates", "code,kind,x_mm,y_mm,z_mm\n0101,common,1,,3\n",
                "bad.csv:2:", "x_mm, y_mm, z_mm must be given together"},
        BadFile{"CoordinateNotANumber", "code,kind,x_mm,y_mm,z_mm\n0101,common,1,abc,3\n",
                "bad.csv:2:", "y_mm 'abc' is not a number"},
        BadFile{"CoordinateTrailingGarbage", "code,kind,x_mm,y_mm,z_mm\n0101,common,1,2mm,3\n",
                "bad.csv:2:", "y_mm '2mm'"},
        BadFile{"CoordinateNotFinite", "code,kind,x_mm,y_mm,z_mm\n0101,common,1,2,inf\n",
                "bad.csv:2:", "z_mm 'inf'"},
        BadFile{"SigmaNotPositive", "code,kind,x_mm,y_mm,z_mm,sigma_mm\n0101,common,1,2,3,0\n",
                "bad.csv:2:", "sigma_mm '0' is not a positive number"},
        BadFile{"ControlBytesAreEscaped", "code,kind\n\x1b[2J,common\n",
                "bad.csv:2:", "code '\\x1b[2J' is not four hex digits"},
        BadFile{"SigmaTiny", "code,kind,x_mm,y_mm,z_mm,sigma_mm\n0101,common,1,2,3,1e-300\n",
                "bad.csv:2:", "sigma_mm 1e-300 is outside the plausible 1e-06-1000 mm"},
        BadFile{"SigmaDenormal", "code,kind,x_mm,y_mm,z_mm,sigma_mm\n0101,common,1,2,3,4.9e-324\n",
                "bad.csv:2:", "sigma_mm 4.9e-324 is outside"},
        BadFile{"SigmaHuge", "code,kind,x_mm,y_mm,z_mm,sigma_mm\n0101,common,1,2,3,1e9\n",
                "bad.csv:2:", "sigma_mm 1e9 is outside"},
        BadFile{"SigmaNotANumber", "code,kind,x_mm,y_mm,z_mm,sigma_mm\n0101,common,1,2,3,x\n",
                "bad.csv:2:", "sigma_mm 'x'"},
        BadFile{"NormalNotUnit", "code,kind,x_mm,y_mm,z_mm,nx,ny,nz\n0101,common,1,2,3,0,0,2\n",
                "bad.csv:2:", "normal (nx, ny, nz) has length 2"},
        BadFile{"NormalPartial", "code,kind,x_mm,y_mm,z_mm,nx,ny,nz\n0101,common,1,2,3,0,,1\n",
                "bad.csv:2:", "nx, ny, nz must be given together"},
        BadFile{"UAxisNotUnit", "code,kind,x_mm,y_mm,z_mm,ux,uy,uz\n0101,common,1,2,3,0.5,0,0\n",
                "bad.csv:2:", "u axis (ux, uy, uz) has length 0.5"},
        BadFile{"UAxisNotPerpendicular",
                "code,kind,x_mm,y_mm,z_mm,nx,ny,nz,ux,uy,uz\n0101,common,1,2,3,0,0,1,0,0.6,0.8\n",
                "bad.csv:2:", "not perpendicular to the normal"},
        BadFile{
            "DuplicateCode",
            "code,kind,x_mm,y_mm,z_mm\n0101,common,1,2,3\n0102,common,1,2,3\n0101,common,4,5,6\n",
            "bad.csv:4:", "code 0101 repeats the marker of line 2"},
        BadFile{"DuplicateCodeDifferentCase",
                "code,kind,x_mm,y_mm,z_mm\n0A01,common,1,2,3\n0a01,common,4,5,6\n",
                "bad.csv:3:", "code 0A01 repeats"},
        BadFile{"DuplicateInternal", "code,kind,internal\n0101,coded,7\n0102,coded,7\n",
                "bad.csv:3:", "internal code 7 repeats the coded marker of line 2"},
        // Issue 29, 7: a coordinate typo of kilometres stretched every
        // resection that held the marker; it is refused, naming it.
        BadFile{"CoordinateFarFromTheOthers",
                "code,kind,x_mm,y_mm,z_mm\n0101,common,0,0,0\n0102,common,250,0,0\n"
                "0103,common,0,250,0\n0104,common,250,250,0\n0105,common,1e7,250,0\n",
                "bad.csv:6:",
                "marker 0105 at (1e+07, 250, 0) mm lies 1e+04 m from the centre of the surveyed "
                "markers, more than 1000 times their median distance from it (0.25 m)"},
        // Issue 29, 10: a value of 100,000 characters is not echoed whole.
        BadFile{"HugeCodeIsShortened", "code,kind\n" + std::string(100000, '9') + ",common\n",
                "bad.csv:2:", "code '" + std::string(40, '9') + "...' is not four hex digits"},
        BadFile{"HugeKindIsShortened", "code,kind\n0101," + std::string(100000, 'x') + "\n",
                "bad.csv:2:", "kind '" + std::string(40, 'x') + "...' is neither"},
        BadFile{"PitchNotANumber", std::string("# pitch_mm=ten\n") + kHeader,
                "bad.csv:1:", "pitch_mm 'ten' is not a positive number"},
        BadFile{"RadiusNotPositive", std::string("# x\n# coded_radius_mm=-3\n") + kHeader,
                "bad.csv:2:", "coded_radius_mm '-3'"},
        BadFile{"SideEmpty", std::string("# common_side_mm=\n") + kHeader,
                "bad.csv:1:", "common_side_mm ''"},
        // Unsurveyed fields: plane rows, free coded markers, distances.
        BadFile{
            "CommonWithNeitherSurveyNorPlane", std::string(kPlaneHeader) + "0101,common,,,,,,\n",
            "bad.csv:2:", "common marker 0101 has no x_mm, y_mm, z_mm and no plane, u_mm, v_mm"},
        BadFile{"PlaneWithoutUV", std::string(kPlaneHeader) + "0101,common,,wall,,,1,\n",
                "bad.csv:2:", "plane, u_mm, v_mm must be given together"},
        BadFile{"UVWithoutPlane", std::string(kPlaneHeader) + "0101,common,,,1,2,1,\n",
                "bad.csv:2:", "plane, u_mm, v_mm must be given together"},
        BadFile{"PlaneRowWithXyz",
                "code,kind,x_mm,y_mm,z_mm,plane,u_mm,v_mm,sigma_mm\n0101,common,1,2,3,wall,0,0,1\n",
                "bad.csv:2:", "both surveyed (x_mm, y_mm, z_mm) and on plane 'wall'"},
        BadFile{"PlaneUNotANumber", std::string(kPlaneHeader) + "0101,common,,wall,abc,0,1,\n",
                "bad.csv:2:", "u_mm 'abc' is not a number"},
        BadFile{"PlaneVNotFinite", std::string(kPlaneHeader) + "0101,common,,wall,0,nan,1,\n",
                "bad.csv:2:", "v_mm 'nan' is not a number"},
        BadFile{"PlaneRowWithoutSigma", std::string(kPlaneHeader) + "0101,common,,wall,0,0,,\n",
                "bad.csv:2:", "plane row without sigma_mm"},
        BadFile{"PlaneSigmaNotPositive", std::string(kPlaneHeader) + "0101,common,,wall,0,0,-1,\n",
                "bad.csv:2:", "sigma_mm '-1' is not a positive number"},
        BadFile{"PlaneSigmaNotFinite", std::string(kPlaneHeader) + "0101,common,,wall,0,0,inf,\n",
                "bad.csv:2:", "sigma_mm 'inf' is not a positive number"},
        BadFile{"SigmaNNotPositive", std::string(kPlaneHeader) + "0101,common,,wall,0,0,1,0\n",
                "bad.csv:2:", "sigma_n_mm '0' is not a positive number"},
        BadFile{"SigmaNNotFinite", std::string(kPlaneHeader) + "0101,common,,wall,0,0,1,-inf\n",
                "bad.csv:2:", "sigma_n_mm '-inf'"},
        BadFile{"SigmaNHuge", std::string(kPlaneHeader) + "0101,common,,wall,0,0,1,1e6\n",
                "bad.csv:2:", "sigma_n_mm 1e6 is outside"},
        BadFile{"SigmaNWithoutPlane", "code,kind,x_mm,y_mm,z_mm,sigma_n_mm\n0101,common,1,2,3,1\n",
                "bad.csv:2:", "sigma_n_mm is only for plane rows"},
        BadFile{"OnlyFreeCodedMarkers",
                "# distance=0101,0102,100,0.1\ncode,kind,internal\n0101,coded,1\n0102,coded,2\n",
                "bad.csv:", "no surveyed row (x_mm, y_mm, z_mm) and no plane row"},
        BadFile{
            "DistanceNamesUnknownCode",
            std::string(kPlaneHeader) + "0101,common,,wall,0,0,1,\n# distance=0101,0B07,100,1\n",
            "bad.csv:3:", "distance: marker 0B07 is not in the field"},
        BadFile{"DistanceNamesACodeTwice",
                std::string("# distance=0101,0101,100,1\n") + kPlaneHeader +
                    "0101,common,,wall,0,0,1,\n",
                "bad.csv:1:", "distance: names marker 0101 twice"},
        BadFile{"DistanceTooFewParts", std::string("# distance=0101,0102,100\n") + kPlaneHeader,
                "bad.csv:1:", "distance '0101,0102,100' is not CODE_A,CODE_B,LENGTH_MM,SIGMA_MM"},
        BadFile{"DistanceCodeNotHex", std::string("# distance=01,0102,100,1\n") + kPlaneHeader,
                "bad.csv:1:", "distance: code '01' is not four hex digits"},
        BadFile{"DistanceLengthZero", std::string("# distance=0101,0102,0,1\n") + kPlaneHeader,
                "bad.csv:1:", "distance 0101-0102: length '0' is not a positive number"},
        BadFile{"DistanceLengthNotFinite",
                std::string("# distance=0101,0102,inf,1\n") + kPlaneHeader,
                "bad.csv:1:", "length 'inf'"},
        BadFile{"DistanceSigmaNegative",
                std::string("# distance=0101,0102,100,-0.1\n") + kPlaneHeader,
                "bad.csv:1:", "distance 0101-0102: sigma '-0.1' is not a positive number"},
        BadFile{"DistanceSigmaTiny",
                std::string("# distance=0101,0102,100,1e-300\n") + kPlaneHeader,
                "bad.csv:1:", "sigma 1e-300 is outside the plausible"},
        BadFile{
            "LongValuesAreCut",
            std::string(kPlaneHeader) + "0101,common,,wall," + std::string(5000, '7') + "x,0,1,\n",
            "bad.csv:2:", "u_mm '7777777777777777777777777777777777777777...' is not"}),
    [](const ::testing::TestParamInfo<BadFile>& param_info) {
      return std::string(param_info.param.name);
    });

TEST(FieldFile, UnreadableFileIsNamed) {
  const auto field = ReadFieldFile("/nonexistent/dir/field.csv");
  ASSERT_FALSE(field.ok());
  EXPECT_EQ(field.error().rfind("/nonexistent/dir/field.csv: cannot open", 0), 0u) << field.error();
}

TEST(FieldFile, ReadErrorsNameThePathGiven) {
  const auto dir = std::filesystem::temp_directory_path() / "rigcal_field_bad";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "broken.csv") << "code,kind,x_mm,y_mm,z_mm\n# comment\n0101,common,1,2\n";
  const auto field = ReadFieldFile(dir / "broken.csv");
  ASSERT_FALSE(field.ok());
  EXPECT_EQ(field.error().rfind((dir / "broken.csv").string() + ":3:", 0), 0u) << field.error();
  std::filesystem::remove_all(dir);
}

}  // namespace
// One point a kilometre off moves neither the median point nor the median
// distance; its own distance says how far it lies.
TEST(SpreadAroundMedian, OneFarPointMovesNeitherCentreNorTypicalDistance) {
  std::vector<Eigen::Vector3d> points = {{0, 0, 0},   {10, 0, 0}, {0, 10, 0},
                                         {10, 10, 0}, {5, 5, 0},  {1e6, 0, 0}};
  const PointSpread all = SpreadAroundMedian(points);
  EXPECT_NEAR(all.centre.x(), 10.0, 1e-12);  // the upper median of six
  EXPECT_NEAR(all.centre.y(), 5.0, 1e-12);
  ASSERT_EQ(all.distance.size(), points.size());
  EXPECT_NEAR(all.distance[5], std::hypot(1e6 - 10.0, 5.0), 1e-6);
  EXPECT_LT(all.typical, 12.0);
  const std::vector<size_t> use = {4, 0, 3};
  const PointSpread some = SpreadAroundMedian(points, &use);
  EXPECT_EQ(some.centre, Eigen::Vector3d(5, 5, 0));
  ASSERT_EQ(some.distance.size(), 3u);
  EXPECT_NEAR(some.distance[0], 0.0, 1e-12);
  EXPECT_NEAR(some.typical, std::sqrt(50.0), 1e-12);
  EXPECT_EQ(SpreadAroundMedian({}).distance.size(), 0u);
}

}  // namespace rigcal
