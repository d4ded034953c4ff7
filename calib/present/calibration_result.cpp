// SPDX-License-Identifier: Apache-2.0
#include "calib/present/calibration_result.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "calib/model/lens_models.h"
#include "calib/model/rotation.h"

namespace rigcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

using nlohmann::json;

// A number, or null where it is not finite (JSON has no NaN).
json FiniteOrNull(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
json JsonVec3(const Eigen::Vector3d& v) {
  return json::array({FiniteOrNull(v(0)), FiniteOrNull(v(1)), FiniteOrNull(v(2))});
}
json JsonXyz(const Eigen::Vector3d& v) {
  return json{{"X", FiniteOrNull(v(0))}, {"Y", FiniteOrNull(v(1))}, {"Z", FiniteOrNull(v(2))}};
}

// A camera's fields of the contract and its extras.
ResultCamera MakeResultCamera(const CalibrationData& data, const CalibrationReport& report,
                              const CameraAdjustment& c) {
  const AdjustmentResult& a = report.adjustment;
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
  rc.extra["sigma_px"] = FiniteOrNull(c.sigma_px);
  rc.extra["downweighted"] = c.downweighted;
  rc.extra["rejected"] = c.rejected;
  if (a.method == Method::kRig) {
    rc.extra["relative_sigma"] = {{"T_mm", JsonVec3(c.relative_sigma.head<3>())},
                                  {"phi_omega_kappa_deg", JsonVec3(c.relative_sigma.tail<3>())}};
  }
  json corr = json::array();
  for (int i = 0; i < c.interior.size(); ++i) {
    json row = json::array();
    for (int j = 0; j < c.interior.size(); ++j)
      row.push_back(FiniteOrNull(c.interior_correlation(i, j)));
    corr.push_back(row);
  }
  rc.extra["interior_correlation"] = corr;
  if (report.check_points) {
    const auto cam = static_cast<size_t>(c.index);
    const Eigen::Vector3d& r = report.check_points->camera_rms_mm[cam];
    rc.extra["check_points"] = {{"count", report.check_points->camera_count[cam]},
                                {"rms_mm", JsonXyz(r)}};
  }
  return rc;
}

json RejectedPointsJson(const CalibrationData& data, const AdjustmentResult& a) {
  json rejected = json::array();
  for (const RejectedPoint& r : a.rejected) {
    rejected.push_back(
        {{"epoch", data.epochs[static_cast<size_t>(r.epoch)].id},
         {"batch", data.batch_names.empty()
                       ? std::string()
                       : data.batch_names[static_cast<size_t>(
                             data.epochs[static_cast<size_t>(r.epoch)].batch)]},
         {"camera", r.camera},
         {"code", FormatExternalCode(r.code)},
         {"residual_px", {FiniteOrNull(r.residual_px.x()), FiniteOrNull(r.residual_px.y())}}});
  }
  return rejected;
}

// The adjustment's figures, its outcome and its rejected and weighted points.
void FillAdjustment(const CalibrationData& data, const CalibrationReport& report,
                    ResultAdjustment* out) {
  const AdjustmentResult& a = report.adjustment;
  out->observations = a.observations;
  out->unknowns = a.unknowns;
  out->dof = a.dof;
  out->sigma0_px = a.sigma0_px;
  out->iterations = a.iterations;
  out->rejected = static_cast<int>(a.rejected.size());
  out->extra["termination"] = a.TerminationText();
  out->extra["reweightings"] = a.reweightings;
  out->extra["covariance"] = a.covariance_ok;
  const auto corr = a.LargestInteriorCorrelation();
  out->extra["largest_interior_correlation"] = {
      {"camera", corr.camera},
      {"a", std::string(InteriorParamNames(corr.model)[static_cast<size_t>(corr.a)])},
      {"b", std::string(InteriorParamNames(corr.model)[static_cast<size_t>(corr.b)])},
      {"value", FiniteOrNull(corr.value)}};
  out->extra["rejected_points"] = RejectedPointsJson(data, a);
  if (!a.adjusted_control.empty()) {
    json points = json::array();
    for (const AdjustedControlPoint& p : a.adjusted_control) {
      points.push_back({{"code", FormatExternalCode(p.code)},
                        {"surveyed_mm", JsonVec3(p.surveyed_mm)},
                        {"adjusted_mm", JsonVec3(p.adjusted_mm)},
                        {"sigma_apriori_mm", FiniteOrNull(p.sigma_apriori_mm)},
                        {"sigma_mm", JsonVec3(p.sigma_mm)}});
    }
    out->extra["weighted_control_points"] = points;
  }
  out->extra["warnings"] = report.warnings;
}

json CheckPointJson(const CheckPointResult& p) {
  json rays_rejected = json::array();
  for (const RejectedCheckObservation& r : p.rejected) {
    rays_rejected.push_back(
        {{"image", r.image},
         {"camera", r.camera},
         {"residual_px", {FiniteOrNull(r.residual_px.x()), FiniteOrNull(r.residual_px.y())}},
         {"normalised", FiniteOrNull(r.normalised)},
         {"critical", FiniteOrNull(r.critical)}});
  }
  json point = {
      {"code", FormatExternalCode(p.code)},
      {"surveyed_mm", JsonVec3(p.surveyed_mm)},
      {"intersected_mm", p.intersected_mm ? JsonVec3(*p.intersected_mm) : json(nullptr)},
      {"diff_mm", p.intersected_mm ? JsonVec3(*p.intersected_mm - p.surveyed_mm) : json(nullptr)},
      {"rays", p.rays},
      {"rejected", rays_rejected}};
  if (!p.intersected_mm) point["why"] = p.why;
  return point;
}

// The check points' figures, each point and each camera's; NaN without.
void FillCheckPoints(const CalibrationReport& report, ResultCheckPoints* out) {
  if (!report.check_points) {
    out->rms_mm.fill(kNaN);
    return;
  }
  out->count = report.check_points->count;
  out->rms_mm = report.check_points->rms_mm;
  out->extra["mode"] = std::string(CheckPointModeName(report.check_points->mode));
  json codes = json::array();
  for (uint16_t c : report.check_codes) codes.push_back(FormatExternalCode(c));
  out->extra["codes"] = codes;
  const CheckPointReport& cp = *report.check_points;
  json points = json::array();
  for (const CheckPointResult& p : cp.points) points.push_back(CheckPointJson(p));
  out->extra["points"] = points;
  json per_camera = json::array();
  for (size_t cam = 0; cam < cp.camera_count.size(); ++cam) {
    const Eigen::Vector3d& r = cp.camera_rms_mm[cam];
    per_camera.push_back({{"index", cam}, {"count", cp.camera_count[cam]}, {"rms_mm", JsonXyz(r)}});
  }
  out->extra["per_camera"] = per_camera;
  out->extra["critical_normalised"] = {{"rank2", cp.intersection.critical_2d},
                                       {"rank1", cp.intersection.critical_1d}};
}

// One method's batch analysis: per batch σ0 and relative orientations, and
// their spread per camera.
json BatchMethodJson(const BatchStability& batches, const BatchStability::PerMethod& per) {
  json m = json::object();
  json per_batch = json::array();
  for (size_t b = 0; b < per.per_batch.size(); ++b) {
    json cams = json::array();
    for (size_t cam = 0; cam < per.per_batch[b].size(); ++cam) {
      const auto& e = per.per_batch[b][cam];
      if (!e) continue;
      cams.push_back({{"index", cam},
                      {"T_mm", JsonVec3(e->head<3>())},
                      {"phi_omega_kappa_deg", JsonVec3(e->tail<3>())}});
    }
    per_batch.push_back({{"batch", batches.batches[b]},
                         {"sigma0_px", FiniteOrNull(per.sigma0_px[b])},
                         {"cameras", cams}});
  }
  m["per_batch"] = per_batch;
  json spread = json::array();
  for (size_t cam = 0; cam < per.spread.size(); ++cam) {
    spread.push_back({{"index", cam},
                      {"T_mm", JsonVec3(per.spread[cam].head<3>())},
                      {"phi_omega_kappa_deg", JsonVec3(per.spread[cam].tail<3>())}});
  }
  m["spread"] = spread;
  return m;
}

}  // namespace

