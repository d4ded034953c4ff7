// SPDX-License-Identifier: Apache-2.0
#pragma once
// What docs/markers.md prints, as shapes in a marker's printed frame: origin at the
// marker centre, u right, v down as seen from the front, millimetres. The
// renderer, the printable sheets and the tests all draw from these shapes, so
// a change to the marker design is made here once.
//
// Coded marker of radius R: a black disk of radius R, white orientation dots
// D1 (1,0), D2 (1,-1), D3 (-1,-1) of radius 0.15 R and white code dots
// C0 (0,-1), C1 (-1,0), C2 (0,0), C3 (-1,1), C4 (0,1), C5 (1,1) of radius
// 0.09 R on a lattice of pitch p = 0.5 R (positions in lattice units (u/p,
// v/p)); code dot Cq is printed when bit q of the internal code is 0.
//
// Common marker of side S: a black square of side S, a white disk of radius
// 0.30 S, a black cross of two bars 0.40 S long and 0.05 S wide along u and v.

#include <Eigen/Core>
#include <array>
#include <vector>

namespace rigcal {

inline constexpr double kLatticePitchPerRadius = 0.5;
inline constexpr double kOrientationDotPerRadius = 0.15;
inline constexpr double kCodeDotPerRadius = 0.09;
inline constexpr double kCommonDiskPerSide = 0.30;
inline constexpr double kCommonBarWidthPerSide = 0.05;
inline constexpr double kCommonBarHalfLengthPerSide = 0.20;
inline constexpr int kNumCodeDots = 6;
inline constexpr int kNumInternalCodes = 64;

// Lattice positions (u/p, v/p) of D1, D2, D3.
inline constexpr std::array<std::array<int, 2>, 3> kOrientationDotLattice = {
    {{1, 0}, {1, -1}, {-1, -1}}};
// Lattice positions (u/p, v/p) of C0 ... C5.
inline constexpr std::array<std::array<int, 2>, kNumCodeDots> kCodeDotLattice = {
    {{0, -1}, {-1, 0}, {0, 0}, {-1, 1}, {0, 1}, {1, 1}}};

// True when code dot Cq is printed for `internal` (bit q is 0).
inline bool CodeDotPrinted(int internal, int q) { return ((internal >> q) & 1) == 0; }

// A filled disk or axis-parallel rectangle in the printed frame (mm).
struct PrintedShape {
  enum class Type { kDisk, kRect };
  Type type = Type::kDisk;
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double radius = 0.0;                                  // kDisk
  Eigen::Vector2d half_size = Eigen::Vector2d::Zero();  // kRect
  bool black = true;

  bool Contains(const Eigen::Vector2d& uv) const;
  // Distance from `uv` to the shape's outline (>= 0, inside or outside).
  double DistanceToOutline(const Eigen::Vector2d& uv) const;
};

// Shapes in painting order over a white background: a point takes the colour
// of the last shape that contains it.
struct PrintedMarker {
  std::vector<PrintedShape> shapes;

  // Half the side of the smallest centred square holding every shape (mm).
  double HalfExtent() const;
  // True where the print is black.
  bool BlackAt(const Eigen::Vector2d& uv) const;
  // Distance to the nearest outline of any shape (mm).
  double DistanceToNearestOutline(const Eigen::Vector2d& uv) const;
};

PrintedMarker CodedMarkerPrint(int internal, double radius_mm);
PrintedMarker CommonMarkerPrint(double side_mm);

}  // namespace rigcal
