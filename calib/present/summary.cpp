// SPDX-License-Identifier: Apache-2.0
#include "calib/present/summary.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "calib/model/lens_models.h"
#include "calib/model/rotation.h"

namespace rigcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string Fmt(const char* format, double v) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

std::string Pad(const std::string& s, size_t width) {
  return s.size() >= width ? s + " " : std::string(width - s.size(), ' ') + s;
}

}  // namespace

std::string FormatSummary(const CalibrationData& data, const CalibrationReport& report) {
  const AdjustmentResult& a = report.adjustment;
  std::ostringstream s;
  s << "Method " << (a.method == Method::kRig ? "B (rig)" : "A (single camera)")
    << ", master camera " << a.master << ", " << data.epochs.size() << " epochs in "
    << data.batch_names.size() << " batch(es)\n\n";
  // Tables of at most 100 columns: the nine interior parameters in groups.
  const auto fraser = [](const CameraAdjustment& c) {
    return c.interior.model == LensModelId::kFraser;
  };
  const bool any_fraser = std::any_of(a.cameras.begin(), a.cameras.end(), fraser);
  if (any_fraser) {
    s << "Interior orientation (mm; k1 mm^-2, k2 mm^-4, p mm^-1) +- sigma\n";
    for (const std::array<int, 4>& group :
         {std::array<int, 4>{kF, kX0, kY0, -1}, std::array<int, 4>{kK1, kK2, kP1, kP2},
          std::array<int, 4>{kB1, kB2, -1, -1}}) {
      s << "cam";
      for (const int k : group) {
        if (k >= 0) s << Pad(std::string(kInteriorParamNames[static_cast<size_t>(k)]), 24);
      }
      s << '\n';
      for (const CameraAdjustment& c : a.cameras) {
        if (!fraser(c)) continue;
        s << Pad(std::to_string(c.index), 3);
        for (const int k : group) {
          if (k < 0) continue;
          s << Pad(Fmt("%.4e", c.interior[k]) + " +- " +
                       Fmt("%.1e", c.interior_sigma[static_cast<size_t>(k)]),
                   24);
        }
        s << '\n';
      }
    }
  }
  // Cameras of the other lens models: their own parameters, four a line.
  for (const CameraAdjustment& c : a.cameras) {
    if (fraser(c)) continue;
    const auto names = InteriorParamNames(c.interior.model);
    const auto units = InteriorParamUnits(c.interior.model);
    s << (any_fraser ? "\n" : "") << "Camera " << c.index << ", lens model "
      << LensModelName(c.interior.model) << " (fx fy cx cy in px) +- sigma\n";
    for (int k = 0; k < c.interior.size(); ++k) {
      const auto uk = static_cast<size_t>(k);
      const std::string unit = uk < units.size() ? std::string(units[uk]) : std::string();
      s << Pad(std::string(names[uk]), 6)
        << Pad(Fmt(unit == "px" ? "%.3f" : "%.5e", c.interior[k]) + " +- " +
                   Fmt("%.1e", c.interior_sigma[uk]),
               19);
      if (k % 4 == 3 || k + 1 == c.interior.size()) s << '\n';
    }
  }
  if (any_fraser) {
    // The same in pixels, as OpenCV's camera matrix (docs/formats.md "Exports"):
    // (0, 0) the centre of the top-left pixel, y down. The linear part of
    // the model: the affinity b1 scales x.
    s << "\nIn pixels (OpenCV camera matrix; fx = f / (s (1 - b1)), fy = f / s, cx = (W - 1) / 2 "
         "+ x0 / s,\ncy = (H - 1) / 2 - y0 / s) +- sigma\n";
    s << "cam" << Pad("fx", 20) << Pad("fy", 20) << Pad("cx", 20) << Pad("cy", 20) << '\n';
    for (const CameraAdjustment& c : a.cameras) {
      if (!fraser(c)) continue;
      const ImageGeometry& g = data.cameras[static_cast<size_t>(c.index)];
      const double px = g.pixel_size_mm;
      const double fy = c.interior[kF] / px, fx = fy / (1.0 - c.interior[kB1]);
      const double cx = 0.5 * (g.width - 1) + c.interior[kX0] / px;
      const double cy = 0.5 * (g.height - 1) - c.interior[kY0] / px;
      const auto sd = [&](int k) { return c.interior_sigma[static_cast<size_t>(k)] / px; };
      s << Pad(std::to_string(c.index), 3)
        << Pad(Fmt("%.2f", fx) + " +- " + Fmt("%.2f", sd(kF) / (1.0 - c.interior[kB1])), 20)
        << Pad(Fmt("%.2f", fy) + " +- " + Fmt("%.2f", sd(kF)), 20)
        << Pad(Fmt("%.2f", cx) + " +- " + Fmt("%.2f", sd(kX0)), 20)
        << Pad(Fmt("%.2f", cy) + " +- " + Fmt("%.2f", sd(kY0)), 20) << '\n';
    }
  }

  s << "\nRelative orientation to the master: T (mm), phi omega kappa (deg), "
    << (a.method == Method::kRig ? "+- sigma" : "+- spread over epochs") << '\n';
  // Two tables, T and the angles, to stay within 100 columns.
  for (const bool angles : {false, true}) {
    s << "cam";
    for (const char* name : angles ? std::array<const char*, 3>{"phi", "omega", "kappa"}
                                   : std::array<const char*, 3>{"Tx", "Ty", "Tz"}) {
      s << Pad(name, 22);
    }
    s << '\n';
    for (const CameraAdjustment& c : a.cameras) {
      s << Pad(std::to_string(c.index), 3);
      if (!c.master_from_cam) {
        s << "  (never seen with the master)\n";
        continue;
      }
      const RelativeElements e = ElementsFromRigid(*c.master_from_cam);
      RelativeElements sd = c.relative_sigma;
      if (c.spread) {
        sd.head<3>() = c.spread->t_mm;
        sd.tail<3>() = c.spread->phi_omega_kappa_deg;
      }
      for (int k = angles ? 3 : 0; k < (angles ? 6 : 3); ++k) {
        s << Pad(Fmt(k < 3 ? "%.3f" : "%.4f", e(k)) + " +- " + Fmt(k < 3 ? "%.3f" : "%.4f", sd(k)),
                 22);
      }
      s << '\n';
    }
  }
  // OpenCV's convention (docs/formats.md "Exports"): x_i = R x_0 + t with
  // R = F R_i^T F, t = -F R_i^T T_i, F = diag(1, -1, -1).
  s << "\nThe same in OpenCV's camera convention (x right, y down, z forward; x_i = R x_0 + t,\n"
       "as stereoCalibrate's R, T): rvec = Rodrigues(R) (rad), t (mm), R by rows\n";
  s << "cam" << Pad("rvec x", 11) << Pad("rvec y", 11) << Pad("rvec z", 11) << Pad("t x", 11)
    << Pad("t y", 11) << Pad("t z", 11) << '\n';
  const Eigen::Matrix3d flip = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  for (const CameraAdjustment& c : a.cameras) {
    if (!c.master_from_cam) continue;
    const Eigen::Matrix3d r = flip * c.master_from_cam->rotation.transpose() * flip;
    const Eigen::Vector3d t =
        -flip * c.master_from_cam->rotation.transpose() * c.master_from_cam->translation;
    const Eigen::Vector3d rvec = AngleAxisFromRotation(r);
    s << Pad(std::to_string(c.index), 3);
    for (int k = 0; k < 3; ++k) s << Pad(Fmt("%.5f", rvec(k)), 11);
    for (int k = 0; k < 3; ++k) s << Pad(Fmt("%.2f", t(k)), 11);
    s << "\n     R = [";
    for (int row = 0; row < 3; ++row) {
      for (int col = 0; col < 3; ++col) s << Fmt("%.6f", r(row, col)) << (col < 2 ? " " : "");
      s << (row < 2 ? "; " : "]\n");
    }
  }
  // Tables 3 and 4 of the paper.
  s << "\nBack-projection and check points (paper Tables 3/4)\n";
  s << "cam" << Pad("RMS x/um", 10) << Pad("RMS y/um", 10) << Pad("RMS xy/um", 10)
    << Pad("RMS xy/px", 10) << Pad("RMS X/mm", 10) << Pad("RMS Y/mm", 10) << Pad("RMS Z/mm", 10)
    << Pad("sigma/px", 10) << Pad("points", 8) << Pad("rejected", 9) << '\n';
  for (const CameraAdjustment& c : a.cameras) {
    const double um = 1000.0 * data.cameras[static_cast<size_t>(c.index)].pixel_size_mm;
    Eigen::Vector3d check = Eigen::Vector3d::Constant(kNaN);
    if (report.check_points)
      check = report.check_points->camera_rms_mm[static_cast<size_t>(c.index)];
    s << Pad(std::to_string(c.index), 3) << Pad(Fmt("%.3f", c.rms_x_px * um), 10)
      << Pad(Fmt("%.3f", c.rms_y_px * um), 10) << Pad(Fmt("%.3f", c.rms_xy_px * um), 10)
      << Pad(Fmt("%.3f", c.rms_xy_px), 10) << Pad(Fmt("%.3f", check(0)), 10)
      << Pad(Fmt("%.3f", check(1)), 10) << Pad(Fmt("%.3f", check(2)), 10)
      << Pad(Fmt("%.3f", c.sigma_px), 10) << Pad(std::to_string(c.observations), 8)
      << Pad(std::to_string(c.rejected), 9) << '\n';
  }
  s << "\nAdjustment: n = " << a.observations << ", h = " << a.unknowns << ", T = " << a.dof
    << ", sigma0 = " << Fmt("%.4f", a.sigma0_px) << " px,\n  " << a.iterations << " iterations in "
    << a.reweightings << " reweightings, " << a.rejected.size() << " rejected\n";
  s << "Solver: " << a.TerminationText() << '\n';
  const auto corr = a.LargestInteriorCorrelation();
  if (a.covariance_ok) {
    s << "Largest interior correlation: camera " << corr.camera << ", "
      << InteriorParamNames(corr.model)[static_cast<size_t>(corr.a)] << "/"
      << InteriorParamNames(corr.model)[static_cast<size_t>(corr.b)] << " = "
      << Fmt("%.3f", corr.value) << '\n';
  }
  if (!a.adjusted_control.empty()) {
    const Eigen::Vector3d rms = a.ControlCorrectionRms();
    s << "Weighted control points: " << a.adjusted_control.size() << ", RMS correction X "
      << Fmt("%.3f", rms(0)) << " Y " << Fmt("%.3f", rms(1)) << " Z " << Fmt("%.3f", rms(2))
      << " mm\n";
  }
  if (a.field) {
    const FieldEstimate& f = *a.field;
    s << "\nField (self-calibrated, object frame of plane '"
      << (data.planes.empty() ? std::string() : data.planes[0]) << "'): " << f.points.size()
      << " points, largest sigma " << Fmt("%.3f", f.max_sigma_mm())
      << " mm (of the field's shape), scale sigma " << Fmt("%.1f", f.scale_sigma_ppm) << " ppm\n";
    for (const FieldEstimate::Plane& p : f.planes) {
      s << "  plane " << p.name << ": " << p.points << " points, flatness "
        << Fmt("%.3f", p.flatness_rms_mm) << " mm RMS\n";
    }
    // The nominal positions' variance components: how far the markers sit
    // from where field.csv says, against the sigma it states.
    const auto factor = [&](double k, double redundancy) {
      return redundancy >= 10.0 ? Fmt("%.2f", k) + " x stated"
                                : std::string("not estimated (too little redundancy)");
    };
    s << "  nominal positions: a-posteriori sigma "
      << factor(f.nominal_sigma_factor_in, f.nominal_redundancy_in) << " in the plane, "
      << factor(f.nominal_sigma_factor_across, f.nominal_redundancy_across) << " across\n";
    for (const auto& [k, what] : {std::pair{f.nominal_sigma_factor_in, "sigma_mm"},
                                  {f.nominal_sigma_factor_across, "sigma_n_mm"}}) {
      if (k > 2.0 || k < 0.5) {
        s << "  note: the markers sit " << Fmt("%.2f", k) << " times as far from their nominal "
          << "positions as the field file's " << what << " says; the adjustment weighted them "
          << "so, and the next run's field file may say so too\n";
      }
    }
    if (f.distances.empty()) {
      s << "  scale: from the nominal positions only (no measured distance)\n";
    }
    for (const FieldEstimate::Distance& d : f.distances) {
      s << "  distance " << FormatExternalCode(d.a) << "-" << FormatExternalCode(d.b) << ": given "
        << Fmt("%.3f", d.given_mm) << " +- " << Fmt("%.3f", d.sigma_mm) << " mm, estimated "
        << Fmt("%.3f", d.estimated_mm) << " mm, residual " << Fmt("%.3f", d.residual_mm())
        << " mm (" << Fmt("%.1f", 1e6 * d.residual_mm() / d.given_mm) << " ppm)\n";
    }
  }
  if (report.check_points) {
    const auto& cp = *report.check_points;
    s << "Check points (" << CheckPointModeName(cp.mode) << "): " << cp.codes.size()
      << " withheld, " << cp.count << " intersections, RMS X " << Fmt("%.3f", cp.rms_mm(0)) << " Y "
      << Fmt("%.3f", cp.rms_mm(1)) << " Z " << Fmt("%.3f", cp.rms_mm(2)) << " mm,\n  "
      << cp.NumRejected() << (cp.NumRejected() == 1 ? " observation" : " observations")
      << " rejected by the gross-error test\n";
    // Every rejected ray by name: a wrong label the adjustment never saw.
    for (const CheckPointResult& p : cp.points) {
      for (const RejectedCheckObservation& r : p.rejected) {
        s << "  check point " << FormatExternalCode(p.code) << ": rejected in " << r.image
          << ", residual " << Fmt("%.2f", r.residual_px.x()) << " "
          << Fmt("%.2f", r.residual_px.y()) << " px, normalised " << Fmt("%.1f", r.normalised)
          << " > " << Fmt("%.2f", r.critical) << '\n';
      }
      if (!p.intersected_mm)
        s << "  check point " << FormatExternalCode(p.code) << ": not intersected, " << p.why
          << '\n';
    }
  }
  if (report.batches) {
    const BatchStability& b = *report.batches;
    for (const auto& [label, per] :
         {std::pair<const char*, const BatchStability::PerMethod*>{"B (rig)", &b.rig},
          {"A (single)", &b.single}}) {
      s << "\nRelative orientation per batch, method " << label
        << ": Tx Ty Tz (mm) phi omega kappa (deg)\n";
      for (size_t cam = 0; cam < per->spread.size(); ++cam) {
        if (static_cast<int>(cam) == a.master) continue;
        for (size_t bi = 0; bi < per->per_batch.size(); ++bi) {
          const auto& e = per->per_batch[bi][cam];
          s << Pad(std::to_string(cam), 3) << Pad(b.batches[bi], 8);
          for (int k = 0; e && k < 6; ++k) s << Pad(Fmt(k < 3 ? "%.3f" : "%.4f", (*e)(k)), 11);
          s << '\n';
        }
        s << Pad(std::to_string(cam), 3) << Pad("spread", 8);
        for (int k = 0; k < 6; ++k) s << Pad(Fmt(k < 3 ? "%.3f" : "%.4f", per->spread[cam](k)), 11);
        s << '\n';
      }
    }
  }
  for (const std::string& w : report.warnings) s << "warning: " << w << '\n';
  return s.str();
}

}  // namespace rigcal
