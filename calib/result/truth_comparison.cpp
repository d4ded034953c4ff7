// SPDX-License-Identifier: Apache-2.0
#include "calib/result/truth_comparison.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>

#include "calib/field/field.h"
#include "calib/model/lens_models.h"

namespace rigcal {
namespace {

using nlohmann::json;

constexpr std::array<const char*, 6> kRelativeNames = {"Tx", "Ty", "Tz", "phi", "omega", "kappa"};

// The number at `object[key]`, or an error naming path.key.
Expected<double> Number(const json& object, const std::string& key, const std::string& path) {
  if (!object.is_object()) return MakeError(path + ": is not an object");
  const auto it = object.find(key);
  if (it == object.end()) return MakeError(path + "." + key + ": is missing");
  if (!it->is_number()) return MakeError(path + "." + key + ": is not a number");
  return it->get<double>();
}

Expected<std::array<double, 3>> Triple(const json& object, const std::string& key,
                                       const std::string& path) {
  const auto it = object.is_object() ? object.find(key) : object.end();
  if (it == object.end()) return MakeError(path + "." + key + ": is missing");
  if (!it->is_array() || it->size() != 3 || !(*it)[0].is_number() || !(*it)[1].is_number() ||
      !(*it)[2].is_number()) {
    return MakeError(path + "." + key + ": is not three numbers");
  }
  return std::array<double, 3>{(*it)[0].get<double>(), (*it)[1].get<double>(),
                               (*it)[2].get<double>()};
}

// Angle difference in (-180, 180] degrees.
double AngleDifference(double a, double b) {
  double d = std::fmod(a - b, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d <= -180.0) d += 360.0;
  return d;
}

}  // namespace

int TruthComparison::Within(double k) const {
  int n = 0;
  for (const ParameterError& p : parameters) n += std::abs(p.z()) <= k;
  return n;
}

const ParameterError* TruthComparison::Largest() const {
  const ParameterError* worst = nullptr;
  for (const ParameterError& p : parameters) {
    if (!worst || std::abs(p.z()) > std::abs(worst->z())) worst = &p;
  }
  return worst;
}

Expected<TruthComparison> CompareWithTruth(const CalibrationResult& result, const json& truth,
                                           const std::string& source) {
  auto fail = [&](const std::string& what) { return MakeError(source + ": " + what); };
  if (!truth.is_object() || truth.value("format", std::string()) != "rigcal.sim-truth/1") {
    return fail("format: not \"rigcal.sim-truth/1\" (the truth.json of rigcal simulate)");
  }
  const auto cameras = truth.find("cameras");
  if (cameras == truth.end() || !cameras->is_array()) return fail("cameras: is missing");
  if (truth.value("master", 0) != result.master) {
    return fail(fmt::format("master: camera {}, the result's is {}", truth.value("master", 0),
                            result.master));
  }
  TruthComparison out;
  out.relative_sigma_kind = result.method == "single" ? "spread" : "sigma";
  for (const ResultCamera& c : result.cameras) {
    if (c.index < 0 || static_cast<size_t>(c.index) >= cameras->size()) {
      return fail(
          fmt::format("cameras: has {}, no camera {} of the result", cameras->size(), c.index));
    }
    const json& t = (*cameras)[static_cast<size_t>(c.index)];
    const std::string path = fmt::format("cameras[{}]", c.index);
    const auto interior = t.find("interior");
    if (interior == t.end()) return fail(path + ".interior: is missing");
    const auto names = InteriorParamNames(c.interior.model);
    for (int k = 0; k < c.interior.size(); ++k) {
      const std::string name(names[static_cast<size_t>(k)]);
      const auto value = Number(*interior, name, path + ".interior");
      if (!value.ok()) return fail(value.error());
      const double sigma = c.interior_sigma[static_cast<size_t>(k)];
      if (!(sigma > 0.0)) continue;  // fixed or unknown
      out.parameters.push_back({c.index, name, c.interior[k], *value, sigma});
    }
    if (c.index == result.master) continue;
    const auto relative = t.find("relative");
    if (relative == t.end()) return fail(path + ".relative: is missing");
    const auto t_mm = Triple(*relative, "T_mm", path + ".relative");
    if (!t_mm.ok()) return fail(t_mm.error());
    const auto angles = Triple(*relative, "phi_omega_kappa_deg", path + ".relative");
    if (!angles.ok()) return fail(angles.error());
    // The result's sigma: relative_sigma of method B, the spread of method A.
    std::array<double, 6> sigma{};
    if (c.spread) {
      for (int k = 0; k < 3; ++k) {
        sigma[static_cast<size_t>(k)] = c.spread->t_mm(k);
        sigma[static_cast<size_t>(k + 3)] = c.spread->phi_omega_kappa_deg(k);
      }
    } else if (const auto rs = c.extra.find("relative_sigma"); rs != c.extra.end()) {
      const auto st = Triple(*rs, "T_mm", "relative_sigma");
      const auto sa = Triple(*rs, "phi_omega_kappa_deg", "relative_sigma");
      for (int k = 0; k < 3 && st.ok() && sa.ok(); ++k) {
        sigma[static_cast<size_t>(k)] = (*st)[static_cast<size_t>(k)];
        sigma[static_cast<size_t>(k + 3)] = (*sa)[static_cast<size_t>(k)];
      }
    }
    for (int k = 0; k < 6; ++k) {
      const size_t uk = static_cast<size_t>(k);
      if (!(sigma[uk] > 0.0)) continue;
      const double estimate = k < 3 ? c.t_mm(k) : c.phi_omega_kappa_deg(k - 3);
      const double value = k < 3 ? (*t_mm)[uk] : (*angles)[uk - 3];
      // Angles compared across the wrap: truth + the wrapped difference.
      const double truth_value = k < 3 ? value : estimate - AngleDifference(estimate, value);
      out.parameters.push_back({c.index, kRelativeNames[uk], estimate, truth_value, sigma[uk]});
    }
  }
  return out;
}

std::string FormatTruthComparison(const TruthComparison& c) {
  std::string s =
      "Against the truth (error = estimate - truth, z = error / sigma; relative orientation "
      "+- " +
      c.relative_sigma_kind + ")\n";
  s += fmt::format("{:>3} {:<6}{:>15}{:>15}{:>13}{:>12}{:>8}\n", "cam", "param", "estimate",
                   "truth", "error", "sigma", "z");
  for (const ParameterError& p : c.parameters) {
    s += fmt::format("{:>3} {:<6}{:>15.6e}{:>15.6e}{:>13.2e}{:>12.2e}{:>8.2f}{}\n", p.camera,
                     p.name, p.estimate, p.truth, p.error(), p.sigma, p.z(),
                     std::abs(p.z()) > 3.0 ? "  !" : "");
  }
  const double n = static_cast<double>(c.parameters.size());
  if (c.parameters.empty()) return s + "no adjusted parameter with a sigma to compare\n";
  s += fmt::format(
      "{} parameters: within 1 sigma {:.1f} %, 2 sigma {:.1f} %, 3 sigma {:.1f} %\n"
      "  (of normally distributed errors: 68.3, 95.4, 99.7 %)\n",
      c.parameters.size(), 100.0 * c.Within(1.0) / n, 100.0 * c.Within(2.0) / n,
      100.0 * c.Within(3.0) / n);
  const ParameterError* worst = c.Largest();
  s += fmt::format("largest |z|: {:.2f}, camera {} {}\n", std::abs(worst->z()), worst->camera,
                   worst->name);
  return s;
}

}  // namespace rigcal

