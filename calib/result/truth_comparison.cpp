#include "calib/result/truth_comparison.h"

#include <fmt/format.h>

#include <array>
#include <cmath>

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
