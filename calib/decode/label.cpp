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

#include "calib/decode/geometry.h"
#include "calib/decode/resection.h"

namespace rigcal::decode {
namespace {

constexpr int kMaxGapSteps = 3;  // grid growing steps over up to two empty positions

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

bool SamePlane(const FieldMarker& a, const FieldMarker& b) {
  if (!a.normal || !b.normal) return true;  // unknown: assume one plane
  return a.normal->dot(*b.normal) > std::cos(10.0 * M_PI / 180.0);
}

bool KindMatches(const MeasuredMarker& m, const FieldMarker& f) {
  if (m.kind != f.kind) return false;
  return m.kind != MarkerKind::kCoded || m.internal == f.internal;
}

struct Scales {
  std::optional<double> grid_per_lattice;  // coded: pitch in lattice units p = R/2
  std::optional<double> grid_per_side;     // common: pitch in units of S
};

// Maps grid offsets (columns, rows) to the image about a marker.
Eigen::Matrix3d GridFrame(const Eigen::Matrix3d& image_from_marker, double grid_in_marker_units,
                          int quarter_turns) {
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

// Pairwise verdicts between coded markers' grids. doubt[a][b]: grid b
// gives a's seed another code, or reached it where the field has another
// marker; with b accepted, a's code was misread. Any other clash says only
// that one of the two grids grew wrong (a long step under strong
// perspective, a fold the field's normals do not show).
struct GridVerdicts {
  std::vector<std::vector<int>> agree, disagree, doubt;
};

// The verdicts between every two of `grids`, over `n` detections.
GridVerdicts CompareGrids(const std::vector<Grid>& grids, size_t n) {
  const size_t m = grids.size();
  std::vector<std::vector<int>> agree(m, std::vector<int>(m, 0)), disagree = agree, doubt = agree;
  auto doubts = [&](const Grid& by, const Grid& of) {
    const auto seed = static_cast<size_t>(of.seed);
    if (by.labels[seed] && *by.labels[seed] != *of.labels[seed]) return true;
    return std::find(by.contradicted.begin(), by.contradicted.end(), of.seed) !=
           by.contradicted.end();
  };
  for (size_t a = 0; a < m; ++a) {
    for (size_t b = a + 1; b < m; ++b) {
      int same = 0, differ = 0;
      for (size_t i = 0; i < n; ++i) {
        if (grids[a].labels[i] && grids[b].labels[i]) {
          (*grids[a].labels[i] == *grids[b].labels[i] ? same : differ) += 1;
        }
      }
      for (const int c : grids[a].contradicted) differ += c == grids[b].seed;
      for (const int c : grids[b].contradicted) differ += c == grids[a].seed;
      agree[a][b] = agree[b][a] = differ == 0 && same > 0;
      disagree[a][b] = disagree[b][a] = differ > 0;
      doubt[a][b] = doubts(grids[b], grids[a]);
      doubt[b][a] = doubts(grids[a], grids[b]);
    }
  }
  return {std::move(agree), std::move(disagree), std::move(doubt)};
}

// Greedy consensus: the best-supported grids first; a grid whose seed an
// accepted grid doubts is a coding gross error. One that clashes with an
// accepted grid otherwise adds nothing but its seed's own code, which the
// resection checks like every other label.
std::vector<size_t> ConsensusOrder(const std::vector<Grid>& grids, const GridVerdicts& v) {
  const size_t m = grids.size();
  const auto& agree = v.agree;
  const auto& disagree = v.disagree;
  const auto& doubt = v.doubt;
  std::vector<size_t> order(m);
  for (size_t a = 0; a < m; ++a) order[a] = a;
  auto support = [&](size_t a) {
    int s = 0;
    for (size_t b = 0; b < m; ++b) s += agree[a][b] - disagree[a][b];
    return s;
  };
  // How many other grids find this one's seed where the field has another
  // coded marker: a grid that explains another's seed as a gross error,
  // and is not itself explained so, goes first.
  auto doubted = [&](size_t a) {
    int k = 0;
    for (size_t b = 0; b < m; ++b) k += doubt[a][b];
    return k;
  };
  std::sort(order.begin(), order.end(), [&](size_t l, size_t r) {
    if (grids[l].kind_clashes != grids[r].kind_clashes) {
      return grids[l].kind_clashes < grids[r].kind_clashes;
    }
    if (doubted(l) != doubted(r)) return doubted(l) < doubted(r);
    const int sl = support(l), sr = support(r);
    if (sl != sr) return sl > sr;
    const int el = grids[l].field_mismatches + static_cast<int>(grids[l].contradicted.size());
    const int er = grids[r].field_mismatches + static_cast<int>(grids[r].contradicted.size());
    if (el != er) return el < er;
    return grids[l].size() > grids[r].size();
  });
  return order;
}

// The grids in consensus order: accepted, kept for their seed's code only,
// or their seed rejected (why).
void AcceptGrids(const std::vector<Grid>& grids, const GridVerdicts& v,
                 const std::vector<size_t>& order, std::vector<std::string>* why_out,
                 std::vector<size_t>* accepted, std::vector<size_t>* seed_only) {
  std::vector<std::string>& why = *why_out;
  for (const size_t a : order) {
    int against = 0, grown_against = 0;
    for (const size_t b : *accepted) {
      against += v.doubt[a][b];
      grown_against += v.disagree[a][b] && !v.doubt[a][b];
    }
    const auto seed = static_cast<size_t>(grids[a].seed);
    const int errors = grids[a].Errors();
    if (against > 0) {
      why[seed] = "disagrees with " + std::to_string(against) + " other coded marker" +
                  (against == 1 ? "" : "s");
      continue;
    }
    if (grown_against > 0) {
      seed_only->push_back(a);
      continue;
    }
    if (errors > 0 && errors * 2 > static_cast<int>(grids[a].size())) {
      why[seed] = "its grid contradicts the field at " + std::to_string(errors) + " markers";
      continue;
    }
    accepted->push_back(a);
  }
}

// A grid that no other coded marker's grid confirms stands on its seed's
// code alone; when it puts a marker where the field has one of the other
// kind, the code is contradicted by the geometry (a misprint, a swap, a
// misread) and the seed is rejected, even when it is the only one in the
// image. Markers that are themselves rejected coded markers (one printed
// where the field has a common marker clashes with every grid) do not
// count. A confirmed grid's clash is a step that went wrong; the
// resection check deals with it.
void DropUnconfirmed(const std::vector<Grid>& grids, const GridVerdicts& v,
                     std::vector<std::string>* why_out, std::vector<size_t>* accepted,
                     std::vector<size_t>* seed_only) {
  std::vector<std::string>& why = *why_out;
  const size_t m = grids.size();
  const auto& agree = v.agree;
  auto confirmed = [&](size_t a) {
    for (size_t b = 0; b < m; ++b) {
      if (b != a && agree[a][b] && why[static_cast<size_t>(grids[b].seed)].empty()) return true;
    }
    return false;
  };
  auto contradicted_by_field = [&](size_t a) {
    if (confirmed(a)) return false;
    int k = 0;
    for (const int j : grids[a].clash_detections) k += why[static_cast<size_t>(j)].empty();
    if (k == 0) return false;
    why[static_cast<size_t>(grids[a].seed)] =
        "its grid, which no other coded marker confirms, puts " + std::to_string(k) +
        " marker(s) where the field has one of the other kind";
    return true;
  };
  std::erase_if(*accepted, contradicted_by_field);
  std::erase_if(*seed_only, contradicted_by_field);
}

// The accepted grids' labels, then the seed-only grids' seeds, where no
// label is yet.
void MergeGridLabels(const std::vector<Grid>& grids, const std::vector<size_t>& accepted,
                     const std::vector<size_t>& seed_only,
                     std::vector<std::optional<uint16_t>>* labels_out) {
  std::vector<std::optional<uint16_t>>& labels = *labels_out;
  for (const size_t a : accepted) {
    for (size_t i = 0; i < labels.size(); ++i) {
      if (grids[a].labels[i] && !labels[i]) labels[i] = grids[a].labels[i];
    }
  }
  for (const size_t a : seed_only) {
    const auto seed = static_cast<size_t>(grids[a].seed);
    if (!labels[seed]) labels[seed] = grids[a].labels[seed];
  }
}

class Labeller {
 public:
  Labeller(const std::vector<MeasuredMarker>& found, const Field& field,
           const DecodeOptions& options, cv::Size image_size)
      : found_(found), grid_(field), options_(options), image_size_(image_size) {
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
  // (grid offsets -> image), in grid units; only detections on the frame's
  // side of its vanishing line count.
  void NearestInFrame(const Eigen::Matrix3d& frame, const Eigen::Vector2d& offset, int* best,
                      double* best_d, double* second_d) const {
    const Eigen::Matrix3d inverse = frame.inverse();
    const double side = (inverse * Apply(frame, offset).homogeneous()).z();
    *best = -1;
    *best_d = *second_d = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < found_.size(); ++j) {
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

  std::optional<Eigen::Matrix3d> FrameOf(int det, const Eigen::Vector2d* along_col) const;
  Grid GrowFrom(int seed) const;
  Grid TwoStep() const;
  std::optional<Resection> Resect(std::vector<std::optional<uint16_t>>* labels,
                                  std::vector<std::string>* why) const;
  bool CheckAgainstField(const Resection& model, std::vector<std::optional<uint16_t>>* labels,
                         std::vector<std::string>* why) const;
  bool Propagate(std::vector<std::optional<uint16_t>>* labels,
                 const std::vector<std::string>& why) const;
  // Run's stages, in its order.
  std::vector<int> FindSeeds(std::vector<std::string>* why) const;
  void LabelTwoStep(const std::vector<int>& seeds, std::vector<std::optional<uint16_t>>* labels,
                    std::vector<std::string>* why) const;
  void LabelByGrids(const std::vector<int>& seeds, std::vector<std::optional<uint16_t>>* labels,
                    std::vector<std::string>* why) const;
  void ResectAndCheck(std::vector<std::optional<uint16_t>>* labels,
                      std::vector<std::string>* why) const;
  ImageDetections AssembleDetections(const std::vector<std::optional<uint16_t>>& labels,
                                     const std::vector<std::string>& why) const;

  const std::vector<MeasuredMarker>& found_;
  FieldGrid grid_;
  const DecodeOptions& options_;
  cv::Size image_size_;
  Scales scales_;
};

// The grid frame of a detection. For a common marker the quarter turn is
// chosen to bring its +column direction closest to `along_col` (the
// neighbour's); a coded marker's frame is fixed by its dots.
std::optional<Eigen::Matrix3d> Labeller::FrameOf(int det, const Eigen::Vector2d* along_col) const {
  const MeasuredMarker& m = found_[static_cast<size_t>(det)];
  if (m.kind == MarkerKind::kCoded) {
    if (!scales_.grid_per_lattice) return std::nullopt;
    return GridFrame(m.image_from_marker, *scales_.grid_per_lattice, 0);
  }
  if (!scales_.grid_per_side || along_col == nullptr) return std::nullopt;
  int best_k = 0;
  double best = -2.0;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Matrix3d f = GridFrame(m.image_from_marker, *scales_.grid_per_side, k);
    const Eigen::Vector2d dir = (Apply(f, Eigen::Vector2d(0.1, 0)) - m.pixel).normalized();
    const double c = dir.dot(along_col->normalized());
    if (c > best) best = c, best_k = k;
  }
  if (best < std::cos(M_PI / 6)) return std::nullopt;  // no quarter turn fits
  return GridFrame(m.image_from_marker, *scales_.grid_per_side, best_k);
}

// Grows the grid outward from coded marker `seed`: from each labelled marker,
// its own local frame predicts its four neighbours (stepping over up to two
// empty or unseen positions), and the detection found there, unambiguously
// and of the kind the field has there, takes that position's code. Growing
// stops at plane folds (different normals in the field); resection takes over
// there.
Grid Labeller::GrowFrom(int seed) const {
  Grid g;
  g.seed = seed;
  g.labels.assign(found_.size(), std::nullopt);
  const FieldMarker* seed_marker =
      grid_.field().FindByInternal(found_[static_cast<size_t>(seed)].internal);
  if (seed_marker == nullptr) return g;
  g.labels[static_cast<size_t>(seed)] = seed_marker->code;
  std::vector<Eigen::Matrix3d> frames(found_.size());
  const auto seed_frame = FrameOf(seed, nullptr);
  if (!seed_frame) return g;
  frames[static_cast<size_t>(seed)] = *seed_frame;
  std::vector<int> queue = {seed};
  static const int kDirs[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
  for (size_t head = 0; head < queue.size(); ++head) {
    const int i = queue[head];
    const auto ui = static_cast<size_t>(i);
    const uint16_t code = *g.labels[ui];
    const int col = ExternalCodeColumn(code), row = ExternalCodeRow(code);
    const FieldMarker* here = grid_.At(col, row);
    for (const auto& dir : kDirs) {
      for (int step = 1; step <= kMaxGapSteps; ++step) {
        const FieldMarker* target = grid_.At(col + dir[0] * step, row + dir[1] * step);
        if (target == nullptr) continue;  // an empty grid position: step over it
        if (here != nullptr && !SamePlane(*here, *target)) break;
        const Eigen::Vector2d offset(dir[0] * step, dir[1] * step);
        const Eigen::Vector2d predicted = Apply(frames[ui], offset);
        const double pitch = (predicted - found_[ui].pixel).norm() / step;
        // Distances in grid units of this marker's frame: under strong
        // foreshortening the rows may be a third of a column apart in the
        // image, and a pixel tolerance would be too loose one way and too
        // tight the other.
        int j;
        double d, d2;
        NearestInFrame(frames[ui], offset, &j, &d, &d2);
        if (j < 0 || d > options_.match_tolerance) continue;  // unseen: step on
        if (d2 < 0.5) break;                                  // ambiguous
        const auto uj = static_cast<size_t>(j);
        const MeasuredMarker& m = found_[uj];
        if (!KindMatches(m, *target)) {
          if (m.kind != target->kind) {
            ++g.kind_clashes;
            g.clash_detections.push_back(j);
          }
          if (m.kind == MarkerKind::kCoded) {
            g.contradicted.push_back(j);
          } else {
            ++g.field_mismatches;
          }
          break;
        }
        if (g.labels[uj]) {
          if (*g.labels[uj] != target->code) {
            ++g.field_mismatches;
            g.conflicted.push_back(i);
            g.conflicted.push_back(j);
          }
          break;
        }
        // Continue from the new marker in its own frame, turned to agree
        // with this one's column direction.
        const Eigen::Vector2d along = Apply(frames[ui], Eigen::Vector2d(0.1, 0)) - found_[ui].pixel;
        const auto frame = FrameOf(j, &along);
        if (!frame) break;
        const double own_pitch = (Apply(*frame, offset / step) - m.pixel).norm();
        if (own_pitch < 0.5 * pitch || own_pitch > 2.0 * pitch) break;
        g.labels[uj] = target->code;
        frames[uj] = *frame;
        queue.push_back(j);
        break;
      }
    }
  }
  // A coded marker the grid reached by one path with the wrong position and
  // labelled by another with its own code was a step that missed (a long
  // step over gaps under strong perspective), not a contradiction.
  std::erase_if(g.contradicted, [&](int j) {
    const auto uj = static_cast<size_t>(j);
    const FieldMarker* own = grid_.field().FindByInternal(found_[uj].internal);
    return own != nullptr && g.labels[uj] && *g.labels[uj] == own->code;
  });
  // A coded marker reached from several sides is one contradiction.
  std::sort(g.contradicted.begin(), g.contradicted.end());
  g.contradicted.erase(std::unique(g.contradicted.begin(), g.contradicted.end()),
                       g.contradicted.end());
  // Which of two paths stepped wrong the grid cannot tell: both ends lose
  // their labels (the resection may give them back).
  for (const int c : g.conflicted) {
    if (c != seed) g.labels[static_cast<size_t>(c)].reset();
  }
  return g;
}

// The paper's two-step rule (section 3.3): in the frame of the first coded
// marker in reading order (origin its centre, x towards D1, image-plane
// rotation only), columns are split where sorted x jumps by more than 2a (a =
// the coded marker's semi-major axis), the column through the origin gets
// the coded marker's column; within each column, rows by sorted y, the row
// through the origin the coded marker's row.
Grid Labeller::TwoStep() const {
  Grid g;
  g.labels.assign(found_.size(), std::nullopt);
  int start = -1;
  for (size_t i = 0; i < found_.size(); ++i) {
    const MeasuredMarker& m = found_[i];
    if (m.kind != MarkerKind::kCoded || grid_.field().FindByInternal(m.internal) == nullptr)
      continue;
    if (start < 0 || std::make_pair(m.pixel.y(), m.pixel.x()) <
                         std::make_pair(found_[static_cast<size_t>(start)].pixel.y(),
                                        found_[static_cast<size_t>(start)].pixel.x())) {
      start = static_cast<int>(i);
    }
  }
  if (start < 0) return g;
  g.seed = start;
  const MeasuredMarker& s = found_[static_cast<size_t>(start)];
  const uint16_t start_code = grid_.field().FindByInternal(s.internal)->code;
  const Eigen::Vector2d ex =
      (Apply(s.image_from_marker, Eigen::Vector2d(1, 0)) - s.pixel).normalized();
  const Eigen::Vector2d ey(-ex.y(), ex.x());
  const double a = s.outline.semi_axis_a;
  std::vector<std::pair<Eigen::Vector2d, int>> pts;
  for (size_t i = 0; i < found_.size(); ++i) {
    const Eigen::Vector2d d = found_[i].pixel - s.pixel;
    pts.push_back({Eigen::Vector2d(d.dot(ex), d.dot(ey)), static_cast<int>(i)});
  }
  std::sort(pts.begin(), pts.end(),
            [](const auto& l, const auto& r) { return l.first.x() < r.first.x(); });
  std::vector<std::vector<std::pair<Eigen::Vector2d, int>>> columns(1);
  for (size_t k = 0; k < pts.size(); ++k) {
    if (k > 0 && pts[k].first.x() - pts[k - 1].first.x() > 2.0 * a) columns.emplace_back();
    columns.back().push_back(pts[k]);
  }
  int start_column = -1;
  for (size_t c = 0; c < columns.size(); ++c) {
    double mean_abs = 0.0;
    for (const auto& p : columns[c]) mean_abs += std::abs(p.first.x());
    mean_abs /= static_cast<double>(columns[c].size());
    if (mean_abs < a) start_column = static_cast<int>(c);
  }
  if (start_column < 0) return g;
  for (size_t c = 0; c < columns.size(); ++c) {
    auto& column = columns[c];
    std::sort(column.begin(), column.end(),
              [](const auto& l, const auto& r) { return l.first.y() < r.first.y(); });
    int start_row = -1;
    for (size_t d = 0; d < column.size(); ++d) {
      if (std::abs(column[d].first.y()) < a) start_row = static_cast<int>(d);
    }
    if (start_row < 0) continue;
    for (size_t d = 0; d < column.size(); ++d) {
      const int col = ExternalCodeColumn(start_code) + static_cast<int>(c) - start_column;
      const int row = ExternalCodeRow(start_code) + static_cast<int>(d) - start_row;
      const FieldMarker* f = grid_.At(col, row);
      const auto det = static_cast<size_t>(column[d].second);
      if (f == nullptr) continue;
      if (!KindMatches(found_[det], *f)) {
        if (found_[det].kind == MarkerKind::kCoded) g.contradicted.push_back(column[d].second);
        continue;
      }
      g.labels[det] = f->code;
    }
  }
  return g;
}

// Resection of the image against the labelled markers' surveyed points, then
// guided matching of the rest: each unlabelled detection that is the mutual
// nearest of a projected field marker of its kind, within the match
// tolerance of the local projected pitch, takes that code. Rounds repeat
// while they add labels. Labelled markers the resection cannot place within
// a few pixels lose their label (coded ones are rejected).
std::optional<Resection> Labeller::Resect(std::vector<std::optional<uint16_t>>* labels,
                                          std::vector<std::string>* why) const {
  const Field& field = grid_.field();
  constexpr int kRounds = 6;
  // Labels the check took away are not given again by the matching.
  std::vector<std::pair<size_t, uint16_t>> refused;
  for (int round = 0; round < kRounds; ++round) {
    // The labelled markers are checked against the resection, the worst one
    // at a time with a refit after each. A label goes when its residual is
    // beyond six times the median, or beyond 0.4 of the distance to its
    // nearest labelled neighbour: a group of labels one pitch off (a grid
    // that grew wrong) pulls the fit and the median towards itself, but it
    // stays about a pitch from where the fit puts it.
    std::optional<Resection> model;
    double limit = 0.0;
    double radial = 0.0;
    bool radial_estimated = false;
    // The DLT first, until its check passes (it takes gross errors in its
    // stride); then the physical camera, whose check a group of labels on a
    // second plane that the DLT absorbed does not pass.
    bool physical = false;
    while (true) {
      std::vector<Eigen::Vector3d> world;
      std::vector<Eigen::Vector2d> image;
      std::vector<size_t> dets;
      for (size_t i = 0; i < found_.size(); ++i) {
        if (!(*labels)[i]) continue;
        const FieldMarker* f = field.FindByCode(*(*labels)[i]);
        if (f == nullptr || !f->position) continue;
        world.push_back(*f->position);
        image.push_back(found_[i].pixel);
        dets.push_back(i);
      }
      // The lens's radial distortion, once per round (from the median
      // residual, which a minority of wrong labels does not move).
      if (!radial_estimated) {
        radial = Resection::EstimateRadial(world, image, image_size_);
        radial_estimated = true;
      }
      model = Resection::Fit(world, image, image_size_, radial, physical);
      if (!model) return std::nullopt;
      std::vector<double> residual(dets.size(), std::numeric_limits<double>::infinity());
      for (size_t k = 0; k < dets.size(); ++k) {
        if (const auto p = model->Project(world[k])) {
          residual[k] = (*p - image[k]).norm();
        } else if (!physical) {
          residual[k] = 0.0;  // off a plane model's plane: for the physical camera to check
        }
      }
      std::vector<double> sorted = residual;
      std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2),
                       sorted.end());
      limit = std::max(3.0, 6.0 * sorted[sorted.size() / 2]);
      // The worst by its share of the limit that applies to it.
      size_t worst = 0;
      double worst_share = 0.0;
      for (size_t k = 0; k < dets.size(); ++k) {
        double spacing = std::numeric_limits<double>::infinity();
        for (size_t l = 0; l < dets.size(); ++l) {
          if (l != k) spacing = std::min(spacing, (image[l] - image[k]).norm());
        }
        // The physical camera judges a point only where the other points
        // fix it: where they do not (a few points on a second plane that
        // alone give the focal length), its prediction is uncertain.
        // Its residuals grow towards the corners, where the lens departs
        // from its one radial term, so it judges by the spacing alone: a
        // wrong label is about a pitch off.
        double tolerance = std::min(limit, 0.4 * spacing);
        if (model->physical()) {
          tolerance = std::max(0.4 * spacing, 4.0 * model->PredictionSigma(world[k]));
        }
        const double share = residual[k] / tolerance;
        if (share > worst_share) worst = k, worst_share = share;
      }
      if (worst_share <= 1.0) {
        if (physical) break;
        physical = true;
        continue;
      }
      const size_t i = dets[worst];
      refused.emplace_back(i, *(*labels)[i]);
      (*labels)[i].reset();
      if (found_[i].kind == MarkerKind::kCoded) {
        (*why)[i] = "disagrees with the resection on " + std::to_string(dets.size() - 1) +
                    " other labelled markers";
      }
    }

    // Every label the matching gives is checked by the next round's fit.
    if (round == kRounds - 1) return model;

    // Predictions of the field markers not yet matched.
    std::vector<bool> used_code(65536, false);
    for (const auto& l : *labels) {
      if (l) used_code[*l] = true;
    }
    struct Prediction {
      const FieldMarker* marker;
      Eigen::Vector2d pixel;
    };
    std::vector<Prediction> predictions;
    for (const FieldMarker& f : field.markers) {
      if (!f.position) continue;
      const auto p = model->Project(*f.position);
      if (!p || p->x() < -50 || p->y() < -50 || p->x() > image_size_.width + 50 ||
          p->y() > image_size_.height + 50) {
        continue;
      }
      predictions.push_back({&f, *p});
    }
    bool added = false;
    for (size_t i = 0; i < found_.size(); ++i) {
      if ((*labels)[i] || !(*why)[i].empty()) continue;
      // Nearest and second-nearest prediction.
      int best = -1;
      double d1 = std::numeric_limits<double>::infinity(), d2 = d1;
      for (size_t k = 0; k < predictions.size(); ++k) {
        const double d = (predictions[k].pixel - found_[i].pixel).norm();
        if (d < d1) {
          d2 = d1, d1 = d, best = static_cast<int>(k);
        } else if (d < d2) {
          d2 = d;
        }
      }
      if (best < 0) continue;
      const Prediction& pred = predictions[static_cast<size_t>(best)];
      // The local pitch: distance from this prediction to its nearest other.
      double pitch = std::numeric_limits<double>::infinity();
      for (const Prediction& q : predictions) {
        if (q.marker == pred.marker) continue;
        pitch = std::min(pitch, (q.pixel - pred.pixel).norm());
      }
      // Within the tolerance of the local pitch, and no farther than the
      // check would let a label stand: a prediction off by more is the fit
      // extrapolating (off the plane of its points, beyond them), not a
      // match.
      if (!std::isfinite(pitch) || d1 > std::min(options_.match_tolerance * pitch, limit)) continue;
      if (d2 < 0.5 * pitch) continue;
      // Only where the labelled points fix the camera to well within the
      // tolerance.
      if (model->physical() &&
          4.0 * model->PredictionSigma(*pred.marker->position) > options_.match_tolerance * pitch) {
        continue;
      }
      if (used_code[pred.marker->code] || !KindMatches(found_[i], *pred.marker)) continue;
      if (std::find(refused.begin(), refused.end(), std::make_pair(i, pred.marker->code)) !=
          refused.end()) {
        continue;
      }
      // Mutual: no other unlabelled detection is nearer this prediction.
      int nearest;
      double nd, nd2;
      Nearest(pred.pixel, &nearest, &nd, &nd2);
      if (nearest != static_cast<int>(i)) continue;
      (*labels)[i] = pred.marker->code;
      used_code[pred.marker->code] = true;
      added = true;
    }
    if (!added) return model;
  }
  return std::nullopt;
}

// Plane by plane, from the labels the resection kept: each field marker of a
// plane that holds labelled markers, within a pitch and a half of one of
// them on the field, is predicted by a homography fitted to the labelled
// markers of that plane about it (the field's surveyed points, not lattice
// steps, so a plane off the lattice, gaps and any roll are the same case;
// a labelled coded marker adds four points of its own printed frame, so
// one coded marker alone starts its plane). A field marker across a fold
// from labelled markers is predicted by the camera that the homography of
// their plane gives (fitted to up to 40 of them, the lens's radial term
// taken out first; focal length from the homography's two orthogonality
// constraints, principal point at the image centre; only when the two
// agree, which an oblique plane makes them do, and when the focal length's
// range does not move the prediction). The detection nearest the
// prediction takes the marker's code when it lies within a fifth of the
// local projected pitch, nothing else does within half of it, and it is of
// the field marker's kind. Local fits (a few pitches about the marker) keep
// the lens's distortion out of the prediction; the fit's own residuals
// must stay small. A detection of the other kind at a prediction stops the
// plane: the labels there do not fit the field. Rounds repeat while they
// add labels; true when any was added.
bool Labeller::Propagate(std::vector<std::optional<uint16_t>>* labels,
                         const std::vector<std::string>& why) const {
  const Field& field = grid_.field();
  const auto pitch_mm = grid_.Pitch();
  if (!pitch_mm) return false;
  const double pitch = *pitch_mm;
  const double lattice_unit =
      field.coded_radius_mm && *field.coded_radius_mm > 0.0 ? 0.5 * *field.coded_radius_mm : 0.0;
  auto on_plane = [&](const FieldMarker& a, const FieldMarker& b) {
    return a.normal && b.normal && a.normal->dot(*b.normal) > std::cos(10.0 * M_PI / 180.0) &&
           std::abs((*b.position - *a.position).dot(*a.normal)) < 0.1 * pitch;
  };
  const Eigen::Vector2d centre(0.5 * (image_size_.width - 1), 0.5 * (image_size_.height - 1));
  std::vector<bool> stopped(field.markers.size(), false);  // per field marker: plane stopped
  bool any = false;
  struct Support {
    const FieldMarker* marker;
    size_t det;
  };
  // A local homography of the plane of `about` (plane coordinates: origin
  // at `about`, axes e1, e2) from the supporting markers of that plane
  // within `radius`; nullopt when they do not fix one or it does not hold
  // them.
  struct Local {
    Eigen::Matrix3d h;
    Eigen::Vector3d origin, e1, e2;
    double residual_px;  // the largest of the fit's own points
    Eigen::Vector2d Plane(const Eigen::Vector3d& x) const {
      const Eigen::Vector3d d = x - origin;
      return Eigen::Vector2d(d.dot(e1), d.dot(e2));
    }
  };
  // Field markers within 3.2 pitches of each (any plane), nearest first;
  // computed when first asked for.
  const size_t nf = field.markers.size();
  std::vector<std::vector<std::pair<double, size_t>>> around(nf);
  std::vector<bool> around_done(nf, false);
  // Buckets of that size, for the look-up.
  const double cell = 3.2 * pitch;
  auto cell_of = [cell](const Eigen::Vector3d& x) {
    return std::array<int64_t, 3>{static_cast<int64_t>(std::floor(x.x() / cell)),
                                  static_cast<int64_t>(std::floor(x.y() / cell)),
                                  static_cast<int64_t>(std::floor(x.z() / cell))};
  };
  std::map<std::array<int64_t, 3>, std::vector<size_t>> buckets;
  for (size_t gi = 0; gi < nf; ++gi) {
    const FieldMarker& g = field.markers[gi];
    if (g.position && g.normal) buckets[cell_of(*g.position)].push_back(gi);
  }
  auto near_of = [&](size_t fi) -> const std::vector<std::pair<double, size_t>>& {
    if (!around_done[fi]) {
      around_done[fi] = true;
      const Eigen::Vector3d& x = *field.markers[fi].position;
      const auto c = cell_of(x);
      for (int64_t dx = -1; dx <= 1; ++dx) {
        for (int64_t dy = -1; dy <= 1; ++dy) {
          for (int64_t dz = -1; dz <= 1; ++dz) {
            const auto it = buckets.find({c[0] + dx, c[1] + dy, c[2] + dz});
            if (it == buckets.end()) continue;
            for (const size_t gi : it->second) {
              if (gi == fi) continue;
              const double d = (*field.markers[gi].position - x).norm();
              if (d <= 3.2 * pitch) around[fi].emplace_back(d, gi);
            }
          }
        }
      }
      std::sort(around[fi].begin(), around[fi].end());
    }
    return around[fi];
  };
  std::vector<int> det_of(nf, -1);  // the labelled detection of each field marker
  // The lens's radial term (resection.h's form), for the wide fits that
  // the focal length across a fold comes from.
  const double inv_d2 = 1.0 / std::max(1.0, centre.squaredNorm());
  double radial = 0.0;
  auto undistort = [&](const Eigen::Vector2d& m) {
    return Eigen::Vector2d(centre +
                           (m - centre) * (1.0 + radial * (m - centre).squaredNorm() * inv_d2));
  };
  auto distort = [&](const Eigen::Vector2d& u) {
    Eigen::Vector2d m = u;
    for (int it = 0; it < 20; ++it) {
      m = centre + (u - centre) / (1.0 + radial * (m - centre).squaredNorm() * inv_d2);
    }
    return m;
  };
  auto fit_local = [&](size_t about_index, bool wide) -> std::optional<Local> {
    const FieldMarker& about = field.markers[about_index];
    std::vector<std::pair<double, Support>> near;
    if (det_of[about_index] >= 0) {
      near.emplace_back(0.0, Support{&about, static_cast<size_t>(det_of[about_index])});
    }
    if (wide) {
      for (size_t gi = 0; gi < nf; ++gi) {
        if (gi == about_index || det_of[gi] < 0 || !on_plane(about, field.markers[gi])) continue;
        near.emplace_back((*field.markers[gi].position - *about.position).norm(),
                          Support{&field.markers[gi], static_cast<size_t>(det_of[gi])});
      }
      std::sort(near.begin(), near.end(),
                [](const auto& l, const auto& r) { return l.first < r.first; });
      if (near.size() > 40) near.resize(40);
    } else {
      for (const auto& [d, gi] : near_of(about_index)) {
        if (det_of[gi] < 0 || !on_plane(about, field.markers[gi])) continue;
        near.emplace_back(d, Support{&field.markers[gi], static_cast<size_t>(det_of[gi])});
        if (near.size() >= 16) break;
      }
    }
    Local local;
    local.origin = *about.position;
    const Eigen::Vector3d n = *about.normal;
    Eigen::Vector3d e1 = about.u_axis ? *about.u_axis : n.unitOrthogonal();
    local.e1 = (e1 - e1.dot(n) * n).normalized();
    local.e2 = n.cross(local.e1);  // e1, e2, n right-handed
    std::vector<Eigen::Vector2d> from, to;
    bool coded = false;
    Eigen::Matrix2d spread = Eigen::Matrix2d::Zero();
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& [d, s] : near) {
      const Eigen::Vector2d q = local.Plane(*s.marker->position);
      from.push_back(q);
      to.push_back(wide ? undistort(found_[s.det].pixel) : found_[s.det].pixel);
      spread += q * q.transpose();
      mean += q;
      const FieldMarker& m = *s.marker;
      if (found_[s.det].kind == MarkerKind::kCoded && m.u_axis && lattice_unit > 0.0) {
        const Eigen::Vector3d u = *m.u_axis, v = u.cross(*m.normal);
        static const int kPts[4][2] = {{2, 0}, {-2, 0}, {0, 2}, {0, -2}};
        for (const auto& k : kPts) {
          from.push_back(local.Plane(*m.position + lattice_unit * (k[0] * u + k[1] * v)));
          const Eigen::Vector2d q2 =
              Apply(found_[s.det].image_from_marker, Eigen::Vector2d(k[0], k[1]));
          to.push_back(wide ? undistort(q2) : q2);
        }
        coded = true;
      }
    }
    const auto real = static_cast<double>(near.size());
    if (!coded) {
      if (near.size() < 5) return std::nullopt;
      mean /= real;
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(spread / real - mean * mean.transpose());
      if (!(eig.eigenvalues()(0) > 0.01 * pitch * pitch)) return std::nullopt;  // one line
    }
    const auto h = FitHomography(from, to);
    if (!h) return std::nullopt;
    local.h = *h;
    local.residual_px = 0.0;
    for (size_t k = 0; k < from.size(); ++k) {
      local.residual_px = std::max(local.residual_px, (Apply(*h, from[k]) - to[k]).norm());
    }
    return local;
  };
  std::vector<size_t> fresh;  // supporting markers new in the last round
  for (size_t i = 0; i < found_.size(); ++i) {
    if (!(*labels)[i] || !why[i].empty()) continue;
    const FieldMarker* f = field.FindByCode(*(*labels)[i]);
    if (f == nullptr || !f->position || !f->normal) continue;
    const auto fi = static_cast<size_t>(f - field.markers.data());
    det_of[fi] = static_cast<int>(i);
    fresh.push_back(fi);
  }
  std::vector<bool> used_code(65536, false);
  for (const auto& l : *labels) {
    if (l) used_code[*l] = true;
  }
  {
    std::vector<Eigen::Vector3d> world;
    std::vector<Eigen::Vector2d> image;
    for (const size_t fi : fresh) {
      world.push_back(*field.markers[fi].position);
      image.push_back(found_[static_cast<size_t>(det_of[fi])].pixel);
    }
    radial = Resection::EstimateRadial(world, image, image_size_);
  }
  for (int round = 0; round < 64 && !fresh.empty(); ++round) {
    // Only markers about the new support have new fits.
    std::vector<size_t> candidates;
    std::vector<bool> listed(nf, false);
    for (const size_t si : fresh) {
      for (const auto& [d, gi] : near_of(si)) {
        if (!listed[gi]) listed[gi] = true, candidates.push_back(gi);
      }
    }
    std::sort(candidates.begin(), candidates.end());
    struct Accept {
      size_t det;
      size_t marker;
    };
    std::vector<Accept> accepted;
    std::vector<int> taken(found_.size(), 0);
    for (const size_t fi : candidates) {
      const FieldMarker& f = field.markers[fi];
      if (used_code[f.code] || stopped[fi]) continue;
      // The nearest supporting marker, on its plane and off it.
      int same = -1, other = -1;
      double d_same = std::numeric_limits<double>::infinity(), d_other = d_same;
      for (const auto& [d, gi] : near_of(fi)) {
        if (det_of[gi] < 0) continue;
        if (on_plane(f, field.markers[gi])) {
          if (d < d_same) d_same = d, same = static_cast<int>(gi);
        } else if (d < d_other) {
          d_other = d, other = static_cast<int>(gi);
        }
      }
      // The prediction p and a map from f's plane coordinates to the image
      // about it (for the local pitch).
      std::optional<Eigen::Vector2d> p;
      std::function<std::optional<Eigen::Vector2d>(const Eigen::Vector3d&)> project;
      std::optional<Local> local;
      double fold_spread = 0.0;  // across a fold: how far the focal length moves p
      if (same >= 0 && d_same <= 1.5 * pitch) {
        local = fit_local(fi, false);
        if (!local) continue;
        const Local l = *local;
        project = [l](const Eigen::Vector3d& x) -> std::optional<Eigen::Vector2d> {
          const Eigen::Vector3d q = l.h * l.Plane(x).homogeneous();
          if (!(std::abs(q.z()) > 1e-12)) return std::nullopt;
          return q.hnormalized();
        };
      } else if (same < 0 && other >= 0 && d_other <= 1.5 * pitch) {
        local = fit_local(static_cast<size_t>(other), true);
        if (!local) continue;
        // The camera of that plane: K^-1 H ~ [r1 r2 t], K = diag(f, f, 1)
        // about the image centre.
        Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
        shift.topRightCorner<2, 1>() = -centre;
        const Eigen::Matrix3d g = shift * local->h;
        const Eigen::Vector3d h1 = g.col(0), h2 = g.col(1);
        // w = 1/f^2: a w + b = 0, from r1.r2 = 0 and |r1| = |r2|.
        const double a1 = h1.x() * h2.x() + h1.y() * h2.y(), b1 = h1.z() * h2.z();
        const double a2 = h1.head<2>().squaredNorm() - h2.head<2>().squaredNorm();
        const double b2 = h1.z() * h1.z() - h2.z() * h2.z();
        if (!(std::abs(a1) > 0.0 && std::abs(a2) > 0.0)) continue;
        const double w1 = -b1 / a1, w2 = -b2 / a2;
        if (!(w1 > 0.0 && w2 > 0.0)) continue;
        const double f1 = 1.0 / std::sqrt(w1), f2 = 1.0 / std::sqrt(w2);
        if (std::abs(f1 - f2) > 0.1 * std::min(f1, f2)) continue;  // not fixed by the plane
        const Local l = *local;
        const Eigen::Vector3d e3 = l.e1.cross(l.e2);
        auto camera = [&g, l, e3, centre](double focal) {
          Eigen::Matrix3d k_inv = Eigen::Matrix3d::Identity();
          k_inv(0, 0) = k_inv(1, 1) = 1.0 / focal;
          Eigen::Matrix3d m = k_inv * g;
          double scale = 2.0 / (m.col(0).norm() + m.col(1).norm());
          if (m(2, 2) * scale < 0.0) scale = -scale;  // the plane in front
          m *= scale;
          Eigen::Matrix3d r;
          r.col(0) = m.col(0);
          r.col(1) = m.col(1);
          r.col(2) = m.col(0).cross(m.col(1));
          const Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
          r = svd.matrixU() * svd.matrixV().transpose();
          const Eigen::Vector3d t = m.col(2);
          return [l, r, t, e3, focal,
                  centre](const Eigen::Vector3d& x) -> std::optional<Eigen::Vector2d> {
            const Eigen::Vector3d d = x - l.origin;
            const Eigen::Vector3d c = r * Eigen::Vector3d(d.dot(l.e1), d.dot(l.e2), d.dot(e3)) + t;
            if (!(c.z() > 0.0)) return std::nullopt;
            return Eigen::Vector2d(centre + focal * c.head<2>() / c.z());
          };
        };
        auto distorted = [&distort](auto undistorted_projection) {
          return [undistorted_projection,
                  &distort](const Eigen::Vector3d& x) -> std::optional<Eigen::Vector2d> {
            const auto u = undistorted_projection(x);
            if (!u) return std::nullopt;
            return distort(*u);
          };
        };
        project = distorted(camera(0.5 * (f1 + f2)));
        // The prediction must not hang on the focal length: over the range
        // the two estimates leave (and 5 % more each way) it moves by less
        // than a twentieth of the distance to the nearest other marker.
        const auto at = project(*f.position);
        if (!at) continue;
        double spread = 0.0;
        for (const double focal : {0.95 * std::min(f1, f2), 1.05 * std::max(f1, f2)}) {
          const auto q = distorted(camera(focal))(*f.position);
          spread =
              q ? std::max(spread, (*q - *at).norm()) : std::numeric_limits<double>::infinity();
        }
        fold_spread = spread;
      } else {
        continue;
      }
      p = project(*f.position);
      if (!p) continue;
      // The local projected pitch: to the images of f's neighbours on its
      // plane and of points a pitch away in eight directions.
      const Eigen::Vector3d n = *f.normal;
      const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
      double pitch_px = std::numeric_limits<double>::infinity();
      for (int k = 0; k < 8; ++k) {
        const double ang = k * M_PI / 8.0;
        const auto q = project(*f.position + pitch * (std::cos(ang) * e1 + std::sin(ang) * e2));
        if (q) pitch_px = std::min(pitch_px, (*q - *p).norm());
      }
      for (const auto& [d, gi] : near_of(fi)) {
        if (d > 1.6 * pitch) break;
        const FieldMarker& g = field.markers[gi];
        if (!on_plane(f, g)) continue;
        if (const auto q = project(*g.position)) pitch_px = std::min(pitch_px, (*q - *p).norm());
      }
      if (!std::isfinite(pitch_px) || pitch_px < 4.0) continue;
      if (fold_spread > 0.05 * pitch_px) continue;
      // The fit must hold its own points.
      if (local->residual_px > 0.05 * pitch_px + 0.5) continue;
      if (p->x() < 0 || p->y() < 0 || p->x() > image_size_.width - 1 ||
          p->y() > image_size_.height - 1) {
        continue;
      }
      int j;
      double d1, d2;
      Nearest(*p, &j, &d1, &d2);
      if (j < 0 || d1 > 0.2 * pitch_px || d2 < 0.5 * pitch_px) continue;
      const auto uj = static_cast<size_t>(j);
      if (found_[uj].kind != f.kind) {
        // The other kind where the field has this one: stop the plane.
        for (size_t gi = 0; gi < field.markers.size(); ++gi) {
          const FieldMarker& g = field.markers[gi];
          if (g.position && on_plane(f, g)) stopped[gi] = true;
        }
        continue;
      }
      if ((*labels)[uj] || !why[uj].empty() || !KindMatches(found_[uj], f)) continue;
      accepted.push_back({uj, fi});
      ++taken[uj];
    }
    fresh.clear();
    for (const Accept& acc : accepted) {
      if (taken[acc.det] != 1 || stopped[acc.marker]) continue;
      const uint16_t code = field.markers[acc.marker].code;
      (*labels)[acc.det] = code;
      used_code[code] = true;
      det_of[acc.marker] = static_cast<int>(acc.det);
      fresh.push_back(acc.marker);
      any = true;
    }
  }
  return any;
}

// The final labelling against the whole surveyed field: under the final
// resection, every detection that sits on a projected field marker must be
// of that marker's kind. A grid one pitch (or one misread code) off is as
// self-consistent as the right one, but it puts coded markers where the
// field has common ones, or common ones on coded positions, wherever the
// field's coded markers, gaps and plane edges do not repeat. When that
// happens nothing in the image decides the labels: all are withdrawn and
// the coded markers are rejected with the reason. Coded markers already
// rejected (a marker printed where the field has a common one clashes with
// every labelling) do not count. Returns whether the labels stand.
bool Labeller::CheckAgainstField(const Resection& model,
                                 std::vector<std::optional<uint16_t>>* labels,
                                 std::vector<std::string>* why) const {
  const auto centre = model.CameraCentre();
  struct Prediction {
    const FieldMarker* marker;
    Eigen::Vector2d pixel;
  };
  std::vector<Prediction> predictions;
  for (const FieldMarker& f : grid_.field().markers) {
    if (!f.position) continue;
    if (centre && f.normal && f.normal->dot(*centre - *f.position) <= 0.0) continue;  // its back
    const auto p = model.Project(*f.position);
    if (!p || p->x() < 0 || p->y() < 0 || p->x() > image_size_.width - 1 ||
        p->y() > image_size_.height - 1) {
      continue;
    }
    predictions.push_back({&f, *p});
  }
  int clashes = 0;
  for (size_t i = 0; i < found_.size(); ++i) {
    if (!(*why)[i].empty()) continue;
    const Prediction* best = nullptr;
    double d1 = std::numeric_limits<double>::infinity();
    for (const Prediction& q : predictions) {
      const double d = (q.pixel - found_[i].pixel).norm();
      if (d < d1) d1 = d, best = &q;
    }
    if (best == nullptr) continue;
    double pitch = std::numeric_limits<double>::infinity();
    for (const Prediction& q : predictions) {
      if (q.marker != best->marker) pitch = std::min(pitch, (q.pixel - best->pixel).norm());
    }
    if (!std::isfinite(pitch) || d1 > options_.match_tolerance * pitch) continue;
    // Only next to the labels, where the resection does not extrapolate.
    double to_label = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < found_.size(); ++j) {
      if ((*labels)[j]) to_label = std::min(to_label, (found_[j].pixel - found_[i].pixel).norm());
    }
    if (to_label > 1.6 * pitch) continue;
    clashes += found_[i].kind != best->marker->kind;
  }
  if (clashes == 0) return true;
  const std::string reason =
      "the field contradicts this image's labels: " + std::to_string(clashes) +
      " marker(s) sit where the field has one of the other kind";
  for (size_t i = 0; i < found_.size(); ++i) {
    (*labels)[i].reset();
    if (found_[i].kind == MarkerKind::kCoded && (*why)[i].empty()) (*why)[i] = reason;
  }
  return false;
}

ImageDetections Labeller::Run() {
  const size_t n = found_.size();
  std::vector<std::optional<uint16_t>> labels(n);
  std::vector<std::string> why(n);
  const std::vector<int> seeds = FindSeeds(&why);
  if (options_.label_mode == LabelMode::kTwoStep) {
    LabelTwoStep(seeds, &labels, &why);
  } else {
    LabelByGrids(seeds, &labels, &why);
  }
  return AssembleDetections(labels, why);
}

// The coded detections whose internal code the field has: the grids'
// seeds. The others are rejected (why).
std::vector<int> Labeller::FindSeeds(std::vector<std::string>* why_out) const {
  const Field& field = grid_.field();
  std::vector<std::string>& why = *why_out;
  std::vector<int> seeds;
  for (size_t i = 0; i < found_.size(); ++i) {
    if (found_[i].kind != MarkerKind::kCoded) continue;
    if (field.FindByInternal(found_[i].internal) == nullptr) {
      why[i] = "internal code " + std::to_string(found_[i].internal) + " is not in the field";
    } else {
      seeds.push_back(static_cast<int>(i));
    }
  }
  return seeds;
}

void Labeller::LabelTwoStep(const std::vector<int>& seeds,
                            std::vector<std::optional<uint16_t>>* labels_out,
                            std::vector<std::string>* why_out) const {
  const Field& field = grid_.field();
  std::vector<std::optional<uint16_t>>& labels = *labels_out;
  std::vector<std::string>& why = *why_out;
  const Grid g = TwoStep();
  for (size_t i = 0; i < found_.size(); ++i) labels[i] = g.labels[i];
  for (const int c : g.contradicted) {
    const auto uc = static_cast<size_t>(c);
    labels[uc].reset();
    why[uc] = "disagrees with the two-step coding from the coded marker at (" +
              std::to_string(static_cast<int>(found_[static_cast<size_t>(g.seed)].pixel.x())) +
              ", " +
              std::to_string(static_cast<int>(found_[static_cast<size_t>(g.seed)].pixel.y())) + ")";
  }
  // The other coded markers keep the code of their internal code.
  for (const int s : seeds) {
    const auto us = static_cast<size_t>(s);
    if (why[us].empty() && !labels[us])
      labels[us] = field.FindByInternal(found_[us].internal)->code;
  }
}

// A grid grown from every seed, the grids' consensus, then the resection,
// the propagation plane by plane and the field's check.
void Labeller::LabelByGrids(const std::vector<int>& seeds,
                            std::vector<std::optional<uint16_t>>* labels,
                            std::vector<std::string>* why) const {
  std::vector<Grid> grids;
  for (const int s : seeds) grids.push_back(GrowFrom(s));
  const GridVerdicts verdicts = CompareGrids(grids, found_.size());
  const std::vector<size_t> order = ConsensusOrder(grids, verdicts);
  std::vector<size_t> accepted, seed_only;
  AcceptGrids(grids, verdicts, order, why, &accepted, &seed_only);
  DropUnconfirmed(grids, verdicts, why, &accepted, &seed_only);
  MergeGridLabels(grids, accepted, seed_only, labels);
  ResectAndCheck(labels, why);
}

void Labeller::ResectAndCheck(std::vector<std::optional<uint16_t>>* labels_out,
                              std::vector<std::string>* why_out) const {
  std::vector<std::optional<uint16_t>>& labels = *labels_out;
  std::vector<std::string>& why = *why_out;
  const auto model = Resect(&labels, &why);
  // The labels the planes gave are checked like the others. When they do
  // not stand (one propagated label on the wrong marker, or a resection
  // through a fold that no single camera model fits, would withdraw the
  // whole image), the image keeps the labels it had before propagation,
  // checked on their own.
  const auto unpropagated_labels = labels;
  const auto unpropagated_why = why;
  bool checked = false;
  if (Propagate(&labels, why)) {
    if (const auto again = Resect(&labels, &why)) {
      checked = CheckAgainstField(*again, &labels, &why);
    }
    if (!checked) {
      labels = unpropagated_labels;
      why = unpropagated_why;
    }
  }
  if (!checked && model) CheckAgainstField(*model, &labels, &why);
}

// Assemble; every label must be a code of the field of the detection's kind.
ImageDetections Labeller::AssembleDetections(const std::vector<std::optional<uint16_t>>& labels,
                                             const std::vector<std::string>& why) const {
  const Field& field = grid_.field();
  ImageDetections out;
  out.width = image_size_.width;
  out.height = image_size_.height;
  std::vector<bool> code_taken(65536, false);
  for (size_t i = 0; i < found_.size(); ++i) {
    MarkerDetection d;
    d.kind = found_[i].kind;
    d.internal = found_[i].internal;
    d.pixel = found_[i].pixel;
    d.outline = found_[i].outline;
    if (!why[i].empty()) {
      d.why = why[i];
      out.rejected.push_back(std::move(d));
      continue;
    }
    const FieldMarker* f = labels[i] ? field.FindByCode(*labels[i]) : nullptr;
    if (f != nullptr && KindMatches(found_[i], *f) && !code_taken[f->code]) {
      code_taken[f->code] = true;
      d.code = f->code;
      out.markers.push_back(std::move(d));
    } else {
      out.unlabelled.push_back(std::move(d));
    }
  }
  return out;
}

}  // namespace

ImageDetections LabelMarkers(const std::vector<MeasuredMarker>& found, const Field& field,
                             const DecodeOptions& options, cv::Size image_size) {
  return Labeller(found, field, options, image_size).Run();
}

}  // namespace rigcal::decode
