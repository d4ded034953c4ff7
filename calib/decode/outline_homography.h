// SPDX-License-Identifier: Apache-2.0
#pragma once
// The image of a coded marker's centre under perspective (docs/markers.md,
// "Decoding" 2): the homography of the marker plane, constrained to carry the
// disk's rim onto the measured outline ellipse and fitted to the dots.
//
// Under perspective the centre of the outline ellipse is not the image of the
// disk centre; the offset grows with R² and the obliquity and reaches pixels.
// A homography fitted to the dots alone holds its perspective too loosely
// for a correction of that size (the dots span only ±R/2). Every homography
// that maps the rim circle onto the outline is A · B(s) · Rot(ρ), with A the
// ellipse's affine frame and B(s) a "boost" of the unit circle's projective
// symmetry group (it moves the circle's centre to s / sqrt(1 + |s|²) and
// keeps the circle): three unknowns, which the dots fix well. The dots are
// small circles too: each is predicted as the centre of its own image
// ellipse, not as the image of its centre.

#include <Eigen/Core>
#include <optional>
#include <span>

#include "calib/decode/geometry.h"

namespace rigcal::decode {

struct DotSighting {
  Eigen::Vector2d lattice;  // printed position, units of p = R / 2
  double radius = 0.0;      // printed radius, units of p
  Eigen::Vector2d image;    // measured centre (of its image blob), px
};

// Marker plane (units of p, disk radius 2) -> image, mapping the disk's rim
// onto `outline` exactly and the dots as near their sightings as it can.
// `initial` (e.g. a homography of the dots) starts the fit. nullopt when the
// fit fails or when fewer than three dots are given.
std::optional<Eigen::Matrix3d> FitOutlineHomography(const Ellipse& outline,
                                                    std::span<const DotSighting> dots,
                                                    const Eigen::Matrix3d& initial);

}  // namespace rigcal::decode
