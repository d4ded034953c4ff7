// SPDX-License-Identifier: Apache-2.0
#include "calib/adjust/model_comparison.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "calib/adjust/initialise.h"
#include "calib/model/lens_models.h"

namespace rigcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The band of an image point: its distance from the principal point over the
// half diagonal, in kNumRadiusBands bands, the last one open.
int RadiusBand(const CameraInterior& interior, const ImageGeometry& g,
               const Eigen::Vector2d& pixel) {
  const PinholeInterior p = PinholeOf(interior, g);
  double pc = 0.0, pr = 0.0;
  PixelFromImagePlane(g, p.x0, p.y0, &pc, &pr);
  const double half_diagonal = 0.5 * std::hypot(g.width - 1, g.height - 1);
  const double share = (pixel - Eigen::Vector2d(pc, pr)).norm() / half_diagonal;
  return std::clamp(static_cast<int>(share * kNumRadiusBands), 0, kNumRadiusBands - 1);
}

ModelFit FitModel(const CalibrationData& data, const CalibrateOptions& options, LensModelId model) {
  ModelFit fit;
  fit.model = model;
  const std::vector<LensModelId> models(static_cast<size_t>(data.num_cameras()), model);
  const auto start = Initialise(data, options.adjustment.master, options.resection, models);
  if (!start.ok()) {
    fit.error = start.error();
    return fit;
  }
  AdjustmentOptions adjustment = options.adjustment;
  adjustment.compute_covariance = false;
  // Parameters held fixed are named in one model's terms; another model's
  // indices mean other parameters, so the comparison frees them all.
  adjustment.fixed_for_all = {};
  adjustment.fixed_per_camera.clear();
  const auto result = Adjust(data, *start, adjustment);
  if (!result.ok()) {
    fit.error = result.error();
    return fit;
  }
  fit.ok = true;
  fit.sigma0_px = result->sigma0_px;
  fit.termination = result->TerminationText();
  fit.cameras.resize(result->cameras.size());
  std::vector<std::array<double, kNumRadiusBands>> sums(result->cameras.size());
  std::vector<double> total(result->cameras.size(), 0.0);
  for (const ObservationResidual& r : result->residuals) {
    if (!(r.weight > 0.0) || !r.residual_px.allFinite()) continue;
    const auto cam = static_cast<size_t>(r.camera);
    const CameraAdjustment& c = result->cameras[cam];
    const int band = RadiusBand(c.interior, data.cameras[cam], r.pixel);
    sums[cam][static_cast<size_t>(band)] += r.residual_px.squaredNorm();
    ++fit.cameras[cam].band_points[static_cast<size_t>(band)];
    total[cam] += r.residual_px.squaredNorm();
    ++fit.cameras[cam].observations;
  }
  for (size_t cam = 0; cam < result->cameras.size(); ++cam) {
    CameraModelFit& c = fit.cameras[cam];
    c.sigma_px = result->cameras[cam].sigma_px;
    c.rms_px = c.observations > 0 ? std::sqrt(total[cam] / c.observations) : kNaN;
    for (int b = 0; b < kNumRadiusBands; ++b) {
      const auto ub = static_cast<size_t>(b);
      c.band_rms_px[ub] =
          c.band_points[ub] > 0 ? std::sqrt(sums[cam][ub] / c.band_points[ub]) : kNaN;
    }
  }
  return fit;
}

// The outermost band of camera `cam` with points in every successful fit.
int OuterBand(const std::vector<ModelFit>& fits, size_t cam) {
  for (int b = kNumRadiusBands - 1; b >= 0; --b) {
    bool all = true;
    for (const ModelFit& f : fits) {
      if (f.ok && !(f.cameras[cam].band_points[static_cast<size_t>(b)] > 0)) all = false;
    }
    if (all) return b;
  }
  return 0;
}

bool Within(double value, double best) {
  return value <= best * (1.0 + kSigmaTolerance) + kSigmaFloorPx;
}

std::string BandName(int band) {
  return fmt::format("{:.0f}-{:.0f} %", 100.0 * band / kNumRadiusBands,
                     100.0 * (band + 1) / kNumRadiusBands);
}

}  // namespace

