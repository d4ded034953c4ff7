#include "calib/adjust/calibrate.h"

#include <array>
#include <cmath>
#include <cstdio>
#include <sstream>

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

Eigen::Matrix<double, 6, 1> StdDev(const std::vector<RelativeElements>& v) {
  Eigen::Matrix<double, 6, 1> sd = Eigen::Matrix<double, 6, 1>::Constant(kNaN);
  if (v.size() < 2) return sd;
  RelativeElements mean = RelativeElements::Zero();
  for (const auto& e : v) mean += e;
  mean /= static_cast<double>(v.size());
  RelativeElements sum = RelativeElements::Zero();
  for (const auto& e : v) {
    RelativeElements d = e - mean;
    for (int k = 3; k < 6; ++k) d(k) = std::remainder(d(k), 360.0);
    sum += d.cwiseAbs2();
  }
  return (sum / static_cast<double>(v.size() - 1)).cwiseSqrt();
}

}  // namespace

RelativeElements ElementsFromRigid(const Rigid3d& master_from_cam) {
  RelativeElements e;
  e.head<3>() = master_from_cam.translation;
  e.tail<3>() = PhiOmegaKappaDegFromRotation(master_from_cam.rotation);
  return e;
}

Status CalibrateOptions::Validate(int num_cameras) const {
  if (const Status s = adjustment.Validate(num_cameras); !s.ok()) return s;
  if (check_points < 0) return MakeError("the number of check points must not be negative");
  return OkStatus();
}

Expected<BatchStability> AnalyseBatches(const CalibrationData& data,
                                        const AdjustmentOptions& options) {
  BatchStability stability;
  stability.batches = data.batch_names;
  const int m = data.num_cameras();
  for (Method method : {Method::kRig, Method::kSingle}) {
    BatchStability::PerMethod& out = method == Method::kRig ? stability.rig : stability.single;
    for (size_t b = 0; b < data.batch_names.size(); ++b) {
      const CalibrationData batch = OnlyBatch(data, static_cast<int>(b));
      const auto start = Initialise(batch, options.master);
      if (!start.ok()) return MakeError("batch " + data.batch_names[b] + ": " + start.error());
      AdjustmentOptions o = options;
      o.method = method;
      o.compute_covariance = false;
      const auto result = Adjust(batch, *start, o);
      if (!result.ok()) return MakeError("batch " + data.batch_names[b] + ": " + result.error());
      std::vector<std::optional<RelativeElements>> row(static_cast<size_t>(m));
      for (const CameraAdjustment& c : result->cameras) {
        if (c.master_from_cam)
          row[static_cast<size_t>(c.index)] = ElementsFromRigid(*c.master_from_cam);
      }
      out.per_batch.push_back(row);
      out.sigma0_px.push_back(result->sigma0_px);
    }
    for (int cam = 0; cam < m; ++cam) {
      std::vector<RelativeElements> v;
      for (const auto& row : out.per_batch) {
        if (row[static_cast<size_t>(cam)]) v.push_back(*row[static_cast<size_t>(cam)]);
      }
      out.spread.push_back(StdDev(v));
    }
  }
  return stability;
}

Expected<CalibrationReport> Calibrate(const CalibrationData& data,
                                      const CalibrateOptions& options) {
  if (const Status s = options.Validate(data.num_cameras()); !s.ok()) return MakeError(s.error());
  CalibrationReport report;
  if (options.check_points > 0) {
    // The full data's starting orientations tell which markers intersect well.
    const auto full_start = Initialise(data, options.adjustment.master);
    if (!full_start.ok()) return MakeError(full_start.error());
    report.check_codes = ChooseCheckPoints(data, *full_start, options.check_points);
    if (static_cast<int>(report.check_codes.size()) < options.check_points) {
      return MakeError("only " + std::to_string(report.check_codes.size()) +
                       " common markers are seen from directions 10 deg apart or more; cannot "
                       "withhold " +
                       std::to_string(options.check_points) + " as check points");
    }
  }
  const CalibrationData adjusted = WithoutMarkers(data, report.check_codes);
  const auto start = Initialise(adjusted, options.adjustment.master);
  if (!start.ok()) return MakeError(start.error());
  report.warnings = start->warnings;
  auto result = Adjust(adjusted, *start, options.adjustment);
  if (!result.ok()) return MakeError(result.error());
  report.adjustment = std::move(*result);
  for (const std::string& w : report.adjustment.warnings) report.warnings.push_back(w);
  if (!report.check_codes.empty()) {
    report.check_points =
        EvaluateCheckPoints(data, report.adjustment, report.check_codes, options.check_mode);
  }
  if (options.batch_stability && data.batch_names.size() > 1) {
    auto batches = AnalyseBatches(adjusted, options.adjustment);
    if (!batches.ok()) return MakeError(batches.error());
    report.batches = std::move(*batches);
  }
  return report;
}

