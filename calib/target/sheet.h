// SPDX-License-Identifier: Apache-2.0
#pragma once
// Printable sheets of the markers of docs/markers.md at true size: pages in
// millimetres (origin top-left, x right, y down, as a marker's printed frame
// u, v seen from the front), written as SVG (circles as <circle>, squares
// and bars as <rect>, so positions and radii read back numerically) and PDF.

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "calib/field/field.h"
#include "calib/target/marker_geometry.h"
#include "util/expected.h"

namespace rigcal {

struct SheetText {
  Eigen::Vector2d position = Eigen::Vector2d::Zero();  // baseline start (mm)
  double size_mm = 3.0;
  std::string text;  // ASCII
};

// Shapes and texts drawn only inside a rectangle of the page (a tile of a
// larger sheet shows its part of the sheet and nothing in its margins).
struct SheetClip {
  Eigen::Vector2d min = Eigen::Vector2d::Zero(), max = Eigen::Vector2d::Zero();  // page mm
  std::vector<PrintedShape> shapes;
  std::vector<SheetText> texts;
};

// A line to cut along (page mm), drawn thin, grey and dashed over
// everything else.
struct SheetLine {
  Eigen::Vector2d from = Eigen::Vector2d::Zero(), to = Eigen::Vector2d::Zero();
};

struct SheetPage {
  double width_mm = 210.0;
  double height_mm = 297.0;
  std::optional<SheetClip> clipped;  // painted first
  std::vector<PrintedShape> shapes;  // page coordinates, painting order
  std::vector<SheetText> texts;
  std::vector<SheetLine> cut_lines;
};

struct Sheet {
  std::vector<SheetPage> pages;
};

// Markers to cut out, packed onto pages of paper: each on a piece of its
// own, with a white border of max(4 mm, a tenth of the marker's width)
// around it and its lines of small print below, the pieces edge to edge in
// rows with dashed cut lines between them. The page is turned when that
// takes fewer pages (portrait on a tie). Every page carries a 100 mm scale
// bar and the footer with "sheet N of M" in its bottom margin.
struct PackedPiece {
  PrintedMarker print;             // centred on the origin (mm)
  std::vector<std::string> lines;  // small print under the marker (ASCII)
};
struct PackOptions {
  double page_width_mm = 210.0;  // A4
  double page_height_mm = 297.0;
  double margin_mm = 8.0;    // printers' unprintable border, each side
  std::string footer;        // "plane 'north' of field.csv"
  size_t sheets_before = 0;  // pages printed before these (a map), counted in "sheet N of M"

  Status Validate() const;
};
// The white border a piece keeps around a marker half_extent_mm wide (half).
double PieceBorder(double half_extent_mm);
Expected<Sheet> PackPieces(const std::vector<PackedPiece>& pieces, const PackOptions& options);

struct MarkerSheetOptions {
  double page_width_mm = 210.0;  // A4
  double page_height_mm = 297.0;
  double margin_mm = 8.0;
  double coded_radius_mm = 50.0;  // R
  double common_side_mm = 80.0;   // S
  std::vector<int> coded;         // internal codes to print
  std::vector<uint16_t> common;   // external codes of common markers to print
  int unlabelled_common = 0;      // common markers without a code
  // Maps internal to external codes for the labels, and sets R and S when it
  // holds them.
  const Field* field = nullptr;

