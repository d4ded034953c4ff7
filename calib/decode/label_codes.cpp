// SPDX-License-Identifier: Apache-2.0
// The last check of a surveyed field's labels (markers.md, "Decoding", 4):
// a coded marker whose field row has no coordinates is labelled by its code
// alone, so neither the resection nor the field's check judges it. When it
// was swapped with another marker or misprinted, its code names a grid
// position elsewhere, while the markers around it, labelled from other
// coded markers and checked against their surveyed coordinates, put it
// where it is. The lattice of those neighbours, mapped into the image by a
// homography of their grid positions, says which grid position the
// detection sits at; a code that names another one is rejected with both.
//
// Used by LabelMarkers on a surveyed field (Labeller::Run). An unsurveyed
// field's parts hold the other planes' coded markers without positions, on
// no lattice of the part's plane: its planes decide them
// (label_unsurveyed.cpp).

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include "calib/decode/label_internal.h"

namespace rigcal::decode::label_internal {
namespace {

// Neighbours a lattice is fitted to: the nearest labelled markers of one
// plane in the image, enough for a homography with redundancy.
constexpr size_t kMinNeighbours = 6;
constexpr size_t kMaxNeighbours = 8;
// The neighbours' own fit must hold them to this share of a grid step, or
// the lattice is not one plane's about the detection and nothing is judged.
constexpr double kMaxFitSteps = 0.3;  // markers may hang a tenth of a step off
// A code is contradicted when its grid position's image lies this many grid
// steps or more from the detection: half a step is the nearest another
// position can be.
constexpr double kContradictedSteps = 0.6;
// The detection sits on a node of the lattice when it is this close to one
// (grid steps): the neighbours' fit holds them to 0.15.
constexpr double kMaxOffNodeSteps = 0.35;
constexpr int kNeighbourSteps[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};

// Where `pixel` sits on the lattice of its neighbours (grid positions
// `grid`, detections `image`, surveyed positions `xyz`, one plane), in grid
// units: the image mapped onto the plane by the homography of the
// neighbours' surveyed positions (so that markers hung off the lattice do
// not bend it), then onto the lattice by the affine map of their grid
// positions. nullopt when either does not hold the neighbours to
// kMaxFitSteps of a grid step.
std::optional<Eigen::Vector2d> LatticePosition(const std::vector<Eigen::Vector2d>& grid,
                                               const std::vector<Eigen::Vector2d>& image,
                                               const std::vector<Eigen::Vector3d>& xyz,
                                               const Eigen::Vector2d& pixel) {
  const size_t n = grid.size();
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& x : xyz) centroid += x / static_cast<double>(n);
  Eigen::MatrixXd spread(3, static_cast<Eigen::Index>(n));
  for (size_t k = 0; k < n; ++k) spread.col(static_cast<Eigen::Index>(k)) = xyz[k] - centroid;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(spread, Eigen::ComputeThinU);
  const Eigen::Vector3d e1 = svd.matrixU().col(0), e2 = svd.matrixU().col(1);
  std::vector<Eigen::Vector2d> plane(n);
  for (size_t k = 0; k < n; ++k)
    plane[k] = {(xyz[k] - centroid).dot(e1), (xyz[k] - centroid).dot(e2)};
  const auto image_from_plane = FitHomography(plane, image);
  if (!image_from_plane) return std::nullopt;
  // The lattice: plane = A (col, row, 1).
  Eigen::MatrixXd design(static_cast<Eigen::Index>(n), 3);
  Eigen::MatrixXd target(static_cast<Eigen::Index>(n), 2);
  for (size_t k = 0; k < n; ++k) {
    design.row(static_cast<Eigen::Index>(k)) << grid[k].x(), grid[k].y(), 1.0;
    target.row(static_cast<Eigen::Index>(k)) = plane[k].transpose();
  }
  const Eigen::Matrix<double, 3, 2> a = design.colPivHouseholderQr().solve(target);
  const Eigen::Matrix2d steps = a.topRows<2>().transpose();  // columns: one column, one row
  const double step_mm = std::min(steps.col(0).norm(), steps.col(1).norm());
  if (!(step_mm > 0.0) || std::abs(steps.determinant()) < 1e-9 * step_mm * step_mm)
    return std::nullopt;
  const Eigen::Matrix3d plane_from_image = image_from_plane->inverse();
  double worst_lattice = 0.0, worst_image = 0.0;
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector2d on_lattice = steps * grid[k] + a.row(2).transpose();
    worst_lattice = std::max(worst_lattice, (on_lattice - plane[k]).norm());
    worst_image = std::max(worst_image, (Apply(plane_from_image, image[k]) - plane[k]).norm());
  }
  if (worst_lattice > kMaxFitSteps * step_mm || worst_image > kMaxFitSteps * step_mm)
    return std::nullopt;
  const Eigen::Vector2d on_plane = Apply(plane_from_image, pixel);
  return Eigen::Vector2d(steps.inverse() * (on_plane - a.row(2).transpose()));
}

}  // namespace

