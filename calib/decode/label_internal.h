// SPDX-License-Identifier: Apache-2.0
#pragma once
// The labeller behind LabelMarkers (label.h), shared by label.cpp (the grids
// grown from the coded markers, their consensus, the labelling's stages),
// label_field.cpp (resection, propagation plane by plane, the check against
// the whole field) and label_unsurveyed.cpp (an unsurveyed field, plane by
// plane). Private to calib/decode: nothing else includes this.
// These are the names label.cpp kept in its anonymous namespace, all moved
// together into one namespace of their own, so every unqualified call in
// them finds what it found there.

#include "calib/decode/label.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "calib/decode/geometry.h"
#include "calib/decode/resection.h"

namespace rigcal::decode::label_internal {

inline constexpr int kMaxGapSteps = 3;  // grid growing steps over up to two empty positions

// The field as a grid: (column, row) -> marker.
class FieldGrid {
 public:
  explicit FieldGrid(const Field& field) : field_(field) {}

  const FieldMarker* At(int col, int row) const {
    if (col < 0 || col > 255 || row < 0 || row > 255) return nullptr;
    return field_.FindByCode(MakeExternalCode(col, row));
  }
  const Field& field() const { return field_; }

  // Grid pitch: the field's, else the median nearest-neighbour distance.
  std::optional<double> Pitch() const {
    if (field_.pitch_mm && *field_.pitch_mm > 0.0) return field_.pitch_mm;
    return std::nullopt;
  }

 private:
  const Field& field_;
};

// Whether a grid may step from `a` to `b`: a marker without a position (a
// free coded marker, or one of another plane of an unsurveyed field) is on
// no lattice; markers with positions but no normals are taken as one plane.
inline bool SamePlane(const FieldMarker& a, const FieldMarker& b) {
  if (!a.position || !b.position) return false;
  if (!a.normal || !b.normal) return true;
  return a.normal->dot(*b.normal) > std::cos(10.0 * M_PI / 180.0);
}

inline bool KindMatches(const MeasuredMarker& m, const FieldMarker& f) {
  if (m.kind != f.kind) return false;
  return m.kind != MarkerKind::kCoded || m.internal == f.internal;
}

struct Scales {
  std::optional<double> grid_per_lattice;  // coded: pitch in lattice units p = R/2
  std::optional<double> grid_per_side;     // common: pitch in units of S
};

// Maps grid offsets (columns, rows) to the image about a marker.
inline Eigen::Matrix3d GridFrame(const Eigen::Matrix3d& image_from_marker,
                                 double grid_in_marker_units, int quarter_turns) {
  static const int kCos[4] = {1, 0, -1, 0};
  static const int kSin[4] = {0, 1, 0, -1};
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity();
  const int k = ((quarter_turns % 4) + 4) % 4;
  r(0, 0) = kCos[k] * grid_in_marker_units;
  r(0, 1) = -kSin[k] * grid_in_marker_units;
  r(1, 0) = kSin[k] * grid_in_marker_units;
  r(1, 1) = kCos[k] * grid_in_marker_units;
  return image_from_marker * r;
}

struct Grid {
  int seed = -1;
  std::vector<std::optional<uint16_t>> labels;  // per detection
  std::vector<int> contradicted;  // coded detections this grid gives another code or kind
  int field_mismatches = 0;       // common detections where the field has a coded marker
  // Detections the grid puts where the field has a marker of the other kind
  // (a coded one on a common position or the reverse). A misread or
  // misprinted internal code gives a coded marker another coded position;
  // only a wrong grid puts a coded marker where the field has a common one.
  int kind_clashes = 0;
  std::vector<int> clash_detections;
  // Detections at either end of a step that reached a labelled marker with
  // another code: one of the two paths stepped wrong.
  std::vector<int> conflicted;
  // Distinct errors: detections of the wrong kind or code for the field
  // position reached, and one per conflict between two paths.
  int Errors() const {
    std::vector<int> wrong = clash_detections;
    wrong.insert(wrong.end(), contradicted.begin(), contradicted.end());
    std::vector<int> ends = conflicted;
    for (auto* v : {&wrong, &ends}) {
      std::sort(v->begin(), v->end());
      v->erase(std::unique(v->begin(), v->end()), v->end());
    }
    return static_cast<int>(wrong.size() + (ends.size() + 1) / 2);
  }
  size_t size() const {
    return static_cast<size_t>(
        std::count_if(labels.begin(), labels.end(), [](const auto& l) { return l.has_value(); }));
  }
};

// A field marker and its image under a resection.
struct ProjectedMarker {
  const FieldMarker* marker;
  Eigen::Vector2d pixel;
};

const ProjectedMarker* NearestProjected(const std::vector<ProjectedMarker>& projected,
                                        const Eigen::Vector2d& p, double* d, double* pitch);

// Per detection (in the order found): its label, or why it was rejected
// (empty when it was not).
struct PerDetection {
  std::vector<std::optional<uint16_t>> labels;
  std::vector<std::string> why;
  // Coded detections whose grid another coded marker's grid agrees with
  // (that marker not rejected): their place on the lattice is confirmed.
  std::vector<bool> confirmed;
};

// The detections as ImageDetections: labelled where `per` gives a code of
// `field` of the detection's kind (each code once), rejected where it gives
// a reason, unlabelled otherwise.
ImageDetections AssembleDetections(const std::vector<MeasuredMarker>& found, const Field& field,
                                   const PerDetection& per, cv::Size image_size);

class Labeller {
 public:
  // `prerejected` (one per detection, or empty): coded detections already
  // rejected, with their reasons; they are neither seeds nor labelled.
  Labeller(const std::vector<MeasuredMarker>& found, const Field& field,
           const DecodeOptions& options, cv::Size image_size,
           std::vector<std::string> prerejected = {})
      : found_(found),
        grid_(field),
        options_(options),
        image_size_(image_size),
        prerejected_(std::move(prerejected)) {
    if (const auto pitch = grid_.Pitch()) {
      if (field.coded_radius_mm && *field.coded_radius_mm > 0.0) {
        scales_.grid_per_lattice = *pitch / (0.5 * *field.coded_radius_mm);
      }
      if (field.common_side_mm && *field.common_side_mm > 0.0) {
        scales_.grid_per_side = *pitch / *field.common_side_mm;
      }
    }
  }