CalibrationResult MakeCalibrationResult(const CalibrationData& data,
                                        const CalibrationReport& report) {
  using nlohmann::json;
  const AdjustmentResult& a = report.adjustment;
  CalibrationResult out;
  out.method = std::string(MethodName(a.method));
  out.master = a.master;
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  auto vec = [&](const Eigen::Vector3d& v) {
    return json::array({num(v(0)), num(v(1)), num(v(2))});
  };
  auto xyz = [&](const Eigen::Vector3d& v) {
    return json{{"X", num(v(0))}, {"Y", num(v(1))}, {"Z", num(v(2))}};
  };
  for (const CameraAdjustment& c : a.cameras) {
    ResultCamera rc;
    rc.index = c.index;
    rc.geometry = data.cameras[static_cast<size_t>(c.index)];
    rc.interior = c.interior;
    rc.interior_sigma = c.interior_sigma;
    if (c.master_from_cam) {
      rc.r = c.master_from_cam->rotation;
      rc.t_mm = c.master_from_cam->translation;
      rc.phi_omega_kappa_deg = PhiOmegaKappaDegFromRotation(rc.r);
    } else {
      rc.r.fill(kNaN);
      rc.t_mm.fill(kNaN);
      rc.phi_omega_kappa_deg.fill(kNaN);
    }
    if (c.spread)
      rc.spread = ResultSpread{c.spread->epochs, c.spread->t_mm, c.spread->phi_omega_kappa_deg};
    rc.rms_x_px = c.rms_x_px;
    rc.rms_y_px = c.rms_y_px;
    rc.rms_xy_px = c.rms_xy_px;
    rc.observations = c.observations;
    rc.extra["images"] = c.images;
    rc.extra["sigma_px"] = num(c.sigma_px);
    rc.extra["downweighted"] = c.downweighted;
    rc.extra["rejected"] = c.rejected;
    if (a.method == Method::kRig) {
      rc.extra["relative_sigma"] = {{"T_mm", vec(c.relative_sigma.head<3>())},
                                    {"phi_omega_kappa_deg", vec(c.relative_sigma.tail<3>())}};
    }
    json corr = json::array();
    for (int i = 0; i < 9; ++i) {
      json row = json::array();
      for (int j = 0; j < 9; ++j) row.push_back(num(c.interior_correlation(i, j)));
      corr.push_back(row);
    }
    rc.extra["interior_correlation"] = corr;
    if (report.check_points) {
      const auto cam = static_cast<size_t>(c.index);
      const Eigen::Vector3d& r = report.check_points->camera_rms_mm[cam];
      rc.extra["check_points"] = {{"count", report.check_points->camera_count[cam]},
                                  {"rms_mm", xyz(r)}};
    }
    out.cameras.push_back(std::move(rc));
  }
  out.adjustment.observations = a.observations;
  out.adjustment.unknowns = a.unknowns;
  out.adjustment.dof = a.dof;
  out.adjustment.sigma0_px = a.sigma0_px;
  out.adjustment.iterations = a.iterations;
  out.adjustment.rejected = static_cast<int>(a.rejected.size());
  out.adjustment.extra["reweightings"] = a.reweightings;
  out.adjustment.extra["covariance"] = a.covariance_ok;
  const auto corr = a.LargestInteriorCorrelation();
  out.adjustment.extra["largest_interior_correlation"] = {
      {"camera", corr.camera},
      {"a", std::string(kInteriorParamNames[static_cast<size_t>(corr.a)])},
      {"b", std::string(kInteriorParamNames[static_cast<size_t>(corr.b)])},
      {"value", num(corr.value)}};
  json rejected = json::array();
  for (const RejectedPoint& r : a.rejected) {
    rejected.push_back({{"epoch", data.epochs[static_cast<size_t>(r.epoch)].id},
                        {"batch", data.batch_names.empty()
                                      ? std::string()
                                      : data.batch_names[static_cast<size_t>(
                                            data.epochs[static_cast<size_t>(r.epoch)].batch)]},
                        {"camera", r.camera},
                        {"code", FormatExternalCode(r.code)},
                        {"residual_px", {num(r.residual_px.x()), num(r.residual_px.y())}}});
  }
  out.adjustment.extra["rejected_points"] = rejected;
  if (!a.adjusted_control.empty()) {
    json points = json::array();
    for (const AdjustedControlPoint& p : a.adjusted_control) {
      points.push_back({{"code", FormatExternalCode(p.code)},
                        {"surveyed_mm", vec(p.surveyed_mm)},
                        {"adjusted_mm", vec(p.adjusted_mm)},
                        {"sigma_apriori_mm", num(p.sigma_apriori_mm)},
                        {"sigma_mm", vec(p.sigma_mm)}});
    }
    out.adjustment.extra["weighted_control_points"] = points;
  }
  out.adjustment.extra["warnings"] = report.warnings;
  if (report.check_points) {
    out.check_points.count = report.check_points->count;
    out.check_points.rms_mm = report.check_points->rms_mm;
    out.check_points.extra["mode"] = std::string(CheckPointModeName(report.check_points->mode));
    json codes = json::array();
    for (uint16_t c : report.check_codes) codes.push_back(FormatExternalCode(c));
    out.check_points.extra["codes"] = codes;
    const CheckPointReport& cp = *report.check_points;
    json points = json::array();
    for (const CheckPointResult& p : cp.points) {
      json rays_rejected = json::array();
      for (const RejectedCheckObservation& r : p.rejected) {
        rays_rejected.push_back({{"image", r.image},
                                 {"camera", r.camera},
                                 {"residual_px", {num(r.residual_px.x()), num(r.residual_px.y())}},
                                 {"normalised", num(r.normalised)},
                                 {"critical", num(r.critical)}});
      }
      json point = {
          {"code", FormatExternalCode(p.code)},
          {"surveyed_mm", vec(p.surveyed_mm)},
          {"intersected_mm", p.intersected_mm ? vec(*p.intersected_mm) : json(nullptr)},
          {"diff_mm", p.intersected_mm ? vec(*p.intersected_mm - p.surveyed_mm) : json(nullptr)},
          {"rays", p.rays},
          {"rejected", rays_rejected}};
      if (!p.intersected_mm) point["why"] = p.why;
      points.push_back(point);
    }
    out.check_points.extra["points"] = points;
    json per_camera = json::array();
    for (size_t cam = 0; cam < cp.camera_count.size(); ++cam) {
      const Eigen::Vector3d& r = cp.camera_rms_mm[cam];
      per_camera.push_back({{"index", cam}, {"count", cp.camera_count[cam]}, {"rms_mm", xyz(r)}});
    }
    out.check_points.extra["per_camera"] = per_camera;
    out.check_points.extra["critical_normalised"] = {{"rank2", cp.intersection.critical_2d},
                                                     {"rank1", cp.intersection.critical_1d}};
  } else {
    out.check_points.rms_mm.fill(kNaN);
  }
  if (report.batches) {
    json batches = json::object();
    batches["names"] = report.batches->batches;
    for (const auto& [name, per] :
         {std::pair<std::string, const BatchStability::PerMethod*>{"rig", &report.batches->rig},
          {"single", &report.batches->single}}) {
      json m = json::object();
      json per_batch = json::array();
      for (size_t b = 0; b < per->per_batch.size(); ++b) {
        json cams = json::array();
        for (size_t cam = 0; cam < per->per_batch[b].size(); ++cam) {
          const auto& e = per->per_batch[b][cam];
          if (!e) continue;
          cams.push_back({{"index", cam},
                          {"T_mm", vec(e->head<3>())},
                          {"phi_omega_kappa_deg", vec(e->tail<3>())}});
        }
        per_batch.push_back({{"batch", report.batches->batches[b]},
                             {"sigma0_px", num(per->sigma0_px[b])},
                             {"cameras", cams}});
      }
      m["per_batch"] = per_batch;
      json spread = json::array();
      for (size_t cam = 0; cam < per->spread.size(); ++cam) {
        spread.push_back({{"index", cam},
                          {"T_mm", vec(per->spread[cam].head<3>())},
                          {"phi_omega_kappa_deg", vec(per->spread[cam].tail<3>())}});
      }
      m["spread"] = spread;
      batches[name] = m;
    }
    out.extra["batches"] = batches;
  }
  return out;
}

