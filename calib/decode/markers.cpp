// SPDX-License-Identifier: Apache-2.0
#include "calib/decode/markers.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "calib/decode/outline_homography.h"

namespace rigcal::decode {
namespace {

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

Eigen::Vector2d Lattice(const double (&p)[2]) { return {p[0], p[1]}; }

// ---------------------------------------------------------------------------
// Coded markers

struct Outline {
  Ellipse ellipse;
  double black = 0.0;  // the disk's black, DN
  double white = 0.0;  // the paper round it, DN
};

// Sub-pixel outline: on rays normal to the current ellipse, the point where
// the profile crosses half-way between the disk's black and the paper's
// white (unbiased for a symmetric blur), then an ellipse fitted to them.
// Rays with too little contrast (a neighbour, a shadow) are left out.
std::optional<Outline> RefineOutline(const cv::Mat& gray, Ellipse e, double min_contrast) {
  Outline out;
  std::vector<Eigen::Vector2d> edge;
  std::vector<double> blacks, whites, profile;
  for (int pass = 0; pass < 2; ++pass) {
    const double mean_radius = std::sqrt(e.a * e.b);
    const int rays = std::clamp(static_cast<int>(2.0 * M_PI * mean_radius / 1.5), 24, 160);
    edge.clear();
    blacks.clear();
    whites.clear();
    for (int k = 0; k < rays; ++k) {
      const double t = 2.0 * M_PI * k / rays;
      const Eigen::Vector2d p = e.PointAt(t);
      const Eigen::Vector2d n = e.NormalAt(t);
      const double r = (p - e.centre).norm();
      // The black ring inside the outline is 0.14 R wide (dots reach 0.86 R).
      const double w_in = std::max(1.5, (pass == 0 ? 0.12 : 0.09) * r);
      const double w_out = std::max(3.0, 0.2 * r);
      const double step = 0.5;
      const int n_in = static_cast<int>(std::ceil(w_in / step));
      const int n_out = static_cast<int>(std::ceil(w_out / step));
      profile.clear();
      bool inside = true;
      for (int i = -n_in; i <= n_out && inside; ++i) {
        const Eigen::Vector2d q = p + (i * step) * n;
        double v = 0.0;
        inside = SampleBilinear(gray, q.x(), q.y(), &v);
        profile.push_back(v);
      }
      // A ray that leaves the image (a marker near the border) is left out
      // like one without contrast; the rest of the rim still fixes the
      // outline, and a marker cut by the border loses too many.
      if (!inside) continue;
      const double in = 0.5 * (profile[0] + profile[1]);
      const double outer = 0.5 * (profile[profile.size() - 1] + profile[profile.size() - 2]);
      if (outer - in < min_contrast) continue;
      const double level = 0.5 * (in + outer);
      double best = 1e9;
      for (size_t i = 0; i + 1 < profile.size(); ++i) {
        if (profile[i] < level && profile[i + 1] >= level) {
          const double s = (static_cast<double>(i) - n_in +
                            (level - profile[i]) / (profile[i + 1] - profile[i])) *
                           step;
          if (std::abs(s) < std::abs(best)) best = s;
        }
      }
      if (best > 1e8) continue;
      edge.push_back(p + best * n);
      blacks.push_back(in);
      whites.push_back(outer);
    }
    if (edge.size() < static_cast<size_t>(0.75 * rays)) return std::nullopt;
    auto fitted = FitEllipse(edge);
    if (!fitted) return std::nullopt;
    // One round of outlier removal (a neighbour's edge, a speck of dirt).
    std::vector<double> residual;
    residual.reserve(edge.size());
    const double scale = std::sqrt(fitted->a * fitted->b);
    for (const auto& q : edge)
      residual.push_back(std::abs(fitted->Normalise(q).norm() - 1.0) * scale);
    const double limit = std::max(0.3, 4.0 * Median(residual));
    std::vector<Eigen::Vector2d> kept;
    for (size_t i = 0; i < edge.size(); ++i) {
      if (residual[i] <= limit) kept.push_back(edge[i]);
    }
    if (kept.size() < static_cast<size_t>(0.7 * rays)) return std::nullopt;
    if (kept.size() < edge.size()) fitted = FitEllipse(kept);
    if (!fitted) return std::nullopt;
    e = *fitted;
  }
  out.ellipse = e;
  out.black = Median(blacks);
  out.white = Median(whites);
  return out;
}

struct Blob {
  double area = 0.0;
  Eigen::Vector2d centre;      // image, intensity-weighted
  Eigen::Vector2d normalised;  // in the frame where the outline is the unit circle
};

// White blobs inside the outline (the dots), thresholded half-way between the
// disk's black and the paper's white.
std::optional<std::vector<Blob>> FindDots(const cv::Mat& gray, const Outline& o) {
  const Ellipse& e = o.ellipse;
  const double ca = std::cos(e.angle), sa = std::sin(e.angle);
  const double hx = std::sqrt(e.a * e.a * ca * ca + e.b * e.b * sa * sa);
  const double hy = std::sqrt(e.a * e.a * sa * sa + e.b * e.b * ca * ca);
  const int x0 = static_cast<int>(std::floor(e.centre.x() - hx));
  const int y0 = static_cast<int>(std::floor(e.centre.y() - hy));
  const int x1 = static_cast<int>(std::ceil(e.centre.x() + hx));
  const int y1 = static_cast<int>(std::ceil(e.centre.y() + hy));
  if (x0 < 0 || y0 < 0 || x1 >= gray.cols || y1 >= gray.rows) return std::nullopt;
  const cv::Rect roi(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
  const double level = 0.5 * (o.black + o.white);
  cv::Mat bin(roi.size(), CV_8U, cv::Scalar(0));
  for (int r = 0; r < roi.height; ++r) {
    const uchar* src = gray.ptr<uchar>(y0 + r) + x0;
    uchar* dst = bin.ptr<uchar>(r);
    for (int c = 0; c < roi.width; ++c) {
      if (src[c] <= level) continue;
      const Eigen::Vector2d n = e.Normalise(Eigen::Vector2d(x0 + c, y0 + r));
      if (n.squaredNorm() < 0.92 * 0.92) dst[c] = 1;
    }
  }
  cv::Mat labels, stats, centroids;
  const int count = cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8, CV_32S);
  // Centres: intensity-weighted over the blob's box grown by 2 px, so the
  // blurred rim counts in full (a thresholded mask's centroid jitters with
  // the pixel grid); pixels of other blobs and the outline's rim left out.
  std::vector<Blob> blobs(static_cast<size_t>(std::max(0, count - 1)));
  const double base = o.black + 0.05 * (o.white - o.black);
  for (int label = 1; label < count; ++label) {
    const int* st = stats.ptr<int>(label);
    Blob& blob = blobs[static_cast<size_t>(label - 1)];
    blob.area = st[cv::CC_STAT_AREA];
    const int bx0 = std::max(0, st[cv::CC_STAT_LEFT] - 2);
    const int by0 = std::max(0, st[cv::CC_STAT_TOP] - 2);
    const int bx1 = std::min(roi.width - 1, st[cv::CC_STAT_LEFT] + st[cv::CC_STAT_WIDTH] + 1);
    const int by1 = std::min(roi.height - 1, st[cv::CC_STAT_TOP] + st[cv::CC_STAT_HEIGHT] + 1);
    double weight = 0.0;
    Eigen::Vector2d moment = Eigen::Vector2d::Zero();
    for (int r = by0; r <= by1; ++r) {
      const int* lab = labels.ptr<int>(r);
      const uchar* src = gray.ptr<uchar>(y0 + r) + x0;
      for (int c = bx0; c <= bx1; ++c) {
        if (lab[c] != 0 && lab[c] != label) continue;
        const double w = src[c] - base;
        if (w <= 0.0) continue;
        const Eigen::Vector2d q(x0 + c, y0 + r);
        if (e.Normalise(q).squaredNorm() > 0.93 * 0.93) continue;
        weight += w;
        moment += w * q;
      }
    }
    blob.centre = moment / std::max(weight, 1e-9);
    blob.normalised = e.Normalise(blob.centre);
  }
  return blobs;
}

}  // namespace

std::optional<MeasuredMarker> MeasureCodedMarker(const cv::Mat& gray, const Ellipse& initial,
                                                 const DecodeOptions& options) {
  const auto outline = RefineOutline(gray, initial, options.min_contrast);
  if (!outline || outline->white - outline->black < options.min_contrast) return std::nullopt;
  const Ellipse& e = outline->ellipse;
  if (e.b < 0.25 * e.a || 2.0 * e.b < 0.5 * options.min_marker_px) return std::nullopt;
  auto blobs = FindDots(gray, *outline);
  if (!blobs) return std::nullopt;

  // Expected areas (image px) of a code dot (radius 0.09 R) and an
  // orientation dot (0.15 R); specks far below a code dot are noise.
  const double ellipse_area = M_PI * e.a * e.b;
  const double code_area = 0.0081 * ellipse_area;
  const double orientation_area = 0.0225 * ellipse_area;
  std::erase_if(*blobs, [&](const Blob& b) { return b.area < 0.25 * code_area; });
  if (blobs->size() < 3 || blobs->size() > 9) return std::nullopt;
  for (const Blob& b : *blobs) {
    if (b.area > 2.0 * orientation_area) return std::nullopt;  // not a dot of ours
  }
  std::sort(blobs->begin(), blobs->end(),
            [](const Blob& l, const Blob& r) { return l.area > r.area; });
  if (blobs->size() > 3 && (*blobs)[2].area < 1.4 * (*blobs)[3].area) return std::nullopt;

  // Distance rule in the frame where the outline is a circle of radius 1
  // (R = 1, p = 0.5): the closest pair is D1/D2, the third is D3, and of the
  // pair the one nearer D3 is D2. Undoing the ellipse first keeps the rule
  // valid under strong obliquity, where image distances are foreshortened.
  const Eigen::Vector2d n[3] = {(*blobs)[0].normalised, (*blobs)[1].normalised,
                                (*blobs)[2].normalised};
  const double d01 = (n[0] - n[1]).norm(), d02 = (n[0] - n[2]).norm(), d12 = (n[1] - n[2]).norm();
  int i3 = 2, ia = 0, ib = 1;  // ia/ib the closest pair
  if (d02 < d01 && d02 <= d12) {
    i3 = 1, ia = 0, ib = 2;
  } else if (d12 < d01 && d12 < d02) {
    i3 = 0, ia = 1, ib = 2;
  }
  const bool a_nearer = (n[ia] - n[i3]).norm() < (n[ib] - n[i3]).norm();
  const int i2 = a_nearer ? ia : ib;
  const int i1 = a_nearer ? ib : ia;
  const double d12n = (n[i1] - n[i2]).norm(), d23n = (n[i2] - n[i3]).norm(),
               d13n = (n[i1] - n[i3]).norm();
  if (d12n < 0.3 || d12n > 0.7 || d23n < 0.7 || d23n > 1.3 || d13n < 0.8 || d13n > 1.45) {
    return std::nullopt;
  }
  const Eigen::Vector2d a = n[i1] - n[i2], b = n[i3] - n[i2];
  if (a.x() * b.y() - a.y() * b.x() <= 0.0) return std::nullopt;  // mirrored

  std::vector<Eigen::Vector2d> lattice = {Lattice(kD1), Lattice(kD2), Lattice(kD3)};
  std::vector<Eigen::Vector2d> image = {(*blobs)[static_cast<size_t>(i1)].centre,
                                        (*blobs)[static_cast<size_t>(i2)].centre,
                                        (*blobs)[static_cast<size_t>(i3)].centre};
  lattice.emplace_back(0.0, 0.0);
  image.push_back(e.centre);
  auto h = FitHomography(lattice, image);
  if (!h) return std::nullopt;
  // The code positions from the rim and the orientation dots together: the
  // homography that carries the rim onto the outline and the three dots
  // onto their blobs (outline_homography.h). The four points alone (the
  // dots and the ellipse centre, all on rows v <= 0) leave the perspective
  // loose, and extrapolated to the row v = +1 a dot's predicted place can
  // be off by half a pitch.
  {
    std::vector<DotSighting> orientation;
    for (size_t k = 0; k < 3; ++k) {
      orientation.push_back({lattice[k], kOrientationDotRadius, image[k]});
    }
    if (const auto framed = FitOutlineHomography(e, orientation, *h)) h = framed;
  }

  // Code dots: every remaining blob must sit on a code position.
  int internal = 63;
  const double orientation_min = (*blobs)[2].area;
  for (size_t k = 3; k < blobs->size(); ++k) {
    const Blob& blob = (*blobs)[k];
    int found = -1;
    for (int q = 0; q < 6; ++q) {
      const Eigen::Vector2d predicted = e.Normalise(Apply(*h, Lattice(kCodeDotLattice[q])));
      if ((predicted - blob.normalised).norm() < 0.15) found = q;
    }
    if (found < 0 || !(internal & (1 << found))) return std::nullopt;  // stray or doubled
    if (blob.area * 1.4 > orientation_min) return std::nullopt;
    internal &= ~(1 << found);
    lattice.push_back(Lattice(kCodeDotLattice[found]));
    image.push_back(blob.centre);
  }

  // Image of the disk centre: the origin under the homography that carries
  // the rim onto the outline and the dots onto their blobs (see
  // outline_homography.h). The outline centre itself is no dot: drop it.
  lattice.erase(lattice.begin() + 3);
  image.erase(image.begin() + 3);
  std::vector<DotSighting> sightings;
  for (size_t k = 0; k < lattice.size(); ++k) {
    sightings.push_back({lattice[k], k < 3 ? kOrientationDotRadius : kCodeDotRadius, image[k]});
  }
  const auto fitted = FitOutlineHomography(e, sightings, *h);
  if (!fitted) return std::nullopt;
  h = fitted;
  const Eigen::Vector2d centre = Apply(*h, Eigen::Vector2d::Zero());
  // Every orientation dot must fit the refined lattice.
  for (size_t k = 0; k < 3; ++k) {
    if ((e.Normalise(Apply(*h, lattice[k])) - e.Normalise(image[k])).norm() > 0.1) {
      return std::nullopt;
    }
  }

  MeasuredMarker m;
  m.kind = MarkerKind::kCoded;
  m.internal = internal;
  m.pixel = centre;
  m.image_from_marker = *h;
  m.outline.ellipse_centre = e.centre;
  m.outline.semi_axis_a = e.a;
  m.outline.semi_axis_b = e.b;
  m.outline.angle_rad = e.angle;
  return m;
}

// ---------------------------------------------------------------------------
// Common markers

namespace {

// The profile's sample spacing (px): bilinear samples closer than about
// half a pixel add no information to a darkness-weighted centre.
constexpr double kProfileSamplePx = 0.4;

// Darkness-weighted centre of a profile across a bar between image points
// `from` and `to`. Pixels lighter than `floor` (just below the white) weigh
// nothing, so noise on the white does not pull the centre to the middle.
bool BarProfileCentre(const cv::Mat& gray, const Eigen::Vector2d& from, const Eigen::Vector2d& to,
                      double white, double floor, Eigen::Vector2d* centre, double* mass) {
  const double length = (to - from).norm();
  const int samples = std::clamp(static_cast<int>(length / kProfileSamplePx), 8, 96);
  double sum_w = 0.0;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (int i = 0; i <= samples; ++i) {
    const Eigen::Vector2d q = from + (to - from) * (static_cast<double>(i) / samples);
    double v = 0.0;
    if (!SampleBilinear(gray, q.x(), q.y(), &v)) return false;
    const double w = std::max(0.0, floor - v);
    sum_w += w;
    sum += w * q;
  }
  if (sum_w <= 0.0) return false;
  *centre = sum / sum_w;
  *mass = sum_w * length / samples / (white - floor);  // ~ bar width in px
  return true;
}

// MeasureCommonMarker's figures, in marker units (the square of side S = 1
// about the origin: a white disk of radius 0.30, a black cross of bars 0.40
// long and 0.05 wide; marker_geometry.h) unless they say otherwise.
// The white level: on a circle between the arms' ends (0.20) and the disk's
// rim (0.30), at this many points.
constexpr double kWhiteRadius = 0.25;
constexpr int kWhiteSamples = 16;
// The black level: on the square outside the disk, on the axes and on the
// diagonals.
constexpr double kBlackOnAxis = 0.4;
constexpr double kBlackOnDiagonal = 0.38;
// The cross test: each arm is probed this far out, at this many steps of
// this size either side across it; between the arms the disk is probed on
// the diagonals at (kBetweenArms, kBetweenArms).
constexpr double kArmProbe = 0.12;
constexpr int kArmProbeSteps = 3;
constexpr double kArmProbeStep = 0.02;
constexpr double kBetweenArms = 0.12;
// In a bar's profile, pixels lighter than this share of the contrast below
// the white weigh nothing.
constexpr double kFloorBelowWhite = 0.2;
// The profiles across each arm: from kStationStart out over kStationSpan,
// one per kStationSpacingPx pixels of the side (at least kMinStations per
// arm), each reaching kHalfAcross either side of the bar.
constexpr double kStationStart = 0.08;
constexpr double kStationSpan = 0.1;
constexpr double kStationSpacingPx = 0.6;
constexpr int kMinStations = 4;
constexpr double kHalfAcross = 0.09;
// A profile whose dark mass (~ the bar's width in px) is under this share
// of the printed bar width holds no bar.
constexpr double kMinBarMass = 0.3;
constexpr double kBarWidth = 0.05;
// Bar centres farther from the fitted line than this many median residuals
// (and than kMinOutlierPx pixels) are left out of the second fit.
constexpr double kOutlierMedians = 3.0;
constexpr double kMinOutlierPx = 0.15;
// The bars must cross at least this far from parallel (20°)...
constexpr double kMinBarAngle = M_PI / 9;
// ...and no farther from the square's projected centre than this share of
// its side (px).
constexpr double kMaxCentreShift = 0.12;

// The image at marker point (u, v) under `h` (marker -> image).
bool SampleMarker(const cv::Mat& gray, const Eigen::Matrix3d& h, double u, double v, double* out) {
  const Eigen::Vector2d q = Apply(h, Eigen::Vector2d(u, v));
  return SampleBilinear(gray, q.x(), q.y(), out);
}

// Levels: white of the disk between the cross and its rim, black of the
// square outside the disk. False where a sample leaves the image.
bool CommonMarkerLevels(const cv::Mat& gray, const Eigen::Matrix3d& h, double* white,
                        double* black) {
  std::vector<double> whites, blacks;
  for (int k = 0; k < kWhiteSamples; ++k) {
    const double t = 2.0 * M_PI * (k + 0.5) / kWhiteSamples;
    double v = 0.0;
    if (!SampleMarker(gray, h, kWhiteRadius * std::cos(t), kWhiteRadius * std::sin(t), &v))
      return false;
    whites.push_back(v);
  }
  for (const auto& [u, v] : {std::pair{kBlackOnAxis, 0.0},
                             {-kBlackOnAxis, 0.0},
                             {0.0, kBlackOnAxis},
                             {0.0, -kBlackOnAxis},
                             {kBlackOnDiagonal, kBlackOnDiagonal},
                             {-kBlackOnDiagonal, kBlackOnDiagonal},
                             {kBlackOnDiagonal, -kBlackOnDiagonal},
                             {-kBlackOnDiagonal, -kBlackOnDiagonal}}) {
    double s = 0.0;
    if (!SampleMarker(gray, h, u, v, &s)) return false;
    blacks.push_back(s);
  }
  *white = Median(whites);
  *black = Median(blacks);
  return true;
}

// A cross, not a blank disk or a ring target: dark on the bars, white
// between them.
// (The darkest of a few samples across each arm: a bar foreshortened to
// a pixel or two is easy to miss with one sample.)
bool LooksLikeCross(const cv::Mat& gray, const Eigen::Matrix3d& h, double mid) {
  for (const auto& [u, v] :
       {std::pair{kArmProbe, 0.0}, {-kArmProbe, 0.0}, {0.0, kArmProbe}, {0.0, -kArmProbe}}) {
    double darkest = 255.0;
    for (int k = -kArmProbeSteps; k <= kArmProbeSteps; ++k) {
      double s = 0.0;
      const double across = kArmProbeStep * k;
      if (!SampleMarker(gray, h, u + (u == 0.0 ? across : 0.0), v + (v == 0.0 ? across : 0.0),
                        &s)) {
        return false;
      }
      darkest = std::min(darkest, s);
    }
    if (darkest > mid) return false;
  }
  for (const auto& [u, v] : {std::pair{kBetweenArms, kBetweenArms},
                             {-kBetweenArms, kBetweenArms},
                             {kBetweenArms, -kBetweenArms},
                             {-kBetweenArms, -kBetweenArms}}) {
    double s = 0.0;
    if (!SampleMarker(gray, h, u, v, &s) || s < mid) return false;
  }
  return true;
}

// The side of the square in the image (px): the root of its outline's area.
double QuadSidePx(const std::array<Eigen::Vector2d, 4>& corners) {
  double quad_area = 0.0;
  for (size_t k = 0; k < 4; ++k) {
    const Eigen::Vector2d& p = corners[k];
    const Eigen::Vector2d& q = corners[(k + 1) % 4];
    quad_area += 0.5 * (p.x() * q.y() - q.x() * p.y());
  }
  return std::sqrt(std::abs(quad_area));
}

// The ends of the profiles across bar `bar` (0 along u, v = 0; 1 along v),
// per_arm on either arm, in the image.
std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> BarStations(const Eigen::Matrix3d& h,
                                                                     int bar, int per_arm) {
  auto marker_point = [bar](double along, double across) {
    return bar == 0 ? Eigen::Vector2d(along, across) : Eigen::Vector2d(across, along);
  };
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> stations;  // profile ends
  for (int side = -1; side <= 1; side += 2) {
    for (int k = 0; k < per_arm; ++k) {
      const double along = side * (kStationStart + kStationSpan * k / std::max(1, per_arm - 1));
      stations.emplace_back(Apply(h, marker_point(along, -kHalfAcross)),
                            Apply(h, marker_point(along, kHalfAcross)));
    }
  }
  return stations;
}

// A bar's centre line through its profiles' centres, fitted twice (the
// profiles re-centred on the first fit, the centres far off it left out);
// none when too few profiles hold the bar.
std::optional<Line2> FitBarLine(const cv::Mat& gray, const Eigen::Matrix3d& h, int bar, int per_arm,
                                double white, double floor, double side_px) {
  const auto stations = BarStations(h, bar, per_arm);
  std::optional<Line2> line;
  for (int pass = 0; pass < 2; ++pass) {
    // The first pass only places the line the second re-centres its
    // profiles on: every other profile does.
    const size_t stride = pass == 0 ? 2 : 1;
    const auto needed = static_cast<size_t>(pass == 0 ? (per_arm + 1) / 2 : per_arm);
    std::vector<Eigen::Vector2d> centres;
    for (size_t k = 0; k < stations.size(); k += stride) {
      auto [from, to] = stations[k];
      if (line) {  // re-centre the profile on the fitted line
        Line2 across;
        across.point = from;
        across.direction = (to - from).normalized();
        const auto c = Intersect(across, *line);
        if (!c) return std::nullopt;
        const Eigen::Vector2d half = 0.5 * (to - from);
        from = *c - half;
        to = *c + half;
      }
      Eigen::Vector2d c;
      double mass;
      if (!BarProfileCentre(gray, from, to, white, floor, &c, &mass)) return std::nullopt;
      if (mass < kMinBarMass * kBarWidth * side_px) continue;  // no bar here
      centres.push_back(c);
    }
    if (centres.size() < needed) return std::nullopt;
    line = FitLine(centres);
    if (!line) return std::nullopt;
    std::vector<double> residual;
    for (const auto& c : centres) residual.push_back(line->Distance(c));
    const double limit = std::max(kMinOutlierPx, kOutlierMedians * Median(residual));
    std::vector<Eigen::Vector2d> kept;
    for (size_t i = 0; i < centres.size(); ++i) {
      if (residual[i] <= limit) kept.push_back(centres[i]);
    }
    if (kept.size() < needed) return std::nullopt;
    line = FitLine(kept);
    if (!line) return std::nullopt;
  }
  return line;
}

}  // namespace

std::optional<MeasuredMarker> MeasureCommonMarker(const cv::Mat& gray,
                                                  const std::array<Eigen::Vector2d, 4>& corners,
                                                  const DecodeOptions& options) {
  const std::array<Eigen::Vector2d, 4> square = {
      Eigen::Vector2d(-0.5, -0.5), Eigen::Vector2d(0.5, -0.5), Eigen::Vector2d(0.5, 0.5),
      Eigen::Vector2d(-0.5, 0.5)};
  const auto h = FitHomography(square, corners);
  if (!h) return std::nullopt;
  double white = 0.0, black = 0.0;
  if (!CommonMarkerLevels(gray, *h, &white, &black)) return std::nullopt;
  if (white - black < options.min_contrast) return std::nullopt;
  const double mid = 0.5 * (white + black);
  if (!LooksLikeCross(gray, *h, mid)) return std::nullopt;

  const double side_px = QuadSidePx(corners);
  const double floor = white - kFloorBelowWhite * (white - black);
  const int per_arm =
      std::max(kMinStations, static_cast<int>(kStationSpan * side_px / kStationSpacingPx));
  // The two bars' centre lines: bar 0 along u (v = 0), bar 1 along v.
  std::array<Line2, 2> lines;
  for (int bar = 0; bar < 2; ++bar) {
    const auto line = FitBarLine(gray, *h, bar, per_arm, white, floor, side_px);
    if (!line) return std::nullopt;
    lines[static_cast<size_t>(bar)] = *line;
  }
  const auto cross = Intersect(lines[0], lines[1]);
  if (!cross) return std::nullopt;
  const double angle = std::abs(lines[0].direction.dot(lines[1].direction));
  if (angle > std::cos(kMinBarAngle)) return std::nullopt;  // bars under 20° apart
  const Eigen::Vector2d predicted = Apply(*h, Eigen::Vector2d::Zero());
  if ((*cross - predicted).norm() > kMaxCentreShift * side_px) return std::nullopt;

  MeasuredMarker m;
  m.kind = MarkerKind::kCommon;
  m.pixel = *cross;
  Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
  shift.topRightCorner<2, 1>() = *cross - predicted;
  m.image_from_marker = shift * *h;
  m.outline.corners = corners;
  return m;
}

}  // namespace rigcal::decode
