// SPDX-License-Identifier: Apache-2.0
#include "calib/result/result.h"

#include <cmath>
#include <cstdio>
#include <limits>
#include <set>

#include "calib/model/lens_models.h"
#include "util/atomic_file.h"
#include "util/checked_file.h"

namespace rigcal {
namespace {

using nlohmann::json;

// NaN and infinity have no JSON spelling: they are written as null.
json Number(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json Vector(const Eigen::Vector3d& v) {
  return json::array({Number(v(0)), Number(v(1)), Number(v(2))});
}

void Merge(json* target, const json& extra) {
  if (!extra.is_object()) return;
  for (auto it = extra.begin(); it != extra.end(); ++it) {
    if (!target->contains(it.key())) (*target)[it.key()] = it.value();
  }
}

json Extra(const json& object, const std::set<std::string>& known) {
  json extra = json::object();
  for (auto it = object.begin(); it != object.end(); ++it) {
    if (!known.count(it.key())) extra[it.key()] = it.value();
  }
  return extra;
}

// Reading with paths in the error messages.
class Reader {
 public:
  explicit Reader(std::string source) : source_(std::move(source)) {}

  const std::string& error() const { return error_; }
  bool failed() const { return !error_.empty(); }

  const json* Child(const json& object, const std::string& key, const std::string& path,
                    bool required = true) {
    if (failed()) return nullptr;
    if (!object.is_object()) {
      Fail(path, "is not an object");
      return nullptr;
    }
    const auto it = object.find(key);
    if (it == object.end()) {
      if (required) Fail(Join(path, key), "is missing");
      return nullptr;
    }
    return &*it;
  }

  double Double(const json& object, const std::string& key, const std::string& path,
                bool nullable = false) {
    const json* v = Child(object, key, path);
    if (!v) return 0.0;
    if (v->is_null() && nullable) return std::numeric_limits<double>::quiet_NaN();
    if (!v->is_number()) {
      Fail(Join(path, key), "is not a number");
      return 0.0;
    }
    return v->get<double>();
  }

  int Int(const json& object, const std::string& key, const std::string& path) {
    const json* v = Child(object, key, path);
    if (!v) return 0;
    if (!v->is_number_integer()) {
      Fail(Join(path, key), "is not an integer");
      return 0;
    }
    return v->get<int>();
  }

  Eigen::Vector3d Vector3(const json& object, const std::string& key, const std::string& path) {
    const json* v = Child(object, key, path);
    Eigen::Vector3d out = Eigen::Vector3d::Zero();
    if (!v) return out;
    if (!v->is_array() || v->size() != 3) {
      Fail(Join(path, key), "is not an array of 3 numbers");
      return out;
    }
    for (int k = 0; k < 3; ++k) {
      const json& e = (*v)[static_cast<size_t>(k)];
      if (!e.is_number()) {
        Fail(Join(path, key) + "[" + std::to_string(k) + "]", "is not a number");
        return out;
      }
      out(k) = e.get<double>();
    }
    return out;
  }

  void Fail(const std::string& path, const std::string& what) {
    if (error_.empty()) error_ = source_ + ": " + path + ": " + what;
  }

  static std::string Join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

 private:
  std::string source_;
  std::string error_;
};

// The parameters of lens model `model` by their names.
json Interior(LensModelId model, const std::array<double, kMaxInteriorParams>& values) {
  json j = json::object();
  const auto names = InteriorParamNames(model);
  for (size_t k = 0; k < names.size(); ++k) j[std::string(names[k])] = Number(values[k]);
  return j;
}

// Wider than any sensor, narrow enough that width x height fits an int.
constexpr int kMaxImageSide = 1 << 15;

// A number for a message: short whatever it is (no 309-digit doubles).
std::string Shown(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.6g", v);
  return buf;
}
std::string Shown(int v) { return std::to_string(v); }

// The values the types let through and no calibration can have: the
// readers of report, export and compare rely on them (a camera, a master
// among the cameras, sizes and focal lengths above zero, rotations that are
// rotations, no negative sigma or count).
Status CheckValues(const CalibrationResult& r, const std::string& source) {
  const auto fail = [&](const std::string& path, const std::string& what) {
    return MakeError(source + ": " + path + ": " + what);
  };
  if (r.cameras.empty()) return fail("cameras", "is empty (a calibration has a camera)");
  std::set<int> indices;
  for (size_t i = 0; i < r.cameras.size(); ++i) {
    const ResultCamera& c = r.cameras[i];
    const std::string path = "cameras[" + std::to_string(i) + "]";
    if (c.index < 0) return fail(path + ".index", Shown(c.index) + " is negative");
    if (!indices.insert(c.index).second)
      return fail(path + ".index", Shown(c.index) + " is another camera's too");
    if (c.geometry.width <= 0 || c.geometry.width > kMaxImageSide)
      return fail(path + ".width", Shown(c.geometry.width) + " px is not an image width (1 to " +
                                       Shown(kMaxImageSide) + ")");
    if (c.geometry.height <= 0 || c.geometry.height > kMaxImageSide)
      return fail(path + ".height", Shown(c.geometry.height) + " px is not an image height (1 to " +
                                        Shown(kMaxImageSide) + ")");
    if (!std::isfinite(c.geometry.pixel_size_mm) || c.geometry.pixel_size_mm <= 0.0)
      return fail(path + ".pixel_size_mm", Shown(c.geometry.pixel_size_mm) + " is not above 0");
    const auto names = InteriorParamNames(c.interior.model);
    for (int k = 0; k < c.interior.size(); ++k) {
      const std::string name(names[static_cast<size_t>(k)]);
      if (!std::isfinite(c.interior[k])) return fail(path + ".interior." + name, "is not finite");
      const double sigma = c.interior_sigma[static_cast<size_t>(k)];
      if (!std::isnan(sigma) && (!std::isfinite(sigma) || sigma < 0.0))
        return fail(path + ".interior_sigma." + name, Shown(sigma) + " is not a sigma (>= 0)");
    }
    // The focal lengths: f of the image-plane models, fx and fy of the pixel ones.
    const bool image_plane = MeasuresImagePlane(c.interior.model);
    for (int k : image_plane ? std::vector<int>{kF} : std::vector<int>{0, 1}) {
      if (c.interior[k] <= 0.0)
        return fail(path + ".interior." + std::string(names[static_cast<size_t>(k)]),
                    Shown(c.interior[k]) + " is not a focal length (> 0)");
    }
    if (!c.r.allFinite()) return fail(path + ".relative.R", "is not finite");
    if ((c.r.transpose() * c.r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
        c.r.determinant() <= 0.0)
      return fail(path + ".relative.R", "is not a rotation (orthonormal, determinant +1)");
    if (!c.t_mm.allFinite()) return fail(path + ".relative.T_mm", "is not finite");
    for (const auto& [key, v] :
         {std::pair{"x", c.rms_x_px}, std::pair{"y", c.rms_y_px}, std::pair{"xy", c.rms_xy_px}}) {
      if (!std::isnan(v) && (!std::isfinite(v) || v < 0.0))
        return fail(path + ".rms_px." + key, Shown(v) + " is not an RMS (>= 0)");
    }
    if (c.observations < 0)
      return fail(path + ".observations", Shown(c.observations) + " is negative");
  }
  if (!indices.count(r.master))
    return fail("master", Shown(r.master) + " is not the index of one of the cameras");
  const ResultAdjustment& a = r.adjustment;
  for (const auto& [key, v] :
       {std::pair{"observations", a.observations}, std::pair{"unknowns", a.unknowns},
        std::pair{"iterations", a.iterations}, std::pair{"rejected", a.rejected}}) {
    if (v < 0) return fail(std::string("adjustment.") + key, Shown(v) + " is negative");
  }
  if (!std::isnan(a.sigma0_px) && (!std::isfinite(a.sigma0_px) || a.sigma0_px < 0.0))
    return fail("adjustment.sigma0_px", Shown(a.sigma0_px) + " is not a sigma (>= 0)");
  if (r.check_points.count < 0)
    return fail("check_points.count", Shown(r.check_points.count) + " is negative");
  for (int k = 0; k < 3; ++k) {
    const double v = r.check_points.rms_mm(k);
    if (!std::isnan(v) && (!std::isfinite(v) || v < 0.0))
      return fail(std::string("check_points.rms_mm.") + "XYZ"[k],
                  Shown(v) + " is not an RMS (>= 0)");
  }
  return OkStatus();
}

}  // namespace

nlohmann::json CalibrationResultToJson(const CalibrationResult& result) {
  json root = json::object();
  root["format"] = std::string(kCalibrationFormat);
  root["method"] = result.method;
  root["master"] = result.master;
  json cameras = json::array();
  for (const ResultCamera& c : result.cameras) {
    json cam = json::object();
    cam["index"] = c.index;
    cam["width"] = c.geometry.width;
    cam["height"] = c.geometry.height;
    cam["pixel_size_mm"] = c.geometry.pixel_size_mm;
    // `model` only where it is not the default, as docs/formats.md says.
    if (c.interior.model != LensModelId::kFraser)
      cam["model"] = std::string(LensModelName(c.interior.model));
    cam["interior"] = Interior(c.interior.model, c.interior.params);
    cam["interior_sigma"] = Interior(c.interior.model, c.interior_sigma);
    json relative = json::object();
    json r = json::array();
    for (int i = 0; i < 3; ++i) r.push_back(Vector(c.r.row(i).transpose()));
    relative["R"] = r;
    relative["T_mm"] = Vector(c.t_mm);
    relative["phi_omega_kappa_deg"] = Vector(c.phi_omega_kappa_deg);
    if (c.spread) {
      relative["spread"] = {{"epochs", c.spread->epochs},
                            {"T_mm", Vector(c.spread->t_mm)},
                            {"phi_omega_kappa_deg", Vector(c.spread->phi_omega_kappa_deg)}};
    }
    cam["relative"] = relative;
    cam["rms_px"] = {
        {"x", Number(c.rms_x_px)}, {"y", Number(c.rms_y_px)}, {"xy", Number(c.rms_xy_px)}};
    cam["observations"] = c.observations;
    Merge(&cam, c.extra);
    cameras.push_back(cam);
  }
  root["cameras"] = cameras;
  const ResultAdjustment& a = result.adjustment;
  json adjustment = {
      {"observations", a.observations},   {"unknowns", a.unknowns},     {"dof", a.dof},
      {"sigma0_px", Number(a.sigma0_px)}, {"iterations", a.iterations}, {"rejected", a.rejected}};
  Merge(&adjustment, a.extra);
  root["adjustment"] = adjustment;
  json check = {{"count", result.check_points.count},
                {"rms_mm",
                 {{"X", Number(result.check_points.rms_mm(0))},
                  {"Y", Number(result.check_points.rms_mm(1))},
                  {"Z", Number(result.check_points.rms_mm(2))}}}};
  Merge(&check, result.check_points.extra);
  root["check_points"] = check;
  Merge(&root, result.extra);
  return root;
}

Expected<CalibrationResult> CalibrationResultFromJson(const nlohmann::json& root,
                                                      const std::string& source) {
  Reader rd(source);
  CalibrationResult result;
  if (!root.is_object()) return MakeError(source + ": not a JSON object");
  const json* format = rd.Child(root, "format", "");
  if (format && (!format->is_string() || format->get<std::string>() != kCalibrationFormat)) {
    rd.Fail("format", "is not \"" + std::string(kCalibrationFormat) + "\"");
  }
  const json* method = rd.Child(root, "method", "");
  if (method) {
    if (!method->is_string() || (*method != "rig" && *method != "single")) {
      rd.Fail("method", "is neither \"rig\" nor \"single\"");
    } else {
      result.method = method->get<std::string>();
    }
  }
  result.master = rd.Int(root, "master", "");
  const json* cameras = rd.Child(root, "cameras", "");
  if (cameras && !cameras->is_array()) rd.Fail("cameras", "is not an array");
  if (cameras && cameras->is_array()) {
    for (size_t i = 0; i < cameras->size() && !rd.failed(); ++i) {
      const json& cj = (*cameras)[i];
      const std::string path = "cameras[" + std::to_string(i) + "]";
      ResultCamera c;
      c.index = rd.Int(cj, "index", path);
      c.geometry.width = rd.Int(cj, "width", path);
      c.geometry.height = rd.Int(cj, "height", path);
      c.geometry.pixel_size_mm = rd.Double(cj, "pixel_size_mm", path);
      if (cj.is_object() && cj.contains("model")) {
        const json& model = cj["model"];
        const auto id = model.is_string() ? ParseLensModel(model.get<std::string>())
                                          : std::optional<LensModelId>();
        if (!id) {
          rd.Fail(path + ".model", "is not a lens model (" + LensModelNames() + ")");
        } else {
          c.interior.model = *id;
        }
      }
      const json* interior = rd.Child(cj, "interior", path);
      const json* sigma = rd.Child(cj, "interior_sigma", path);
      const auto names = InteriorParamNames(c.interior.model);
      for (int k = 0; k < c.interior.size() && interior && sigma && !rd.failed(); ++k) {
        const std::string name(names[static_cast<size_t>(k)]);
        c.interior[k] = rd.Double(*interior, name, path + ".interior");
        c.interior_sigma[static_cast<size_t>(k)] =
            rd.Double(*sigma, name, path + ".interior_sigma", true);
      }
      const json* rel = rd.Child(cj, "relative", path);
      if (rel) {
        const std::string rp = path + ".relative";
        const json* r = rd.Child(*rel, "R", rp);
        if (r && (!r->is_array() || r->size() != 3)) rd.Fail(rp + ".R", "is not a 3x3 array");
        for (int row = 0; r && r->is_array() && r->size() == 3 && row < 3; ++row) {
          const json holder = {{"row", (*r)[static_cast<size_t>(row)]}};
          c.r.row(row) =
              rd.Vector3(holder, "row", rp + ".R[" + std::to_string(row) + "]").transpose();
        }
        c.t_mm = rd.Vector3(*rel, "T_mm", rp);
        c.phi_omega_kappa_deg = rd.Vector3(*rel, "phi_omega_kappa_deg", rp);
        if (const json* spread = rd.Child(*rel, "spread", rp, false)) {
          ResultSpread s;
          s.epochs = rd.Int(*spread, "epochs", rp + ".spread");
          s.t_mm = rd.Vector3(*spread, "T_mm", rp + ".spread");
          s.phi_omega_kappa_deg = rd.Vector3(*spread, "phi_omega_kappa_deg", rp + ".spread");
          c.spread = s;
        }
      }
      if (const json* rms = rd.Child(cj, "rms_px", path)) {
        c.rms_x_px = rd.Double(*rms, "x", path + ".rms_px", true);
        c.rms_y_px = rd.Double(*rms, "y", path + ".rms_px", true);
        c.rms_xy_px = rd.Double(*rms, "xy", path + ".rms_px", true);
      }
      c.observations = rd.Int(cj, "observations", path);
      if (cj.is_object()) {
        c.extra = Extra(cj, {"index", "width", "height", "pixel_size_mm", "model", "interior",
                             "interior_sigma", "relative", "rms_px", "observations"});
      }
      result.cameras.push_back(std::move(c));
    }
  }
  if (const json* a = rd.Child(root, "adjustment", "")) {
    result.adjustment.observations = rd.Int(*a, "observations", "adjustment");
    result.adjustment.unknowns = rd.Int(*a, "unknowns", "adjustment");
    result.adjustment.dof = rd.Int(*a, "dof", "adjustment");
    result.adjustment.sigma0_px = rd.Double(*a, "sigma0_px", "adjustment", true);
    result.adjustment.iterations = rd.Int(*a, "iterations", "adjustment");
    result.adjustment.rejected = rd.Int(*a, "rejected", "adjustment");
    // The solver's outcome (docs/formats.md), kept with the extras; older files
    // have none.
    if (const json* t = rd.Child(*a, "termination", "adjustment", false); t && !t->is_string())
      rd.Fail("adjustment.termination", "is not a string");
    if (a->is_object()) {
      result.adjustment.extra =
          Extra(*a, {"observations", "unknowns", "dof", "sigma0_px", "iterations", "rejected"});
    }
  }
  if (const json* cp = rd.Child(root, "check_points", "")) {
    result.check_points.count = rd.Int(*cp, "count", "check_points");
    if (const json* rms = rd.Child(*cp, "rms_mm", "check_points")) {
      result.check_points.rms_mm = {rd.Double(*rms, "X", "check_points.rms_mm", true),
                                    rd.Double(*rms, "Y", "check_points.rms_mm", true),
                                    rd.Double(*rms, "Z", "check_points.rms_mm", true)};
    }
    if (cp->is_object()) result.check_points.extra = Extra(*cp, {"count", "rms_mm"});
  }
  if (rd.failed()) return MakeError(rd.error());
  if (const Status s = CheckValues(result, source); !s.ok()) return s.failure();
  result.extra =
      Extra(root, {"format", "method", "master", "cameras", "adjustment", "check_points"});
  return result;
}

Status CheckCalibrationResult(const CalibrationResult& result, const std::string& source) {
  const auto back = CalibrationResultFromJson(CalibrationResultToJson(result), source);
  if (!back.ok()) return back.failure();
  return OkStatus();
}

Status WriteCalibrationResult(const std::filesystem::path& path, const CalibrationResult& result) {
  if (const Status s = RefuseToReplaceForeign(path, kCalibrationFormat,
                                              "a rigcal result (rigcal.calibration/1)");
      !s.ok())
    return s;
  if (const Status s = CheckCalibrationResult(result, path.string()); !s.ok())
    return MakeError("not written, as no reader would take it: " + s.error());
  return WriteFileAtomically(path, CalibrationResultToJson(result).dump(2) + "\n");
}

const ResultCamera* CalibrationResult::FindCamera(int index) const {
  for (const ResultCamera& c : cameras) {
    if (c.index == index) return &c;
  }
  return nullptr;
}

Expected<CalibrationResult> ReadCalibrationResult(const std::filesystem::path& path) {
  const auto text = ReadFile(path);
  if (!text.ok()) return text.failure();
  const json root = json::parse(*text, nullptr, /*allow_exceptions=*/false);
  if (root.is_discarded()) return MakeError(path.string() + ": not valid JSON");
  return CalibrationResultFromJson(root, path.string());
}

}  // namespace rigcal