std::vector<std::string> SystematicResidualWarnings(const CalibrationData& data,
                                                    const AdjustmentResult& result) {
  constexpr int kCells = kResidualCells * kResidualCells;
  const size_t m = result.cameras.size();
  std::vector<std::array<Eigen::Vector2d, kCells>> sum(m);
  std::vector<std::array<int, kCells>> count(m);
  std::vector<double> square(m, 0.0);
  std::vector<int> points(m, 0);
  for (size_t cam = 0; cam < m; ++cam) {
    sum[cam].fill(Eigen::Vector2d::Zero());
    count[cam].fill(0);
  }
  for (const ObservationResidual& r : result.residuals) {
    if (!(r.weight > 0.0) || !r.residual_px.allFinite()) continue;
    const auto cam = static_cast<size_t>(r.camera);
    if (cam >= m || cam >= data.cameras.size()) continue;
    const ImageGeometry& g = data.cameras[cam];
    const int cx =
        std::clamp(static_cast<int>(r.pixel.x() * kResidualCells / g.width), 0, kResidualCells - 1);
    const int cy = std::clamp(static_cast<int>(r.pixel.y() * kResidualCells / g.height), 0,
                              kResidualCells - 1);
    sum[cam][static_cast<size_t>(cy * kResidualCells + cx)] += r.residual_px;
    ++count[cam][static_cast<size_t>(cy * kResidualCells + cx)];
    square[cam] += r.residual_px.squaredNorm();
    ++points[cam];
  }
  std::vector<std::string> warnings;
  for (size_t cam = 0; cam < m; ++cam) {
    if (points[cam] == 0) continue;
    const double rms = std::sqrt(square[cam] / points[cam]);
    double mean_square = 0.0;
    int cells = 0;
    for (int k = 0; k < kCells; ++k) {
      if (count[cam][static_cast<size_t>(k)] < kMinCellPoints) continue;
      mean_square +=
          (sum[cam][static_cast<size_t>(k)] / count[cam][static_cast<size_t>(k)]).squaredNorm();
      ++cells;
    }
    if (cells < 3) continue;
    const double systematic = std::sqrt(mean_square / cells);
    if (!(rms > kSystematicFloorPx && systematic > kSystematicShare * rms)) continue;
    warnings.push_back(fmt::format(
        "camera {}: its residuals are systematic across the image ({:.2f} px RMS of the local "
        "means in {} cells against {:.2f} px RMS): the lens model ({}) may not follow this lens; "
        "compare: rigcal calibrate ... --compare-models fraser,opencv,kannala-brandt,double-sphere",
        result.cameras[cam].index, systematic, cells, rms,
        LensModelName(result.cameras[cam].interior.model)));
  }
  return warnings;
}

Expected<std::vector<LensModelId>> ParseLensModelList(const std::string& text) {
  std::vector<LensModelId> models;
  std::stringstream ss(text);
  std::string name;
  while (std::getline(ss, name, ',')) {
    const auto model = ParseLensModel(name);
    if (!model) {
      return MakeError("--compare-models " + text + ": '" + name + "' is not a lens model (" +
                       LensModelNames() + ")");
    }
    if (std::find(models.begin(), models.end(), *model) == models.end()) models.push_back(*model);
  }
  if (models.size() < 2) {
    return MakeError("--compare-models " + text + ": name at least two lens models (" +
                     LensModelNames() + ")");
  }
  return models;
}

