// SPDX-License-Identifier: Apache-2.0
#include "calib/observations/observations.h"

#include <algorithm>
#include <unordered_set>

namespace rigcal {

const Shot* ObservedEpoch::FindShot(int camera) const {
  for (const Shot& s : shots) {
    if (s.camera == camera) return &s;
  }
  return nullptr;
}

const ControlPoint* CalibrationData::FindControl(uint16_t code) const {
  const auto it = control.find(code);
  return it == control.end() ? nullptr : &it->second;
}

bool IsControlPoint(const Field& field, const FieldMarker& m) {
  if (m.on_plane) return true;
  if (!field.surveyed() && m.kind == MarkerKind::kCoded && m.free()) return true;
  return m.kind == MarkerKind::kCommon && m.position.has_value();
}

std::unordered_map<uint16_t, ControlPoint> ControlPointsFromField(const Field& field) {
  std::unordered_map<uint16_t, ControlPoint> control;
  for (const FieldMarker& m : field.markers) {
    if (!IsControlPoint(field, m)) continue;
    ControlPoint cp;
    cp.code = m.code;
    if (m.on_plane) {
      cp.on_plane = PlaneAnchor{static_cast<int>(m.on_plane->plane),
                                Eigen::Vector3d(m.on_plane->uv_mm.x(), -m.on_plane->uv_mm.y(), 0.0),
                                m.on_plane->sigma_mm, m.on_plane->sigma_n_mm};
    } else if (!m.position) {
      cp.free = true;
    } else {
      cp = ControlPoint{m.code, *m.position, m.sigma_mm, std::nullopt, false};
    }
    control[m.code] = cp;
  }
  return control;
}

bool CalibrationData::self_calibrating() const {
  return std::any_of(control.begin(), control.end(),
                     [](const auto& entry) { return entry.second.unknown(); });
}

std::string ShotName(const CalibrationData& data, const ObservedEpoch& epoch, const Shot& shot) {
  std::string name;
  if (epoch.batch >= 0 && static_cast<size_t>(epoch.batch) < data.batch_names.size()) {
    name = data.batch_names[static_cast<size_t>(epoch.batch)] + "/";
  }
  return name + epoch.id + "/cam" + std::to_string(shot.camera);
}

CalibrationData WithoutMarkers(const CalibrationData& data, const std::vector<uint16_t>& codes) {
  const std::unordered_set<uint16_t> withheld(codes.begin(), codes.end());
  CalibrationData out = data;
  for (ObservedEpoch& e : out.epochs) {
    for (Shot& s : e.shots) {
      std::erase_if(s.points, [&](const ImagePoint& p) { return withheld.count(p.code) > 0; });
    }
  }
  for (uint16_t code : codes) out.control.erase(code);
  return out;
}

CalibrationData OnlyBatch(const CalibrationData& data, int batch) {
  CalibrationData out;
  out.cameras = data.cameras;
  out.control = data.control;
  out.planar_target = data.planar_target;
  out.planes = data.planes;
  out.distances = data.distances;
  out.batch_names = {data.batch_names.at(static_cast<size_t>(batch))};
  for (const ObservedEpoch& e : data.epochs) {
    if (e.batch != batch) continue;
    out.epochs.push_back(e);
    out.epochs.back().batch = 0;
  }
  return out;
}

}  // namespace rigcal