  Status Validate() const;
};

// Coded markers (internal and external code printed small below each), then
// common markers, packed (PackPieces) onto as many pages as they need.
Expected<Sheet> MakeMarkerSheet(const MarkerSheetOptions& options);

// A plane of a field: the plane rows of one named plane, or surveyed markers
// sharing a normal and a plane offset. Planes are numbered in the order
// their first marker appears in the field file.
struct FieldPlaneLayout {
  // The plane rows' plane name (Field::planes); empty for a plane of
  // surveyed markers.
  std::string name;
  // Object frame, for a plane of surveyed markers only (an unsurveyed
  // plane's pose is unknown; these are zero then).
  Eigen::Vector3d normal = Eigen::Vector3d::Zero(), u_axis = Eigen::Vector3d::Zero(),
                  v_axis = Eigen::Vector3d::Zero();
  std::vector<size_t> markers;         // indices into Field::markers
  std::vector<Eigen::Vector2d> uv_mm;  // each marker's centre in the plane's (u, v) frame
};
std::vector<FieldPlaneLayout> FieldPlanes(const Field& field);

// The full layout of one plane at true size on one page: every marker at its
// position in the plane's (u, v) frame (surveyed, or the nominal u_mm, v_mm
// of a plane row), labelled with its codes.
Expected<Sheet> MakePlaneSheet(const Field& field, size_t plane, double margin_mm = 50.0);

// The markers of one plane packed onto office paper to cut out and tape up
// (a wall in a few sheets instead of tiling its white space): first a map of
// the plane scaled to the page, with every marker's code, the plane's origin
// and its u (right) and v (down) axes; then the pieces (PackPieces), each
// saying its codes and where its centre goes: "north  u 1200  v 800 mm", in
// the plane's frame for plane rows (the field's u_mm, v_mm), from the
// layout's top-left marker for a surveyed plane.
struct PackedPlaneOptions {
  double page_width_mm = 210.0;
  double page_height_mm = 297.0;
  std::string field_name;  // names the field in the map's title and footers
};
Expected<Sheet> MakePackedPlaneSheet(const Field& field, size_t plane,
                                     const PackedPlaneOptions& options);

// `source`'s shapes scaled by `scale` about the page origin and moved to
// `at` (page mm), clipped to the scaled page: a map of a large sheet.
SheetClip ScaledShapes(const SheetPage& source, const Eigen::Vector2d& at, double scale);

// A scale bar: two coded markers whose centres are `separation_mm` apart
// along the page's x axis, thin ticks through each centre above and below
// its disk and a hairline between them to measure along, and the
// instructions in small print: which markers, the nominal separation, and
// the field file line to add once the mounted bar has been measured
// (ScaleBarDistanceLine). One page just large enough (true size; tile it to
// print on smaller paper).
struct ScaleBarSheetOptions {
  uint16_t code_a = 0, code_b = 0;  // external codes
  int internal_a = 0, internal_b = 0;
  double separation_mm = 0.0;    // centre to centre, nominal
  double coded_radius_mm = 0.0;  // R
  double margin_mm = 10.0;

  Status Validate() const;
};
Expected<Sheet> MakeScaleBarSheet(const ScaleBarSheetOptions& options);
// "# distance=6401,6402,MEASURED_MM,SIGMA_MM": the field.csv line to
// complete with the measured length and its standard deviation.
std::string ScaleBarDistanceLine(uint16_t code_a, uint16_t code_b);

// A planar chessboard of docs/formats.md ("Planar boards",
// chessboard:COLSxROWS:SQUARE_MM): COLS x ROWS inner corners, so (COLS + 1) x
// (ROWS + 1) squares, the top-left one black, inside a white quiet zone half
// a square wide (at least 6 mm; OpenCV's detector needs one) whose lower part
// carries the spec in small print. Centred on a page of page_width_mm x
// page_height_mm; with 0 for both, the page is just the board plus margin_mm
// on every side (true size, for tiling). chessboard:9x6:25 fits A4
// landscape.
struct ChessboardSheetOptions {
  int columns = 0;  // inner corners
  int rows = 0;
  double square_mm = 0.0;
  double page_width_mm = 0.0;
  double page_height_mm = 0.0;
  double margin_mm = 5.0;

  Status Validate() const;
};
Expected<Sheet> MakeChessboardSheet(const ChessboardSheetOptions& options);

// The page a chessboard sheet needs around its board (mm), with
// options.page_* ignored.
Eigen::Vector2d ChessboardSheetSize(const ChessboardSheetOptions& options);

std::string FormatSvg(const SheetPage& page);
std::string FormatPdf(const Sheet& sheet);

// One file WriteSheet wrote, and what it holds ("page 3 of 32", "32 pages").
struct WrittenFile {
  std::filesystem::path path;
  std::string holds;
};

// The files WriteSheet writes for `sheet`: `svg` itself for a one-page
// sheet, else name-1.svg, name-2.svg, ... (one per page) beside it; `pdf`
// (all pages). Either may be empty (not written).
std::vector<WrittenFile> SheetFiles(const Sheet& sheet, const std::filesystem::path& svg,
                                    const std::filesystem::path& pdf);

// Writes the files of SheetFiles atomically (making their folders) and
// returns them.
Expected<std::vector<WrittenFile>> WriteSheet(const Sheet& sheet, const std::filesystem::path& svg,
                                              const std::filesystem::path& pdf);

}  // namespace rigcal