CalibrationResult MakeCalibrationResult(const CalibrationData& data,
                                        const CalibrationReport& report) {
  const AdjustmentResult& a = report.adjustment;
  CalibrationResult out;
  out.method = std::string(MethodName(a.method));
  out.master = a.master;
  for (const CameraAdjustment& c : a.cameras)
    out.cameras.push_back(MakeResultCamera(data, report, c));
  FillAdjustment(data, report, &out.adjustment);
  FillCheckPoints(report, &out.check_points);
  if (report.batches) {
    json batches = json::object();
    batches["names"] = report.batches->batches;
    for (const auto& [name, per] :
         {std::pair<std::string, const BatchStability::PerMethod*>{"rig", &report.batches->rig},
          {"single", &report.batches->single}}) {
      batches[name] = BatchMethodJson(*report.batches, *per);
    }
    out.extra["batches"] = batches;
  }
  if (a.field) out.extra["field"] = FieldEstimateJson(data, *a.field);
  return out;
}

nlohmann::json FieldEstimateJson(const CalibrationData& data, const FieldEstimate& field) {
  const auto number = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  json points = json::array();
  for (const FieldEstimate::Point& p : field.points) {
    points.push_back(
        {{"code", FormatExternalCode(p.code)},
         {"xyz_mm", {p.xyz_mm.x(), p.xyz_mm.y(), p.xyz_mm.z()}},
         {"sigma_mm", {number(p.sigma_mm.x()), number(p.sigma_mm.y()), number(p.sigma_mm.z())}},
         {"off_nominal_mm", {p.off_nominal_mm.x(), p.off_nominal_mm.y(), p.off_nominal_mm.z()}},
         {"rays", p.rays}});
  }
  json planes = json::array();
  for (const FieldEstimate::Plane& p : field.planes) {
    json r = json::array();
    for (int i = 0; i < 3; ++i)
      r.push_back({p.world_from_plane.rotation(i, 0), p.world_from_plane.rotation(i, 1),
                   p.world_from_plane.rotation(i, 2)});
    const Eigen::Vector3d& t = p.world_from_plane.translation;
    planes.push_back({{"name", p.name},
                      {"R", r},
                      {"T_mm", {t.x(), t.y(), t.z()}},
                      {"flatness_rms_mm", p.flatness_rms_mm},
                      {"points", p.points}});
  }
  json distances = json::array();
  for (const FieldEstimate::Distance& d : field.distances) {
    distances.push_back({{"a", FormatExternalCode(d.a)},
                         {"b", FormatExternalCode(d.b)},
                         {"given_mm", d.given_mm},
                         {"sigma_mm", d.sigma_mm},
                         {"estimated_mm", d.estimated_mm},
                         {"residual_mm", d.residual_mm()}});
  }
  return {{"surveyed", false},
          {"frame", "plane '" + (data.planes.empty() ? std::string() : data.planes[0]) +
                        "': X along +u, Y along -v, Z towards the viewer, origin at its (u, v) "
                        "= (0, 0)"},
          {"sigma",
           "of the field's shape: free network, the object frame's own uncertainty "
           "not included"},
          {"scale_sigma_ppm", number(field.scale_sigma_ppm)},
          {"nominal_sigma_factor",
           {{"in_plane", field.nominal_sigma_factor_in},
            {"across", field.nominal_sigma_factor_across},
            {"redundancy_in_plane", field.nominal_redundancy_in},
            {"redundancy_across", field.nominal_redundancy_across}}},
          {"points", points},
          {"planes", planes},
          {"distances", distances}};
}

