#pragma once
// Printable sheets of the markers of markers.md at true size: pages in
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

struct SheetPage {
  double width_mm = 210.0;
  double height_mm = 297.0;
  std::vector<PrintedShape> shapes;  // page coordinates, painting order
  std::vector<SheetText> texts;
};

struct Sheet {
  std::vector<SheetPage> pages;
};

struct MarkerSheetOptions {
  double page_width_mm = 210.0;  // A4
  double page_height_mm = 297.0;
  double margin_mm = 12.0;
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

// Coded markers (internal and external code printed small beside each),
// then common markers, in a grid over as many pages as they need; every
// page carries a 100 mm scale bar.
Expected<Sheet> MakeMarkerSheet(const MarkerSheetOptions& options);

// A plane of a field: markers sharing a normal and a plane offset. Planes
// are numbered in the order their first marker appears in the field file.
struct FieldPlaneLayout {
  Eigen::Vector3d normal, u_axis, v_axis;
  std::vector<size_t> markers;  // indices into Field::markers
};
std::vector<FieldPlaneLayout> FieldPlanes(const Field& field);

// The full layout of one plane at true size on one page: every marker at its
// surveyed position in the plane's (u, v) frame, labelled with its codes.
Expected<Sheet> MakePlaneSheet(const Field& field, size_t plane, double margin_mm = 50.0);

std::string FormatSvg(const SheetPage& page);
std::string FormatPdf(const Sheet& sheet);

// Writes the sheet atomically: `svg` (one file per page: name-1.svg, ...
// when there are several) and/or `pdf` (all pages), when non-empty.
Status WriteSheet(const Sheet& sheet, const std::filesystem::path& svg,
                  const std::filesystem::path& pdf);

}  // namespace rigcal