std::string FormatSummary(const CalibrationData& data, const CalibrationReport& report) {
  const AdjustmentResult& a = report.adjustment;
  std::ostringstream s;
  s << "Method " << (a.method == Method::kRig ? "B (rig)" : "A (single camera)")
    << ", master camera " << a.master << ", " << data.epochs.size() << " epochs in "
    << data.batch_names.size() << " batch(es)\n\n";
  // Tables of at most 100 columns: the nine interior parameters in groups.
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
  // The same in pixels, as OpenCV's camera matrix (formats.md "Exports"):
  // (0, 0) the centre of the top-left pixel, y down. The linear part of the
  // model: the affinity b1 scales x.
  s << "\nIn pixels (OpenCV camera matrix; fx = f / (s (1 - b1)), fy = f / s, cx = (W - 1) / 2 + "
       "x0 / "
       "s,\ncy = (H - 1) / 2 - y0 / s) +- sigma\n";
  s << "cam" << Pad("fx", 20) << Pad("fy", 20) << Pad("cx", 20) << Pad("cy", 20) << '\n';
  for (const CameraAdjustment& c : a.cameras) {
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
  // OpenCV's convention (formats.md "Exports"): x_i = R x_0 + t with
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
  const auto corr = a.LargestInteriorCorrelation();
  if (a.covariance_ok) {
    s << "Largest interior correlation: camera " << corr.camera << ", "
      << kInteriorParamNames[static_cast<size_t>(corr.a)] << "/"
      << kInteriorParamNames[static_cast<size_t>(corr.b)] << " = " << Fmt("%.3f", corr.value)
      << '\n';
  }
  if (!a.adjusted_control.empty()) {
    const Eigen::Vector3d rms = a.ControlCorrectionRms();
    s << "Weighted control points: " << a.adjusted_control.size() << ", RMS correction X "
      << Fmt("%.3f", rms(0)) << " Y " << Fmt("%.3f", rms(1)) << " Z " << Fmt("%.3f", rms(2))
      << " mm\n";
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