void Labeller::RejectCodesTheirNeighboursContradict(PerDetection* per) const {
  const Field& field = grid_.field();
  for (size_t i = 0; i < found_.size(); ++i) {
    if (found_[i].kind != MarkerKind::kCoded || !per->why[i].empty() ||
        !ByCodeAlone(per->labels[i]))
      continue;
    // The labelled markers with positions, nearest first.
    std::vector<size_t> near;
    for (size_t j = 0; j < found_.size(); ++j) {
      if (j == i || !per->why[j].empty() || !per->labels[j]) continue;
      const FieldMarker* f = field.FindByCode(*per->labels[j]);
      if (f != nullptr && f->position) near.push_back(j);
    }
    std::sort(near.begin(), near.end(), [&](size_t a, size_t b) {
      return (found_[a].pixel - found_[i].pixel).squaredNorm() <
             (found_[b].pixel - found_[i].pixel).squaredNorm();
    });
    // Those of the nearest one's plane.
    std::vector<Eigen::Vector2d> grid, image;
    std::vector<Eigen::Vector3d> xyz;
    const FieldMarker* first = nullptr;
    for (const size_t j : near) {
      const FieldMarker* f = field.FindByCode(*per->labels[j]);
      if (first == nullptr) first = f;
      if (!SamePlane(*first, *f)) continue;
      grid.emplace_back(ExternalCodeColumn(f->code), ExternalCodeRow(f->code));
      image.push_back(found_[j].pixel);
      xyz.push_back(*f->position);
      if (grid.size() == kMaxNeighbours) break;
    }
    if (grid.size() < kMinNeighbours) continue;
    const auto at_lattice = LatticePosition(grid, image, xyz, found_[i].pixel);
    if (!at_lattice) continue;
    const Eigen::Vector2d at = *at_lattice;
    const uint16_t code = *per->labels[i];
    const Eigen::Vector2d own(ExternalCodeColumn(code), ExternalCodeRow(code));
    if ((at - own).norm() < kContradictedSteps) continue;
    // Judged only where both are lattice positions of the field: the
    // detection on a node of its neighbours' lattice that the field gives
    // another marker, and its code's position one with a lattice neighbour.
    // A free coded marker (a scale bar) is on no lattice: its code names no
    // lattice position, or it sits off the nodes.
    const Eigen::Vector2d node = at.array().round();
    if ((at - node).norm() > kMaxOffNodeSteps) continue;
    const int col = static_cast<int>(node.x()), row = static_cast<int>(node.y());
    const FieldMarker* there = grid_.At(col, row);
    if (there == nullptr || there->code == code) continue;
    const int c = ExternalCodeColumn(code), r = ExternalCodeRow(code);
    const bool on_lattice =
        std::any_of(std::begin(kNeighbourSteps), std::end(kNeighbourSteps), [&](const auto& step) {
          const FieldMarker* n = grid_.At(c + step[0], r + step[1]);
          return n != nullptr && n->position.has_value();
        });
    if (!on_lattice) continue;
    per->labels[i].reset();
    per->why[i] = fmt::format(
        "its code {} names grid position ({}, {}), but the {} markers labelled around it put it "
        "at ({}, {}): swapped or misprinted",
        FormatExternalCode(code), c, r, grid.size(), col, row);
  }
}

}  // namespace rigcal::decode::label_internal
