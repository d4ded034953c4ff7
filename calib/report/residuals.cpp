// SPDX-License-Identifier: Apache-2.0
#include "calib/report/residuals.h"

#include "calib/model/lens_models.h"

#include <cmath>
#include <limits>

#include "calib/field/field.h"
#include "util/atomic_file.h"
#include "util/checked_file.h"

namespace rigcal {
namespace {

using nlohmann::json;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Rounded to `decimals` so the sidecar stays a few MB at 8 cameras x 40
// epochs: a tenth of a micro-pixel is far below anything plotted.
json Rounded(double v, int decimals) {
  if (!std::isfinite(v)) return nullptr;
  const double scale = std::pow(10.0, decimals);
  return std::round(v * scale) / scale;
}

json RigidToJson(const Rigid3d& r) {
  json rows = json::array();
  for (int i = 0; i < 3; ++i) {
    rows.push_back({Rounded(r.rotation(i, 0), 10), Rounded(r.rotation(i, 1), 10),
                    Rounded(r.rotation(i, 2), 10)});
  }
  return {
      {"R", rows},
      {"Xs_mm",
       {Rounded(r.translation(0), 6), Rounded(r.translation(1), 6), Rounded(r.translation(2), 6)}}};
}

// Reading: every failure names the source and the key.
struct Reader {
  std::string source;
  std::string error;

