#include "calib/present/calibration_result.h"

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "calib/model/rotation.h"

namespace rigcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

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
  out.adjustment.extra["termination"] = a.TerminationText();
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

}  // namespace rigcal