namespace rigcal {

Expected<FieldComparison> CompareFieldPoints(const std::map<uint16_t, EstimatedPoint>& estimated,
                                             const std::map<uint16_t, Eigen::Vector3d>& truth) {
  std::vector<const EstimatedPoint*> points;
  std::vector<Eigen::Vector3d> true_xyz;
  for (const auto& [code, point] : estimated) {
    const auto t = truth.find(code);
    if (t == truth.end()) continue;
    points.push_back(&point);
    true_xyz.push_back(t->second);
  }
  if (points.size() < 4) {
    return MakeError(fmt::format("{} estimated point(s) with a true position; a similarity needs 4",
                                 points.size()));
  }
  const auto n = static_cast<Eigen::Index>(points.size());
  Eigen::Matrix3Xd from(3, n), to(3, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    from.col(k) = points[static_cast<size_t>(k)]->xyz_mm;
    to.col(k) = true_xyz[static_cast<size_t>(k)];
  }
  const Eigen::Matrix4d similarity = Eigen::umeyama(from, to, /*with_scaling=*/true);
  const Eigen::Matrix3d sr = similarity.topLeftCorner<3, 3>();
  const double scale = sr.col(0).norm();
  const Eigen::Matrix3d rotation = sr / scale;
  FieldComparison out;
  out.points = points.size();
  out.scale_ppm = (scale - 1.0) * 1e6;
  double sum = 0.0, ratio_sum = 0.0;
  int ratios = 0;
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Vector3d error = sr * from.col(k) + similarity.topRightCorner<3, 1>() - to.col(k);
    sum += error.squaredNorm();
    out.largest_mm = std::max(out.largest_mm, error.norm());
    // Back into the estimate's axes and scale, where its σ are stated.
    const Eigen::Vector3d local = rotation.transpose() * error / scale;
    const Eigen::Vector3d& sigma = points[static_cast<size_t>(k)]->sigma_mm;
    if (!(sigma.array() > 0.0).all() || !sigma.allFinite()) continue;
    for (int a = 0; a < 3; ++a) {
      ratio_sum += std::pow(local(a) / sigma(a), 2);
      ++ratios;
    }
  }
  out.rms_mm = std::sqrt(sum / static_cast<double>(n));
  if (ratios > 0) out.error_over_sigma_rms = std::sqrt(ratio_sum / ratios);
  return out;
}

