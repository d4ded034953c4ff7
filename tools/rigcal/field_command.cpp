// SPDX-License-Identifier: Apache-2.0
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <ostream>

#include "calib/field/field.h"
#include "calib/target/sheet.h"
#include "tools/rigcal/command.h"
#include "util/escape.h"

namespace rigcal::cli {

namespace {

// "2 mm" or "0.1-3 mm": the range of a plane's a-priori sigmas.
std::string SigmaRange(double lo, double hi) {
  return lo == hi ? fmt::format("{:g} mm", lo) : fmt::format("{:g}-{:g} mm", lo, hi);
}

// A plane of plane rows: its nominal extent and its sigmas.
std::string DescribeNamedPlane(const Field& field, const FieldPlaneLayout& layout) {
  double s_lo = INFINITY, s_hi = 0.0, n_lo = INFINITY, n_hi = 0.0;
  for (const size_t i : layout.markers) {
    const PlanePosition& at = *field.markers[i].on_plane;
    s_lo = std::min(s_lo, at.sigma_mm);
    s_hi = std::max(s_hi, at.sigma_mm);
    n_lo = std::min(n_lo, at.sigma_n_mm);
    n_hi = std::max(n_hi, at.sigma_n_mm);
  }
  return fmt::format("sigma {} in the plane, {} across", SigmaRange(s_lo, s_hi),
                     SigmaRange(n_lo, n_hi));
}

// What a field without a complete survey holds beyond its planes: which
// plane is the object frame, free coded markers, distances.
void DescribeUnsurveyed(const Field& field, Io io) {
  size_t on_planes = 0;
  std::string free_markers;
  size_t free_count = 0;
  for (const FieldMarker& m : field.markers) {
    on_planes += m.on_plane.has_value();
    if (m.kind == MarkerKind::kCoded && m.free()) {
      free_markers += fmt::format("{}{} (int {})", free_count ? ", " : "",
                                  FormatExternalCode(m.code), m.internal);
      ++free_count;
    }
  }
  io.out << fmt::format(
      "unsurveyed: {} plane row(s) on {} plane(s) (self-calibration; the object frame is plane "
      "'{}'), {} free coded marker(s), {} distance(s)\n",
      on_planes, field.planes.size(),
      field.planes.empty() ? "" : EscapeControlBytes(field.planes[0]), free_count,
      field.distances.size());
  if (free_count > 0) io.out << "  free coded markers: " << free_markers << '\n';
  for (const FieldDistance& d : field.distances) {
    io.out << fmt::format("  distance {}-{}: {:g} mm, sigma {:g} mm\n", FormatExternalCode(d.a),
                          FormatExternalCode(d.b), d.length_mm, d.sigma_mm);
  }
}

}  // namespace

int RunFieldCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Checks a field file against the rules of docs/formats.md (\"Field file\") and summarises "
      "it: markers, the "
      "planes 'rigcal target plane --plane P' prints and, for an unsurveyed field, its plane "
      "rows, free coded markers and distances. 'rigcal field layout' writes an unsurveyed field "
      "file.",
      "field");
  std::string path;
  app.add_option("FIELD", path, "field.csv to check")->required();
  int code = 0;
  if (!ParseCommandLine(app, args, io, &code)) return code;

  const auto field = ReadFieldFile(path);
  if (!field.ok()) {
    io.err << field.error() << '\n';
    return kExitFailed;
  }
  size_t coded = 0;
  for (const FieldMarker& m : field->markers) coded += m.kind == MarkerKind::kCoded;
  io.out << path << ": " << field->markers.size() << " markers, " << coded << " coded, "
         << field->markers.size() - coded << " common\n";
  if (!field->surveyed()) DescribeUnsurveyed(*field, io);

  const std::vector<FieldPlaneLayout> planes = FieldPlanes(*field);
  size_t in_planes = 0;
  for (const FieldPlaneLayout& p : planes) in_planes += p.markers.size();
  if (planes.empty()) {
    io.out << "no planes: no marker has a position, a normal (nx, ny, nz) and a u axis (ux, uy, "
              "uz)\n";
    return kExitOk;
  }
  io.out << fmt::format(
      "{} plane(s) (rigcal target plane --plane P), marker centres' extent along u and v:\n",
      planes.size());
  for (size_t p = 0; p < planes.size(); ++p) {
    const FieldPlaneLayout& layout = planes[p];
    size_t plane_coded = 0;
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(INFINITY), hi = -lo;
    for (size_t k = 0; k < layout.markers.size(); ++k) {
      plane_coded += field->markers[layout.markers[k]].kind == MarkerKind::kCoded;
      lo = lo.cwiseMin(layout.uv_mm[k]);
      hi = hi.cwiseMax(layout.uv_mm[k]);
    }
    if (!layout.name.empty()) {
      io.out << fmt::format(
          "  plane {} '{}': {} markers ({} coded), nominal, {:.0f} x {:.0f} mm, {}\n", p,
          EscapeControlBytes(layout.name), layout.markers.size(), plane_coded, hi.x() - lo.x(),
          hi.y() - lo.y(), DescribeNamedPlane(*field, layout));
      continue;
    }
    // Components that round to 0 print as 0, not -0.
    const auto clean = [](const Eigen::Vector3d& v) -> Eigen::Vector3d {
      return v.unaryExpr([](double x) { return std::abs(x) < 5e-4 ? 0.0 : x; });
    };
    const Eigen::Vector3d n = clean(layout.normal), u = clean(layout.u_axis);
    io.out << fmt::format(
        "  plane {}: {} markers ({} coded), normal ({:.3f}, {:.3f}, {:.3f}), u ({:.3f}, {:.3f}, "
        "{:.3f}), {:.0f} x {:.0f} mm\n",
        p, layout.markers.size(), plane_coded, n.x(), n.y(), n.z(), u.x(), u.y(), u.z(),
        hi.x() - lo.x(), hi.y() - lo.y());
  }
  if (in_planes < field->markers.size()) {
    io.out << fmt::format("  {} marker(s) in no plane (no position, normal or u axis)\n",
                          field->markers.size() - in_planes);
  }
  return kExitOk;
}

}  // namespace rigcal::cli