Expected<ModelComparison> CompareLensModels(const CalibrationData& data,
                                            const CalibrateOptions& options,
                                            const std::vector<LensModelId>& models) {
  ModelComparison out;
  for (const LensModelId model : models) out.fits.push_back(FitModel(data, options, model));
  if (std::none_of(out.fits.begin(), out.fits.end(), [](const ModelFit& f) { return f.ok; })) {
    std::string why;
    for (const ModelFit& f : out.fits)
      why += (why.empty() ? "" : "; ") + std::string(LensModelName(f.model)) + ": " + f.error;
    return MakeError("no lens model could be adjusted: " + why);
  }
  const auto m = static_cast<size_t>(data.num_cameras());
  for (size_t cam = 0; cam < m; ++cam) {
    const int outer = OuterBand(out.fits, cam);
    const auto uo = static_cast<size_t>(outer);
    double best_sigma = std::numeric_limits<double>::infinity();
    double best_outer = std::numeric_limits<double>::infinity();
    const ModelFit* best = nullptr;
    for (const ModelFit& f : out.fits) {
      if (!f.ok) continue;
      if (f.cameras[cam].sigma_px < best_sigma) {
        best_sigma = f.cameras[cam].sigma_px;
        best = &f;
      }
      best_outer = std::min(best_outer, f.cameras[cam].band_rms_px[uo]);
    }
    const ModelFit* chosen = nullptr;
    for (const ModelFit& f : out.fits) {
      if (!f.ok || !Within(f.cameras[cam].sigma_px, best_sigma) ||
          !Within(f.cameras[cam].band_rms_px[uo], best_outer))
        continue;
      if (!chosen || NumInteriorParams(f.model) < NumInteriorParams(chosen->model)) chosen = &f;
    }
    if (!chosen) chosen = best;
    out.chosen.push_back(chosen->model);
    const CameraModelFit& c = chosen->cameras[cam];
    std::string reason = fmt::format(
        "camera {}: {} ({} parameters): sigma {:.3f} px, {:.3f} px at {} of the half diagonal", cam,
        LensModelName(chosen->model), NumInteriorParams(chosen->model), c.sigma_px,
        c.band_rms_px[uo], BandName(outer));
    if (chosen != best) {
      reason += fmt::format("; as good as the best, {} ({:.3f} px), with fewer parameters",
                            LensModelName(best->model), best_sigma);
    }
    // Models that cannot follow the lens: σ more than twice the chosen one's.
    for (const ModelFit& f : out.fits) {
      if (f.ok && f.cameras[cam].sigma_px > 2.0 * c.sigma_px + kSigmaFloorPx) {
        reason += fmt::format("; {} fails ({:.3f} px, {:.1f}x)", LensModelName(f.model),
                              f.cameras[cam].sigma_px, f.cameras[cam].sigma_px / c.sigma_px);
      }
    }
    out.reasons.push_back(reason);
  }
  return out;
}

std::string ModelComparison::Format() const {
  std::ostringstream s;
  s << "Lens models compared on the same observations: per camera sigma (px) and residual RMS "
       "(px)\nby distance from the principal point (share of the half diagonal)\n";
  s << fmt::format("{:>3} {:<16}{:>8}", "cam", "model", "sigma");
  for (int b = 0; b < kNumRadiusBands; ++b) s << fmt::format("{:>11}", BandName(b));
  s << '\n';
  const size_t m = chosen.size();
  for (size_t cam = 0; cam < m; ++cam) {
    for (const ModelFit& f : fits) {
      const bool pick = chosen[cam] == f.model;
      s << fmt::format("{:>3} {:<16}", cam,
                       std::string(LensModelName(f.model)) + (pick ? " *" : ""));
      if (!f.ok) {
        s << "  failed\n";
        continue;
      }
      const CameraModelFit& c = f.cameras[cam];
      s << fmt::format("{:>8.4f}", c.sigma_px);
      for (int b = 0; b < kNumRadiusBands; ++b) {
        const double v = c.band_rms_px[static_cast<size_t>(b)];
        s << (std::isfinite(v) ? fmt::format("{:>11.4f}", v) : fmt::format("{:>11}", "-"));
      }
      s << '\n';
    }
  }
  for (const ModelFit& f : fits) {
    s << fmt::format("{}: ", LensModelName(f.model));
    s << (f.ok ? fmt::format("sigma0 {:.4f} px, solver {}", f.sigma0_px, f.termination)
               : "failed: " + f.error)
      << '\n';
  }
  s << "Picked (*):\n";
  for (const std::string& r : reasons) s << "  " << r << '\n';
  std::string flags;
  for (size_t cam = 0; cam < m; ++cam)
    flags += fmt::format(" --model {}:{}", cam, LensModelName(chosen[cam]));
  bool one = true;
  for (size_t cam = 1; cam < m; ++cam) one &= chosen[cam] == chosen[0];
  if (one && m > 0) flags = fmt::format(" --model {}", LensModelName(chosen[0]));
  s << "To calibrate so:" << flags << '\n';
  return s.str();
}

}  // namespace rigcal
