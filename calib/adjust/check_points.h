#pragma once
// Check points (paper section 4): common markers withheld from the adjustment,
// intersected afterwards from the images that see them with the calibrated
// interior and the adjusted exterior orientations, and compared with their
// surveyed coordinates (RMS X, Y, Z in mm).

#include <Eigen/Core>
#include <optional>
#include <string_view>
#include <vector>

#include "calib/adjust/adjustment.h"
#include "calib/adjust/observations.h"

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

// Least-squares forward intersection: the point nearest all rays (linear),
// then refined on the image residuals. Each ray is (interior, geometry,
// world_from_cam, pixel). nullopt with fewer than two rays, or when no two
// rays are `min_angle_deg` apart (a weak intersection says nothing about the
// calibration).
struct Ray {
  const CameraInterior* interior = nullptr;
  const ImageGeometry* geometry = nullptr;
  Rigid3d world_from_cam;
  Eigen::Vector2d pixel;
};
std::optional<Eigen::Vector3d> ForwardIntersect(const std::vector<Ray>& rays,
                                                double min_angle_deg = 5.0);

struct CheckPointReport {
  CheckPointMode mode = CheckPointMode::kAllImages;
  std::vector<uint16_t> codes;
  int count = 0;  // intersected (over all cameras)
  Eigen::Vector3d rms_mm = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  // Per camera: intersected from that camera's images alone (all mode) or
  // its stereo pairs (pairs mode), as the paper's Tables 3 and 4.
  std::vector<int> camera_count;
  std::vector<Eigen::Vector3d> camera_rms_mm;
};

// `data` holds the check points' observations (not withheld) and surveyed
// coordinates; `result` the adjustment made without them.
CheckPointReport EvaluateCheckPoints(const CalibrationData& data, const AdjustmentResult& result,
                                     const std::vector<uint16_t>& codes, CheckPointMode mode);

}  // namespace rigcal