Field SurveyedFieldFromEstimate(const Field& nominal, const FieldEstimate& estimate) {
  Field out;
  out.pitch_mm = nominal.pitch_mm;
  out.coded_radius_mm = nominal.coded_radius_mm;
  out.common_side_mm = nominal.common_side_mm;
  for (const FieldEstimate::Point& p : estimate.points) {
    const FieldMarker* m = nominal.FindByCode(p.code);
    if (!m) continue;
    FieldMarker s;
    s.code = m->code;
    s.kind = m->kind;
    s.internal = m->internal;
    s.position = p.xyz_mm;
    if (p.sigma_mm.allFinite()) {
      s.sigma_xyz_mm = p.sigma_mm;
      s.sigma_mm = std::sqrt(p.sigma_mm.squaredNorm() / 3.0);
    }
    if (m->on_plane) {
      const Eigen::Matrix3d& r = estimate.planes.at(m->on_plane->plane).world_from_plane.rotation;
      s.normal = r.col(2);
      s.u_axis = r.col(0);
    }
    out.markers.push_back(s);
  }
  // The coded markers the images never showed are kept, without coordinates.
  for (const FieldMarker& m : nominal.markers) {
    if (m.kind != MarkerKind::kCoded) continue;
    const bool written = std::any_of(out.markers.begin(), out.markers.end(),
                                     [&](const FieldMarker& s) { return s.code == m.code; });
    if (written) continue;
    FieldMarker s;
    s.code = m.code;
    s.kind = m.kind;
    s.internal = m.internal;
    out.markers.push_back(s);
  }
  out.Reindex();
  return out;
}

}  // namespace rigcal