  ImageDetections Run();
  // Run's labels and reasons, before they are assembled.
  PerDetection Label() const;

 private:
  // Nearest and second-nearest detection to `p`, excluding none.
  void Nearest(const Eigen::Vector2d& p, int* best, double* best_d, double* second_d) const {
    *best = -1;
    *best_d = *second_d = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < found_.size(); ++j) {
      const double d = (found_[j].pixel - p).norm();
      if (d < *best_d) {
        *second_d = *best_d;
        *best_d = d;
        *best = static_cast<int>(j);
      } else if (d < *second_d) {
        *second_d = d;
      }
    }
  }

  // Nearest and second-nearest detection to grid offset `offset` of `frame`
  // (grid offsets -> image), in grid units, of those within three grid
  // steps in the image; only detections on the frame's side of its
  // vanishing line count.
  void NearestInFrame(const Eigen::Matrix3d& frame, const Eigen::Vector2d& offset, int* best,
                      double* best_d, double* second_d) const {
    const Eigen::Matrix3d inverse = frame.inverse();
    const Eigen::Vector2d at = Apply(frame, offset);
    const double side = (inverse * at.homogeneous()).z();
    // Only detections within three grid steps of the prediction in the
    // image can be within the half step that matters (the nearest within
    // the match tolerance, a second one within half a step); farther ones
    // are not transformed at all.
    const double step_px = std::max((Apply(frame, offset + Eigen::Vector2d(1, 0)) - at).norm(),
                                    (Apply(frame, offset + Eigen::Vector2d(0, 1)) - at).norm());
    const double reach_sq = 9.0 * step_px * step_px;
    *best = -1;
    *best_d = *second_d = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < found_.size(); ++j) {
      if (!((found_[j].pixel - at).squaredNorm() <= reach_sq)) continue;
      const Eigen::Vector3d q = inverse * found_[j].pixel.homogeneous();
      if (!(q.z() * side > 0.0)) continue;
      const double d = (q.hnormalized() - offset).norm();
      if (d < *best_d) {
        *second_d = *best_d;
        *best_d = d;
        *best = static_cast<int>(j);
      } else if (d < *second_d) {
        *second_d = d;
      }
    }
  }

  // A label of a field marker without a position (a free coded marker, or
  // one of another plane of an unsurveyed field): given by its code alone,
  // it is no part of what the resection or the field's check judges.
  bool ByCodeAlone(const std::optional<uint16_t>& label) const {
    if (!label) return false;
    const FieldMarker* f = grid_.field().FindByCode(*label);
    return f != nullptr && !f->position;
  }
  std::optional<Eigen::Matrix3d> FrameOf(int det, const Eigen::Vector2d* along_col) const;
  Grid GrowFrom(int seed) const;
  // Whether a step of `step` positions from detection `from` (field column
  // and row `col`, `row`, direction `dir`) to the image point `to` agrees
  // with the spacing to the neighbour behind, where `g` has labelled it.
  bool StepAgreesWithLattice(const Grid& g, int col, int row, const int dir[2], int step,
                             size_t from, const Eigen::Vector2d& to) const;
  Grid TwoStep() const;
  std::optional<Resection> Resect(std::vector<std::optional<uint16_t>>* labels,
                                  std::vector<std::string>* why,
                                  const std::vector<int>* group = nullptr) const;
  void DropInconsistentGroups(std::vector<std::optional<uint16_t>>* labels,
                              std::vector<std::string>* why, const std::vector<int>& group) const;
  std::vector<ProjectedMarker> ProjectField(const Resection& model) const;
  bool CheckAgainstField(const Resection& model, std::vector<std::optional<uint16_t>>* labels,
                         std::vector<std::string>* why) const;
  bool Propagate(std::vector<std::optional<uint16_t>>* labels,
                 const std::vector<std::string>& why) const;
  // Run's stages, in its order.
  std::vector<int> FindSeeds(std::vector<std::string>* why) const;
  void LabelTwoStep(const std::vector<int>& seeds, std::vector<std::optional<uint16_t>>* labels,
                    std::vector<std::string>* why) const;
  void LabelByGrids(const std::vector<int>& seeds, std::vector<std::optional<uint16_t>>* labels,
                    std::vector<std::string>* why, std::vector<bool>* confirmed) const;
  void ResectAndCheck(std::vector<std::optional<uint16_t>>* labels, std::vector<std::string>* why,
                      const std::vector<int>& group) const;
  // A coded detection labelled by its code alone (its field row has no
  // position) whose code names a grid position that the markers labelled
  // around it contradict is rejected (label_codes.cpp).
  void RejectCodesTheirNeighboursContradict(PerDetection* per) const;

  const std::vector<MeasuredMarker>& found_;
  FieldGrid grid_;
  const DecodeOptions& options_;
  cv::Size image_size_;
  Scales scales_;
  std::vector<std::string> prerejected_;
};

// LabelMarkers for a field with plane rows (docs/unsurveyed-fields.md).
ImageDetections LabelUnsurveyed(const std::vector<MeasuredMarker>& found, const Field& field,
                                const DecodeOptions& options, cv::Size image_size);

}  // namespace rigcal::decode::label_internal
