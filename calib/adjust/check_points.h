// SPDX-License-Identifier: Apache-2.0
#pragma once
// Check points (paper section 4): common markers withheld from the adjustment,
// intersected afterwards from the images that see them with the calibrated
// interior and the adjusted exterior orientations, and compared with their
// surveyed coordinates (RMS X, Y, Z in mm).

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/adjust/adjustment.h"
#include "calib/observations/observations.h"

namespace rigcal {

enum class CheckPointMode {
  kAllImages,    // every image that sees the point
  kStereoPairs,  // the paper's variant: pairs of images of one camera from two stations
};
std::string_view CheckPointModeName(CheckPointMode mode);  // "all", "pairs"

// K common markers spread evenly over the field (farthest-point sampling from
// the one farthest from the centroid), among those that the started
// exterior orientations see under rays at least `min_angle_deg` apart (points
// seen from one station only cannot be intersected well).
std::vector<uint16_t> ChooseCheckPoints(const CalibrationData& data, const InitialState& start,
                                        int k, double min_angle_deg = 10.0);

// One image ray of a forward intersection: the camera's calibrated interior
// and geometry, the image's adjusted world_from_cam, the measured pixel, and
// the a-priori standard deviation of an image coordinate (px) that weights it
// and scales its residual in the gross-error test.
struct Ray {
  const CameraInterior* interior = nullptr;
  const ImageGeometry* geometry = nullptr;
  Rigid3d world_from_cam;
  Eigen::Vector2d pixel;
  double sigma_px = 1.0;
};

// Data snooping on a forward intersection (Baarda, generalised to an image
// point as one 2-D observation). With the point's residual v_i (px, the
// collinearity residual of cost.h) and the 2x2 block Q_i of the residuals'
// cofactor matrix Q_vv = Q_ll - A N^-1 A^T (weights 1/sigma_px^2), the test
// statistic T_i = v_i^T Q_i^+ v_i / sigma_px^2 is chi^2 with rank(Q_i)
// degrees of freedom when the point has no gross error. Its normalised
// residual is w_i = sqrt(T_i); it fails at w_i > sqrt(chi^2_{rank, 1 - alpha}):
// with alpha = 0.1 % that is 3.72 for an image point the intersection checks
// in both directions (rank 2) and 3.29 where it checks one only (two rays:
// only the direction across the epipolar line). The worst failing ray is
// removed and the point intersected again, one ray at a time, while at least
// three rays are left to tell which is wrong: two rays that disagree (or a
// tie for the worst) leave the point unintersected.
struct IntersectionOptions {
  double min_angle_deg = 5.0;  // some two rays at least this far apart
  bool snoop = true;           // test every ray and remove gross errors
  double critical_2d = 3.72;   // w for a rank-2 image point: sqrt(chi^2_{2, 0.999})
  double critical_1d = 3.29;   // w for a rank-1 image point: sqrt(chi^2_{1, 0.999})
};

struct RayTest {
  size_t ray = 0;                                         // index into the rays given
  Eigen::Vector2d residual_px = Eigen::Vector2d::Zero();  // x right, y up (cost.h)
  double normalised = 0.0;                                // w
  double critical = 0.0;                                  // its critical value (by rank)
};

struct Intersection {
  std::optional<Eigen::Vector3d> point;  // mm; none when it cannot be intersected
  std::string why;                       // then: why not
  std::vector<RayTest> used;             // rays in the final intersection, tested
  std::vector<RayTest> rejected;         // removed as gross errors, in the order removed
};

// Least-squares forward intersection: the point nearest all rays (linear),
// then Gauss-Newton on the weighted image residuals, then (options.snoop)
// the gross-error test above. No point with fewer than two rays, or when no
// two rays are `min_angle_deg` apart (a weak intersection says nothing about
// the calibration).
Intersection Intersect(const std::vector<Ray>& rays, const IntersectionOptions& options = {});

// Intersect without the gross-error test: the point alone.
std::optional<Eigen::Vector3d> ForwardIntersect(const std::vector<Ray>& rays,
                                                double min_angle_deg = 5.0);

// The a-priori standard deviation of an image coordinate given to a check
// point's rays: the camera's a-posteriori sigma from the adjustment, never
// below this (noise-free simulator data fits to micro-pixels, and the
// orientations' own uncertainty is not in the test).
inline constexpr double kMinCheckSigmaPx = 0.02;

// One observation of a check point removed by the gross-error test.
struct RejectedCheckObservation {
  size_t epoch = 0;
  int camera = 0;
  std::string image;  // ShotName: "batch/epoch/cam3"
  Eigen::Vector2d residual_px = Eigen::Vector2d::Zero();
  double normalised = 0.0;
  double critical = 0.0;
};

// One check point, intersected from every image that sees it.
struct CheckPointResult {
  uint16_t code = 0;
  Eigen::Vector3d surveyed_mm = Eigen::Vector3d::Zero();
  std::optional<Eigen::Vector3d> intersected_mm;
  std::string why;  // when not intersected
  int rays = 0;     // used in the intersection
  std::vector<RejectedCheckObservation> rejected;
};

struct CheckPointReport {
  CheckPointMode mode = CheckPointMode::kAllImages;
  IntersectionOptions intersection;
  std::vector<uint16_t> codes;
  std::vector<CheckPointResult> points;  // one per code, in the order of `codes`
  int count = 0;                         // intersected (over all cameras)
  Eigen::Vector3d rms_mm = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  // Per camera: intersected from that camera's images alone (all mode) or
  // its stereo pairs (pairs mode), as the paper's Tables 3 and 4, from the
  // observations the test on all rays kept.
  std::vector<int> camera_count;
  std::vector<Eigen::Vector3d> camera_rms_mm;

  int NumRejected() const;
};

// `data` holds the check points' observations (not withheld) and surveyed
// coordinates; `result` the adjustment made without them. Every check point
// is first intersected from all its rays with the gross-error test; the
// rays it rejects are left out of the per-camera (or pair) figures too.
CheckPointReport EvaluateCheckPoints(const CalibrationData& data, const AdjustmentResult& result,
                                     const std::vector<uint16_t>& codes, CheckPointMode mode,
                                     const IntersectionOptions& intersection = {});

}  // namespace rigcal
