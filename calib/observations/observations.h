// SPDX-License-Identifier: Apache-2.0
#pragma once
// What the adjustment consumes: labelled image points of every camera in every
// epoch, the control points they refer to, and each camera's image geometry.
//
// Units and frames (docs/camera-model.md): image points are pixel (col, row);
// control points are object-space mm. For a planar board the object space is
// the board frame of each epoch; nothing else changes.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "calib/field/field.h"
#include "calib/model/camera_model.h"

namespace rigcal {

// One measured image point, labelled with the external code of its marker.
struct ImagePoint {
  uint16_t code = 0;
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
};

// The image of one camera in one epoch.
struct Shot {
  int camera = 0;
  std::string image;  // where it came from, for messages ("s1/e0007/cam3.png")
  std::vector<ImagePoint> points;
};

struct ObservedEpoch {
  std::string id;
  int batch = 0;  // index into CalibrationData::batch_names
  std::vector<Shot> shots;

  const Shot* FindShot(int camera) const;
};

// Where a point of an unsurveyed field was meant to be (docs/formats.md,
// "Unsurveyed fields"): its plane and its nominal position in the plane's
// frame, (u, -v, 0) (X along +u, Y along -v, Z towards the viewer), weighted
// by sigma_mm within the plane and sigma_n_mm across it.
struct PlaneAnchor {
  int plane = 0;  // index into CalibrationData::planes
  Eigen::Vector3d nominal_mm = Eigen::Vector3d::Zero();
  double sigma_mm = 0.0;
  double sigma_n_mm = 0.0;
};

struct ControlPoint {
  uint16_t code = 0;
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // mm; a start only where unknown()
  std::optional<double> sigma_mm;                      // a-priori standard deviation; none = fixed
  std::optional<PlaneAnchor> on_plane;                 // an unsurveyed field's plane row
  bool free = false;  // a free coded marker: known by its images alone

  // Whether the position is an unknown of the self-calibration, with no
  // survey: on a plane, or free.
  bool unknown() const { return on_plane.has_value() || free; }
};

struct CalibrationData {
  std::vector<ImageGeometry> cameras;    // index = camera number
  std::vector<std::string> batch_names;  // one per --epochs session
  std::vector<ObservedEpoch> epochs;     // in capture order
  std::unordered_map<uint16_t, ControlPoint> control;
  bool planar_target = false;  // a board: object space = board frame per epoch
  // An unsurveyed field's planes (planes[0] defines the object frame) and
  // measured distances between markers' centres.
  std::vector<std::string> planes;
  std::vector<FieldDistance> distances;

  // Whether some control point's position is an unknown (an unsurveyed
  // field): the self-calibrating adjustment.
  bool self_calibrating() const;

  int num_cameras() const { return static_cast<int>(cameras.size()); }
  const ControlPoint* FindControl(uint16_t code) const;
};

// The common markers of a field with surveyed coordinates, as control
// points; of an unsurveyed field, also every marker on a plane (common and
// coded, position unknown, PlaneAnchor from its row) and every free coded
// marker.
std::unordered_map<uint16_t, ControlPoint> ControlPointsFromField(const Field& field);
// Whether `marker` of `field` is one of those: whether its image points
// enter the adjustment as observations.
bool IsControlPoint(const Field& field, const FieldMarker& marker);

// "batch/epoch/cam3", naming a shot in messages.
std::string ShotName(const CalibrationData& data, const ObservedEpoch& epoch, const Shot& shot);

// The same data without the observations of the given markers (check points).
CalibrationData WithoutMarkers(const CalibrationData& data, const std::vector<uint16_t>& codes);

// The same data restricted to the epochs of one batch (batch index 0 then).
CalibrationData OnlyBatch(const CalibrationData& data, int batch);

}  // namespace rigcal
