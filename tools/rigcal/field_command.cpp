#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <cmath>
#include <ostream>

#include "calib/field/field.h"
#include "calib/target/sheet.h"
#include "tools/rigcal/command.h"

namespace rigcal::cli {

int RunFieldCommand(const std::vector<std::string>& args, Io io) {
  CLI::App app(
      "Checks a field file against the rules of docs/formats.md (\"Field file\") and summarises "
      "it: markers, and the planes 'rigcal target plane --plane P' prints.",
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
    for (const size_t i : layout.markers) {
      const FieldMarker& m = field->markers[i];
      plane_coded += m.kind == MarkerKind::kCoded;
      const Eigen::Vector2d uv(m.position->dot(layout.u_axis), m.position->dot(layout.v_axis));
      lo = lo.cwiseMin(uv);
      hi = hi.cwiseMax(uv);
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
