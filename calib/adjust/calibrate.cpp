// SPDX-License-Identifier: Apache-2.0
#include "calib/adjust/calibrate.h"

#include <cmath>
#include <limits>

#include "calib/adjust/model_comparison.h"
#include "calib/model/rotation.h"

namespace rigcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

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
  if (const Status s = resection.Validate(); !s.ok()) return s;
  if (const Status s = adjustment.Validate(num_cameras); !s.ok()) return s;
  if (check_points < 0) return MakeError("the number of check points must not be negative");
  if (static_cast<int>(lens_models.size()) > num_cameras) {
    return MakeError("lens models are given for " + std::to_string(lens_models.size()) +
                     " cameras, more than the " + std::to_string(num_cameras) + " there are");
  }
  return OkStatus();
}

Expected<BatchStability> AnalyseBatches(const CalibrationData& data,
                                        const AdjustmentOptions& options,
                                        const ResectionOptions& resection,
                                        const std::vector<LensModelId>& lens_models) {
  BatchStability stability;
  stability.batches = data.batch_names;
  const int m = data.num_cameras();
  for (Method method : {Method::kRig, Method::kSingle}) {
    BatchStability::PerMethod& out = method == Method::kRig ? stability.rig : stability.single;
    for (size_t b = 0; b < data.batch_names.size(); ++b) {
      const CalibrationData batch = OnlyBatch(data, static_cast<int>(b));
      const auto start = Initialise(batch, options.master, resection, lens_models);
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
  if (const Status s = options.Validate(data.num_cameras()); !s.ok()) return s.failure();
  CalibrationReport report;
  if (options.check_points > 0) {
    // The full data's starting orientations tell which markers intersect well.
    const auto full_start =
        Initialise(data, options.adjustment.master, options.resection, options.lens_models);
    if (!full_start.ok()) return full_start.failure();
    report.check_codes = ChooseCheckPoints(data, *full_start, options.check_points);
    if (static_cast<int>(report.check_codes.size()) < options.check_points) {
      return MakeError("only " + std::to_string(report.check_codes.size()) +
                       " common markers are seen from directions 10 deg apart or more; cannot "
                       "withhold " +
                       std::to_string(options.check_points) + " as check points");
    }
  }
  const CalibrationData adjusted = WithoutMarkers(data, report.check_codes);
  const auto start =
      Initialise(adjusted, options.adjustment.master, options.resection, options.lens_models);
  if (!start.ok()) return start.failure();
  report.warnings = start->warnings;
  auto result = Adjust(adjusted, *start, options.adjustment);
  if (!result.ok()) return result.failure();
  report.adjustment = std::move(*result);
  for (const std::string& w : report.adjustment.warnings) report.warnings.push_back(w);
  for (std::string& w : SystematicResidualWarnings(adjusted, report.adjustment))
    report.warnings.push_back(std::move(w));
  if (!report.check_codes.empty()) {
    report.check_points =
        EvaluateCheckPoints(data, report.adjustment, report.check_codes, options.check_mode);
  }
  if (options.batch_stability && data.batch_names.size() > 1) {
    auto batches =
        AnalyseBatches(adjusted, options.adjustment, options.resection, options.lens_models);
    if (batches.ok()) {
      report.batches = std::move(*batches);
    } else if (adjusted.self_calibrating()) {
      // A batch of an unsurveyed field may not see every plane; the whole
      // data does, and is what the result is from.
      report.warnings.push_back("per-batch analysis left out: " + batches.error());
    } else {
      return batches.failure();
    }
  }
  return report;
}

}  // namespace rigcal