Expected<std::optional<FieldComparison>> CompareResultField(
    const CalibrationResult& result, const std::map<uint16_t, Eigen::Vector3d>& truth,
    const std::string& source) {
  const auto field = result.extra.find("field");
  if (field == result.extra.end()) return std::optional<FieldComparison>();
  auto fail = [&](const std::string& what) { return MakeError(source + ": field." + what); };
  const auto points = field->find("points");
  if (!field->is_object() || points == field->end() || !points->is_array())
    return fail("points: is missing");
  std::map<uint16_t, EstimatedPoint> estimated;
  for (size_t i = 0; i < points->size(); ++i) {
    const json& p = (*points)[i];
    const std::string path = fmt::format("points[{}]", i);
    const auto code_text = p.is_object() ? p.find("code") : p.end();
    if (code_text == p.end() || !code_text->is_string()) return fail(path + ".code: is missing");
    const auto code = ParseExternalCode(code_text->get<std::string>());
    if (!code) return fail(path + ".code: not a code");
    const auto xyz = Triple(p, "xyz_mm", path);
    if (!xyz.ok()) return fail(xyz.error());
    EstimatedPoint e;
    e.xyz_mm = Eigen::Vector3d((*xyz)[0], (*xyz)[1], (*xyz)[2]);
    if (const auto s = p.find("sigma_mm"); s != p.end() && s->is_array() && s->size() == 3) {
      for (int a = 0; a < 3; ++a) {
        if ((*s)[static_cast<size_t>(a)].is_number())
          e.sigma_mm(a) = (*s)[static_cast<size_t>(a)].get<double>();
      }
    }
    estimated[*code] = e;
  }
  auto comparison = CompareFieldPoints(estimated, truth);
  if (!comparison.ok()) return MakeError(source + ": field: " + comparison.error());
  if (const auto s = field->find("scale_sigma_ppm"); s != field->end() && s->is_number())
    comparison->scale_sigma_ppm = s->get<double>();
  return std::optional<FieldComparison>(*comparison);
}

std::string FormatFieldComparison(const FieldComparison& c) {
  std::string s = fmt::format(
      "Field against the truth, after the similarity that maps it onto the truth:\n"
      "  {} points within {:.3f} mm RMS (largest {:.3f} mm)",
      c.points, c.rms_mm, c.largest_mm);
  if (std::isfinite(c.error_over_sigma_rms)) {
    s += fmt::format("; error/sigma RMS {:.2f} (honest: about 1)", c.error_over_sigma_rms);
  }
  s += fmt::format("\n  scale {:+.1f} ppm off the truth", c.scale_ppm);
  if (std::isfinite(c.scale_sigma_ppm))
    s += fmt::format(" (stated sigma {:.1f} ppm)", c.scale_sigma_ppm);
  return s + "\n";
}

}  // namespace rigcal
