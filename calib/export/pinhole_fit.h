// SPDX-License-Identifier: Apache-2.0
#pragma once
// rigcal's camera (docs/camera-model.md: Fraser, distortion at the measured point,
// b1/b2) converted to OpenCV's pinhole model (pinhole.h) by fitting, since
// neither model is a special case of the other.
//
// Every pixel of a dense grid over the whole image (its four corner pixels
// included) is taken back through rigcal's model to its ray, which is closed
// form (the distortion is evaluated at the measured point). fx, fy, cx, cy
// and the distortion coefficients are then fitted by least squares (Ceres)
// so that the pinhole model projects each ray back onto its pixel. The fit
// starts from fx = fy = f / s, cx = (W-1)/2 + x0/s, cy = (H-1)/2 - y0/s.
// The rational model starts from the 5-coefficient fit and falls back to it
// (k4 = k5 = k6 = 0) where its own maximum error is larger. The error,
// |pinhole(ray) - pixel| in px, is measured on a grid four times denser than
// the one fitted.
//
// What no pinhole model holds: the shear b2 (Δx = b2 ȳ; OpenCV's projection
// has no skew) stays as an error of about |b2| (H-1)/2 px at the top and
// bottom rows, and a 4-coefficient model lacks k3's r⁶.

#include <Eigen/Core>
#include <optional>
#include <string>

#include "calib/export/pinhole.h"
#include "calib/model/camera_model.h"
#include "util/expected.h"

namespace rigcal {

struct PinholeFitOptions {
  // Grid intervals along the image's longer side for the fit (the shorter
  // side gets as many as keep the spacing square); the error is measured
  // with check_intervals.
  int fit_intervals = 64;
  int check_intervals = 256;
  int max_iterations = 200;

  Status Validate() const;
};

struct PinholeFit {
  PinholeCamera camera;
  double rms_px = 0.0;  // sqrt(mean |e|²) over the check grid
  double max_px = 0.0;  // max |e| over the check grid
  int points = 0;       // check-grid pixels measured
  // Check-grid pixels left out: rigcal's distortion folds the image over
  // there (the Jacobian of the correction is not positive), so no ray is
  // imaged at them.
  int folded_points = 0;
  std::string termination;  // Ceres's termination type
};

// The OpenCV normalised point (x/z, y/z of the OpenCV-frame ray) that rigcal's
// model images at pixel (col, row); false where the distortion folds.
bool CvNormalisedFromPixel(const CameraInterior& interior, const ImageGeometry& geometry,
                           double col, double row, Eigen::Vector2d* normalised);

// The initial pinhole of the fit: fx = fy = f/s and the principal point by
// the formulas above, no distortion.
PinholeCamera InitialPinhole(const CameraInterior& interior, const ImageGeometry& geometry,
                             DistortionModel model);

// A camera of the opencv models whose parameters model `model` holds
// (plumb_bob k3 = 0 for radtan, k4 = k5 = k6 = 0 below rational): the same
// parameters, no fit; none otherwise.
std::optional<PinholeCamera> ExactPinhole(const CameraInterior& interior, DistortionModel model);

// A camera of the opencv models is converted by ExactPinhole where it can be
// (fit error 0, termination "EXACT"); every other one is fitted as above.
Expected<PinholeFit> FitPinhole(const CameraInterior& interior, const ImageGeometry& geometry,
                                DistortionModel model, const PinholeFitOptions& options = {});

}  // namespace rigcal
