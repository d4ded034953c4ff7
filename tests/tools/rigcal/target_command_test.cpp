// SPDX-License-Identifier: Apache-2.0
// rigcal target and rigcal field as a new user meets them: the files named
// are the files written, the planes are listed, large sheets tile, and the
// chessboard sheets are those rigcal calibrate takes; a plane packs onto a
// few sheets to cut out.

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>

#include "tests/testing/test_directory.h"
#include "tests/tools/rigcal/run_rigcal.h"
#include "util/atomic_file.h"

namespace rigcal::cli {
namespace {

namespace fs = std::filesystem;

class TargetCommand : public ::testing::Test {
 protected:
  testing::TestDirectory tmp_{"target_cli"};
  const fs::path dir_ = tmp_.path();

  // The files a run says it wrote ("  PATH  (what)" lines).
  static std::vector<fs::path> Listed(const std::string& out) {
    std::vector<fs::path> files;
    const std::regex line(R"(\n  (\S+)  \(([^)]*)\))");
    for (std::sregex_iterator it(out.begin(), out.end(), line), end; it != end; ++it) {
      files.emplace_back((*it)[1].str());
    }
    return files;
  }
  // Every regular file under dir_ (recursively), sorted.
  std::vector<fs::path> OnDisk(const fs::path& under) const {
    std::vector<fs::path> files;
    for (const auto& e : fs::recursive_directory_iterator(under)) {
      if (e.is_regular_file()) files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    return files;
  }
};

TEST_F(TargetCommand, SaysExactlyWhichFilesItWrote) {
  fs::create_directories(dir_ / "coded");
  const CliRun r = Rigcal({"target", "coded", "--internal", "0-63", "--svg",
                           (dir_ / "coded" / "coded.svg").string(), "--pdf",
                           (dir_ / "coded" / "coded.pdf").string()});
  ASSERT_EQ(r.status, 0) << r.err;
  // Two 100 mm markers per A4 page: 32 pages, one SVG each, and one PDF.
  EXPECT_NE(r.out.find("coded: 32 page(s) of 210 x 297 mm"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("wrote 33 file(s):"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("coded-32.svg  (page 32 of 32)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("coded.pdf  (32 pages)"), std::string::npos) << r.out;
  std::vector<fs::path> listed = Listed(r.out);
  std::sort(listed.begin(), listed.end());
  EXPECT_EQ(listed, OnDisk(dir_ / "coded"));
  EXPECT_FALSE(fs::exists(dir_ / "coded" / "coded.svg"));

  // One page: the name given.
  const CliRun one =
      Rigcal({"target", "coded", "--internal", "5", "--svg", (dir_ / "one.svg").string()});
  ASSERT_EQ(one.status, 0) << one.err;
  EXPECT_EQ(Listed(one.out), std::vector<fs::path>{dir_ / "one.svg"});
  EXPECT_TRUE(fs::exists(dir_ / "one.svg"));
}

TEST_F(TargetCommand, FieldListsThePlanesThatTargetPlanePrintsAndTheirTiles) {
  ASSERT_EQ(Rigcal({"simulate", "--out", (dir_ / "data").string(), "--no-images"}).status, 0);
  const std::string field = (dir_ / "data" / "field.csv").string();
  const CliRun f = Rigcal({"field", field});
  ASSERT_EQ(f.status, 0) << f.err;
  EXPECT_NE(f.out.find("4 plane(s) (rigcal target plane --plane P)"), std::string::npos) << f.out;
  for (int p = 0; p < 4; ++p) {
    EXPECT_NE(f.out.find("  plane " + std::to_string(p) + ": "), std::string::npos) << f.out;
  }
  EXPECT_NE(f.out.find("coded"), std::string::npos);

  // Plane 3 on A3 with 15 mm overlap: an index page and the tiles.
  const CliRun t = Rigcal({"target", "plane", "--field", field, "--plane", "3", "--tile", "a3",
                           "--overlap-mm", "15", "--pdf", (dir_ / "plane3.pdf").string(), "--svg",
                           (dir_ / "tiles" / "plane3.svg").string()});
  ASSERT_EQ(t.status, 0) << t.err;
  const std::regex summary(
      R"(plane 3 of field.csv: (\d+) x (\d+) mm at true size, tiled onto (\d+) tile\(s\) \((\d+) x (\d+)\) of (\d+) x (\d+) mm, 15 mm overlap, after an index page: (\d+) pages)");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(t.out, m, summary)) << t.out;
  const int tiles = std::stoi(m[3]), columns = std::stoi(m[4]), rows = std::stoi(m[5]);
  EXPECT_EQ(tiles, columns * rows);
  EXPECT_GT(tiles, 1);
  EXPECT_EQ(std::stoi(m[8]), tiles + 1);
  const std::string pdf = *ReadFile(dir_ / "plane3.pdf");
  EXPECT_NE(pdf.find("/Count " + std::to_string(tiles + 1)), std::string::npos);
  EXPECT_EQ(OnDisk(dir_ / "tiles").size(), static_cast<size_t>(tiles + 1));
  const std::string index = *ReadFile(dir_ / "tiles" / "plane3-1.svg");
  EXPECT_NE(index.find(">A1</text>"), std::string::npos);
  EXPECT_NE(ReadFile(dir_ / "tiles" / "plane3-2.svg")->find("tile A1 (row 1 of"),
            std::string::npos);

  // A roll.
  const CliRun roll = Rigcal({"target", "plane", "--field", field, "--plane", "1", "--tile",
                              "roll:914", "--pdf", (dir_ / "roll.pdf").string()});
  ASSERT_EQ(roll.status, 0) << roll.err;
  EXPECT_NE(roll.out.find("strip(s)"), std::string::npos) << roll.out;

  EXPECT_EQ(Rigcal({"target", "coded", "--tile", "a4", "--svg", "x.svg"}).status, kExitUsage);
  EXPECT_EQ(Rigcal({"target", "plane", "--field", field, "--tile", "a5", "--svg", "x.svg"}).status,
            kExitUsage);
}

TEST_F(TargetCommand, PlanePackPutsAWallOnAFewSheetsToCutOut) {
  const std::string field = (dir_ / "room.csv").string();
  const CliRun layout = Rigcal({"field", "layout", "--plane", "north:12x8:200", "--coded-every",
                                "3", "--sigma-mm", "3", "--out", field});
  ASSERT_EQ(layout.status, 0) << layout.err;
  const CliRun r =
      Rigcal({"target", "plane", "--field", field, "--plane", "north", "--pack", "--pdf",
              (dir_ / "north.pdf").string(), "--svg", (dir_ / "north" / "north.svg").string()});
  ASSERT_EQ(r.status, 0) << r.err;
  const std::regex summary(
      R"(plane 0 'north' of room.csv: a map and (\d+) sheet\(s\) of 210 x 297 mm to cut out \(tiled at true size: (\d+) pages\))");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.out, m, summary)) << r.out;
  const int sheets = std::stoi(m[1]), tiled = std::stoi(m[2]);
  // 96 markers of 80 and 64 mm (4 and 6 pieces an A4 page): under a
  // quarter of the paper that tiling the 2.3 x 1.5 m wall takes.
  EXPECT_EQ(sheets, 3 + 14) << r.out;
  EXPECT_LE(4 * (sheets + 1), tiled) << r.out;
  EXPECT_EQ(OnDisk(dir_ / "north").size(), static_cast<size_t>(sheets + 1));
  EXPECT_NE(ReadFile(dir_ / "north.pdf")->find("/Count " + std::to_string(sheets + 1)),
            std::string::npos);
  const std::string map = *ReadFile(dir_ / "north" / "north-1.svg");
  EXPECT_NE(map.find("96 markers (12 coded, 84 common)"), std::string::npos);
  const std::string last = *ReadFile(dir_ / "north" / fmt::format("north-{}.svg", sheets + 1));
  EXPECT_NE(last.find("stroke-dasharray"), std::string::npos);
  EXPECT_NE(last.find("north  u "), std::string::npos);

  EXPECT_EQ(Rigcal({"target", "coded", "--pack", "--svg", "x.svg"}).status, kExitUsage);
  EXPECT_EQ(
      Rigcal({"target", "plane", "--field", field, "--pack", "--tile", "a4", "--svg", "x.svg"})
          .status,
      kExitUsage);
}

TEST_F(TargetCommand, ChessboardSheetsOfTheCalibrateTargetSpec) {
  const CliRun r = Rigcal({"target", "chessboard:9x6:25", "--svg", (dir_ / "board.svg").string()});
  ASSERT_EQ(r.status, 0) << r.err;
  // Turned to landscape: 10 x 7 squares of 25 mm do not fit portrait A4.
  EXPECT_NE(r.out.find("chessboard:9x6:25: 1 page(s) of 297 x 210 mm"), std::string::npos) << r.out;
  const std::string svg = *ReadFile(dir_ / "board.svg");
  const std::regex square(
      R"re(<rect x="[-0-9.e]+" y="[-0-9.e]+" width="25" height="25" fill="black"/>)re");
  EXPECT_EQ(
      std::distance(std::sregex_iterator(svg.begin(), svg.end(), square), std::sregex_iterator()),
      35);

  const CliRun big = Rigcal({"target", "chessboard:12x9:60", "--svg", (dir_ / "big.svg").string()});
  EXPECT_EQ(big.status, kExitFailed);
  EXPECT_NE(big.err.find("--tile a4"), std::string::npos) << big.err;
  const CliRun tiled = Rigcal(
      {"target", "chessboard:12x9:60", "--tile", "a4", "--pdf", (dir_ / "big.pdf").string()});
  ASSERT_EQ(tiled.status, 0) << tiled.err;
  EXPECT_NE(tiled.out.find("tiled onto"), std::string::npos) << tiled.out;

  const CliRun bad = Rigcal({"target", "chessboard:9x6", "--svg", "x.svg"});
  EXPECT_EQ(bad.status, kExitUsage);
  EXPECT_NE(bad.err.find("chessboard:COLSxROWS:SQUARE_MM"), std::string::npos) << bad.err;
}

}  // namespace
}  // namespace rigcal::cli
