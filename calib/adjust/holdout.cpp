// SPDX-License-Identifier: Apache-2.0
#include "calib/adjust/holdout.h"

#include <cmath>

#include "calib/adjust/initialise.h"

namespace rigcal {

std::vector<bool> HeldOutEpochs(size_t epochs, double share) {
  std::vector<bool> held(epochs, false);
  if (!(share > 0.0)) return held;
  for (size_t e = 0; e < epochs; ++e) {
    held[e] =
        std::floor(static_cast<double>(e + 1) * share) > std::floor(static_cast<double>(e) * share);
  }
  return held;
}

CalibrationData EpochsOf(const CalibrationData& data, const std::vector<bool>& held, bool keep) {
  CalibrationData out = data;
  out.epochs.clear();
  for (size_t e = 0; e < data.epochs.size(); ++e) {
    if ((e < held.size() && held[e]) != keep) out.epochs.push_back(data.epochs[e]);
  }
  return out;
}

int HeldOutFigures::images() const {
  int n = 0;
  for (const HeldOutCamera& c : cameras) n += c.images;
  return n;
}

HeldOutFigures EvaluateHeldOut(const CalibrationData& held, const AdjustmentResult& adjustment) {
  CalibrationData data = held;
  // Weighted control points where the adjustment put them: the survey's own
  // errors (0.5 mm at 2 m: 0.2 px) are not the interior's.
  for (const AdjustedControlPoint& p : adjustment.adjusted_control) {
    if (auto it = data.control.find(p.code); it != data.control.end())
      it->second.position = p.adjusted_mm;
  }
  // An unsurveyed field: its points where the adjustment found them.
  if (adjustment.field) {
    for (const FieldEstimate::Point& p : adjustment.field->points) {
      if (auto it = data.control.find(p.code); it != data.control.end()) {
        it->second.position = p.xyz_mm;
        it->second.on_plane.reset();
        it->second.free = false;
      }
    }
  }
  HeldOutFigures out;
  out.epochs = static_cast<int>(data.epochs.size());
  out.cameras.resize(adjustment.cameras.size());
  std::vector<double> sum_sq(adjustment.cameras.size(), 0.0);
  double total_sq = 0.0;
  int total_points = 0;
  for (const ObservedEpoch& epoch : data.epochs) {
    for (const Shot& shot : epoch.shots) {
      const auto cam = static_cast<size_t>(shot.camera);
      if (cam >= adjustment.cameras.size() || shot.points.empty()) continue;
      HeldOutCamera& figures = out.cameras[cam];
      ShotCorrespondences c = Correspondences(data, shot);
      // Points the adjustment did not find keep no position.
      ShotCorrespondences known;
      known.geometry = c.geometry;
      for (size_t k = 0; k < c.codes.size(); ++k) {
        const ControlPoint* cp = data.FindControl(c.codes[k]);
        if (cp == nullptr || cp->unknown()) continue;
        known.codes.push_back(c.codes[k]);
        known.world.push_back(c.world[k]);
        known.pixel.push_back(c.pixel[k]);
        known.image_mm.push_back(c.image_mm[k]);
      }
      if (known.world.size() < static_cast<size_t>(kMinPointsPerShot)) {
        ++figures.images_failed;
        continue;
      }
      const CameraInterior& interior = adjustment.cameras[cam].interior;
      const auto start = PoseFromCorrespondences(interior, known);
      double rms = 0.0;
      const auto pose =
          start.ok() ? ResectShot(interior, known.geometry, known, *start, &rms) : start;
      if (!pose.ok() || !std::isfinite(rms)) {
        ++figures.images_failed;
        continue;
      }
      const auto n = static_cast<int>(known.world.size());
      ++figures.images;
      figures.points += n;
      sum_sq[cam] += rms * rms * n;
      total_sq += rms * rms * n;
      total_points += n;
    }
  }
  for (size_t cam = 0; cam < out.cameras.size(); ++cam) {
    if (out.cameras[cam].points > 0)
      out.cameras[cam].rms_px = std::sqrt(sum_sq[cam] / out.cameras[cam].points);
  }
  if (total_points > 0) out.rms_px = std::sqrt(total_sq / total_points);
  return out;
}

}  // namespace rigcal