  bool Fail(const std::string& where, const std::string& what) {
    if (error.empty()) error = source + ": " + where + ": " + what;
    return false;
  }
  bool Number(const json& j, const std::string& where, double* v) {
    if (j.is_null()) {
      *v = kNaN;
      return true;
    }
    if (!j.is_number()) return Fail(where, "is not a number");
    *v = j.get<double>();
    return true;
  }
  bool Int(const json& j, const std::string& where, int* v) {
    if (!j.is_number_integer()) return Fail(where, "is not an integer");
    *v = j.get<int>();
    return true;
  }
  bool Array(const json& j, const std::string& where, size_t size) {
    if (!j.is_array() || (size > 0 && j.size() != size))
      return Fail(where,
                  size > 0 ? "is not an array of " + std::to_string(size) : "is not an array");
    return true;
  }
  bool Rigid(const json& j, const std::string& where, Rigid3d* r) {
    if (!j.is_object() || !j.contains("R") || !j.contains("Xs_mm"))
      return Fail(where, "needs R and Xs_mm");
    if (!Array(j["R"], where + ".R", 3)) return false;
    for (int i = 0; i < 3; ++i) {
      const std::string w = where + ".R[" + std::to_string(i) + "]";
      if (!Array(j["R"][static_cast<size_t>(i)], w, 3)) return false;
      for (int k = 0; k < 3; ++k) {
        if (!Number(j["R"][static_cast<size_t>(i)][static_cast<size_t>(k)], w, &r->rotation(i, k)))
          return false;
      }
    }
    if (!Array(j["Xs_mm"], where + ".Xs_mm", 3)) return false;
    for (int k = 0; k < 3; ++k) {
      if (!Number(j["Xs_mm"][static_cast<size_t>(k)], where + ".Xs_mm", &r->translation(k)))
        return false;
    }
    return true;
  }
};

}  // namespace

ResidualsData MakeResiduals(const CalibrationData& data, const CalibrationReport& report) {
  const AdjustmentResult& a = report.adjustment;
  ResidualsData out;
  out.planar_target = data.planar_target;
  out.result_observations = a.observations;
  out.result_unknowns = a.unknowns;
  out.result_sigma0_px = a.sigma0_px;
  for (size_t e = 0; e < data.epochs.size(); ++e) {
    const ObservedEpoch& epoch = data.epochs[e];
    ResidualEpoch re;
    re.id = epoch.id;
    if (static_cast<size_t>(epoch.batch) < data.batch_names.size())
      re.batch = data.batch_names[static_cast<size_t>(epoch.batch)];
    if (e < a.world_from_master.size()) re.world_from_master = a.world_from_master[e];
    out.epochs.push_back(re);
    for (const Shot& shot : epoch.shots) {
      if (e >= a.world_from_cam.size()) continue;
      const auto& pose = a.world_from_cam[e].at(static_cast<size_t>(shot.camera));
      if (!pose) continue;
      out.shots.push_back({static_cast<int>(e), shot.camera, shot.image, *pose});
    }
  }
  out.observations.reserve(a.residuals.size());
  for (const ObservationResidual& r : a.residuals) {
    out.observations.push_back(
        {r.epoch, r.camera, FormatExternalCode(r.code), r.pixel, r.residual_px, r.weight});
  }
  for (const CameraAdjustment& c : a.cameras) {
    const int n = c.interior.size();
    ParameterCovariance compact(n + 6, n + 6);
    compact.topLeftCorner(n, n) = c.covariance.topLeftCorner(n, n);
    compact.topRightCorner(n, 6) = c.covariance.block(0, kMaxInteriorParams, n, 6);
    compact.bottomLeftCorner(6, n) = c.covariance.block(kMaxInteriorParams, 0, 6, n);
    compact.bottomRightCorner<6, 6>() = c.covariance.bottomRightCorner<6, 6>();
    if (a.covariance_ok && compact.allFinite()) {
      out.covariance.emplace_back(compact);
    } else {
      out.covariance.emplace_back(std::nullopt);
    }
  }
  for (const auto& [code, point] : data.control) {
    out.control_points.emplace_back(FormatExternalCode(code), point.position);
  }
  std::sort(out.control_points.begin(), out.control_points.end(),
            [](const auto& x, const auto& y) { return x.first < y.first; });
  for (uint16_t code : report.check_codes) out.check_codes.push_back(FormatExternalCode(code));
  return out;
}

bool BelongsTo(const ResidualsData& residuals, const CalibrationResult& result) {
  const double s = result.adjustment.sigma0_px;
  return residuals.result_observations == result.adjustment.observations &&
         residuals.result_unknowns == result.adjustment.unknowns &&
         std::abs(residuals.result_sigma0_px - s) <= 1e-9 * std::max(std::abs(s), 1e-12);
}

json ResidualsToJson(const ResidualsData& r) {
  json out = {{"format", std::string(kResidualsFormat)},
              {"planar_target", r.planar_target},
              {"result",
               {{"observations", r.result_observations},
                {"unknowns", r.result_unknowns},
                {"sigma0_px",
                 std::isfinite(r.result_sigma0_px) ? json(r.result_sigma0_px) : json(nullptr)}}}};
  json epochs = json::array();
  for (const ResidualEpoch& e : r.epochs) {
    json j = {{"id", e.id}, {"batch", e.batch}};
    if (e.world_from_master) j["world_from_master"] = RigidToJson(*e.world_from_master);
    epochs.push_back(j);
  }
  out["epochs"] = epochs;
  json shots = json::array();
  for (const ResidualShot& s : r.shots) {
    shots.push_back({{"epoch", s.epoch},
                     {"camera", s.camera},
                     {"image", s.image},
                     {"world_from_cam", RigidToJson(s.world_from_cam)}});
  }
  out["shots"] = shots;
  json rows = json::array();
  for (const ResidualObservation& o : r.observations) {
    rows.push_back({o.epoch, o.camera, o.code, Rounded(o.pixel.x(), 3), Rounded(o.pixel.y(), 3),
                    Rounded(o.residual_px.x(), 5), Rounded(o.residual_px.y(), 5),
                    Rounded(o.weight, 4)});
  }
  out["observations"] = {
      {"columns", {"epoch", "camera", "code", "col", "row", "vx_px", "vy_px", "weight"}},
      {"rows", rows}};
  json cameras = json::array();
  for (size_t i = 0; i < r.covariance.size(); ++i) {
    json cov = nullptr;
    if (r.covariance[i]) {
      cov = json::array();
      const auto size = r.covariance[i]->rows();
      for (Eigen::Index a = 0; a < size; ++a) {
        json row = json::array();
        for (Eigen::Index b = 0; b < size; ++b) {
          const double v = (*r.covariance[i])(a, b);
          row.push_back(std::isfinite(v) ? json(v) : json(nullptr));
        }
        cov.push_back(row);
      }
    }
    cameras.push_back({{"index", i}, {"covariance", cov}});
  }
  out["cameras"] = cameras;
  json control = json::array();
  for (const auto& [code, p] : r.control_points) {
    control.push_back(
        {{"code", code}, {"mm", {Rounded(p(0), 4), Rounded(p(1), 4), Rounded(p(2), 4)}}});
  }
  out["control_points"] = control;
  out["check_codes"] = r.check_codes;
  return out;
}

Expected<ResidualsData> ResidualsFromJson(const json& j, const std::string& source) {
  Reader rd{source, {}};
  ResidualsData r;
  if (!j.is_object() || j.value("format", std::string()) != kResidualsFormat) {
    return MakeError(source + ": format: not " + std::string(kResidualsFormat));
  }
  r.planar_target = j.value("planar_target", false);
  if (j.contains("result") && j["result"].is_object()) {
    const json& res = j["result"];
    r.result_observations = res.value("observations", -1);
    r.result_unknowns = res.value("unknowns", -1);
    if (res.contains("sigma0_px") && res["sigma0_px"].is_number())
      r.result_sigma0_px = res["sigma0_px"].get<double>();
  }
  for (const char* key : {"epochs", "shots", "observations", "cameras", "control_points"}) {
    if (!j.contains(key)) return MakeError(source + ": " + key + ": is missing");
  }
  if (!rd.Array(j["epochs"], "epochs", 0)) return MakeError(rd.error);
  for (size_t e = 0; e < j["epochs"].size(); ++e) {
    const json& je = j["epochs"][e];
    const std::string where = "epochs[" + std::to_string(e) + "]";
    if (!je.is_object() || !je.contains("id") || !je["id"].is_string())
      return MakeError(source + ": " + where + ".id: is missing");
    ResidualEpoch re;
    re.id = je["id"].get<std::string>();
    re.batch = je.value("batch", std::string());
    if (je.contains("world_from_master")) {
      Rigid3d m;
      if (!rd.Rigid(je["world_from_master"], where + ".world_from_master", &m))
        return MakeError(rd.error);
      re.world_from_master = m;
    }
    r.epochs.push_back(re);
  }
  const int num_epochs = static_cast<int>(r.epochs.size());
  if (!rd.Array(j["shots"], "shots", 0)) return MakeError(rd.error);
  for (size_t s = 0; s < j["shots"].size(); ++s) {
    const json& js = j["shots"][s];
    const std::string where = "shots[" + std::to_string(s) + "]";
    ResidualShot shot;
    if (!js.is_object() || !js.contains("epoch") || !js.contains("camera") ||
        !js.contains("world_from_cam"))
      return MakeError(source + ": " + where + ": needs epoch, camera and world_from_cam");
    if (!rd.Int(js["epoch"], where + ".epoch", &shot.epoch) ||
        !rd.Int(js["camera"], where + ".camera", &shot.camera) ||
        !rd.Rigid(js["world_from_cam"], where + ".world_from_cam", &shot.world_from_cam))
      return MakeError(rd.error);
    if (shot.epoch < 0 || shot.epoch >= num_epochs || shot.camera < 0)
      return MakeError(source + ": " + where + ": epoch or camera out of range");
    shot.image = js.value("image", std::string());
    r.shots.push_back(shot);
  }
  const json& obs = j["observations"];
  if (!obs.is_object() || !obs.contains("rows") || !obs["rows"].is_array())
    return MakeError(source + ": observations.rows: is missing");
  r.observations.reserve(obs["rows"].size());
  for (size_t i = 0; i < obs["rows"].size(); ++i) {
    const json& row = obs["rows"][i];
    const std::string where = "observations.rows[" + std::to_string(i) + "]";
    if (!rd.Array(row, where, 8)) return MakeError(rd.error);
    ResidualObservation o;
    if (!rd.Int(row[0], where, &o.epoch) || !rd.Int(row[1], where, &o.camera))
      return MakeError(rd.error);
    if (o.epoch < 0 || o.epoch >= num_epochs || o.camera < 0)
      return MakeError(source + ": " + where + ": epoch or camera out of range");
    if (!row[2].is_string()) return MakeError(source + ": " + where + ": code is not a string");
    o.code = row[2].get<std::string>();
    if (!rd.Number(row[3], where, &o.pixel.x()) || !rd.Number(row[4], where, &o.pixel.y()) ||
        !rd.Number(row[5], where, &o.residual_px.x()) ||
        !rd.Number(row[6], where, &o.residual_px.y()) || !rd.Number(row[7], where, &o.weight))
      return MakeError(rd.error);
    r.observations.push_back(o);
  }
  if (!rd.Array(j["cameras"], "cameras", 0)) return MakeError(rd.error);
  for (size_t c = 0; c < j["cameras"].size(); ++c) {
    const json& jc = j["cameras"][c];
    const std::string where = "cameras[" + std::to_string(c) + "].covariance";
    if (!jc.is_object() || !jc.contains("covariance") || jc["covariance"].is_null()) {
      r.covariance.emplace_back(std::nullopt);
      continue;
    }
    if (!rd.Array(jc["covariance"], where, 0)) return MakeError(rd.error);
    // n interior parameters of some lens model, then the 6 relative.
    const auto size = static_cast<int>(jc["covariance"].size());
    bool known = false;
    ForEachLensModel([&]<typename Lens>(LensTag<Lens>) { known |= Lens::kNumParams + 6 == size; });
    if (!known) {
      return MakeError(where + ": " + std::to_string(size) +
                       " rows, not a lens model's parameters and 6 relative ones");
    }
    ParameterCovariance cov(size, size);
    for (int a = 0; a < size; ++a) {
      const json& row = jc["covariance"][static_cast<size_t>(a)];
      if (!rd.Array(row, where, static_cast<size_t>(size))) return MakeError(rd.error);
      for (int b = 0; b < size; ++b) {
        if (!rd.Number(row[static_cast<size_t>(b)], where, &cov(a, b))) return MakeError(rd.error);
      }
    }
    r.covariance.emplace_back(cov);
  }
  if (!rd.Array(j["control_points"], "control_points", 0)) return MakeError(rd.error);
  for (size_t i = 0; i < j["control_points"].size(); ++i) {
    const json& p = j["control_points"][i];
    const std::string where = "control_points[" + std::to_string(i) + "]";
    if (!p.is_object() || !p.contains("code") || !p["code"].is_string() || !p.contains("mm") ||
        !rd.Array(p["mm"], where + ".mm", 3))
      return MakeError(rd.error.empty() ? source + ": " + where + ": needs code and mm" : rd.error);
    Eigen::Vector3d x;
    for (int k = 0; k < 3; ++k) {
      if (!rd.Number(p["mm"][static_cast<size_t>(k)], where + ".mm", &x(k)))
        return MakeError(rd.error);
    }
    r.control_points.emplace_back(p["code"].get<std::string>(), x);
  }
  if (j.contains("check_codes") && j["check_codes"].is_array()) {
    for (const json& c : j["check_codes"]) {
      if (c.is_string()) r.check_codes.push_back(c.get<std::string>());
    }
  }
  return r;
}

std::filesystem::path ResidualsPathFor(const std::filesystem::path& result) {
  std::filesystem::path p = result;
  if (p.extension() == ".json") p.replace_extension();
  p += ".residuals.json";
  return p;
}

Status WriteResiduals(const std::filesystem::path& path, const ResidualsData& residuals) {
  if (const Status s = RefuseToReplaceForeign(path, kResidualsFormat,
                                              "a rigcal residuals sidecar (rigcal.residuals/1)");
      !s.ok())
    return s;
  return WriteFileAtomically(path, ResidualsToJson(residuals).dump());
}

Expected<ResidualsData> ReadResiduals(const std::filesystem::path& path) {
  const auto text = ReadFile(path);
  if (!text.ok()) return text.failure();
  json j;
  try {
    j = json::parse(*text);
  } catch (const json::parse_error& e) {
    // The position, not nlohmann's text ("[json.exception.parse_error.101] ...").
    return MakeError(path.string() + ": not valid JSON (at byte " + std::to_string(e.byte) + ")");
  }
  return ResidualsFromJson(j, path.string());
}

}  // namespace rigcal
