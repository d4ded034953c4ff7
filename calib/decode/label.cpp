// SPDX-License-Identifier: Apache-2.0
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

#include "calib/decode/label_internal.h"

namespace rigcal::decode {
namespace label_internal {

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
  // A grid that another coded marker's grid confirms goes before one that
  // none does: a misprinted, swapped or misread code grows a grid that
  // clashes with nothing, only because nothing else reached its place.
  std::vector<bool> confirmed(m, false);
  for (size_t a = 0; a < m; ++a) {
    confirmed[a] = std::any_of(agree[a].begin(), agree[a].end(), [](int x) { return x != 0; });
  }
  std::sort(order.begin(), order.end(), [&](size_t l, size_t r) {
    if (confirmed[l] != confirmed[r]) return static_cast<bool>(confirmed[l]);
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
    // A grid that contradicts the field at most of its markers grew wrong
    // (a long step under strong perspective) or from a wrong code; which of
    // the two, its seed's label alone, checked by the resection, tells.
    if (errors > 0 && errors * 2 > static_cast<int>(grids[a].size())) {
      seed_only->push_back(a);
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
// label is yet; and each label's group: the grid that gave it, grids that
// agree with each other being one group (a seed-only seed is one of its own).
void MergeGridLabels(const std::vector<Grid>& grids, const GridVerdicts& v,
                     const std::vector<size_t>& accepted, const std::vector<size_t>& seed_only,
                     std::vector<std::optional<uint16_t>>* labels_out,
                     std::vector<int>* group_out) {
  std::vector<std::optional<uint16_t>>& labels = *labels_out;
  std::vector<int>& group = *group_out;
  group.assign(labels.size(), -1);
  std::vector<size_t> root(grids.size());
  for (size_t a = 0; a < grids.size(); ++a) root[a] = a;
  auto find = [&root](size_t a) {
    while (root[a] != a) a = root[a];
    return a;
  };
  for (size_t a = 0; a < grids.size(); ++a) {
    for (size_t b = a + 1; b < grids.size(); ++b) {
      if (v.agree[a][b]) root[find(b)] = find(a);
    }
  }
  for (const size_t a : accepted) {
    for (size_t i = 0; i < labels.size(); ++i) {
      if (grids[a].labels[i] && !labels[i]) {
        labels[i] = grids[a].labels[i];
        group[i] = static_cast<int>(find(a));
      }
    }
  }
  for (const size_t a : seed_only) {
    const auto seed = static_cast<size_t>(grids[a].seed);
    if (!labels[seed]) {
      labels[seed] = grids[a].labels[seed];
      group[seed] = static_cast<int>(grids.size() + a);  // a group of its own
    }
  }
}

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
  if (!seed_marker->position) return g;  // on no lattice: its code alone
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
        if (step > 1 && !StepAgreesWithLattice(g, col, row, dir, step, ui, m.pixel)) break;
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

// A step over unseen positions rests on the frame's scale, and a common
// marker's frame is good to only a few tens of per cent in scale: three
// predicted steps can land on the marker two steps away. Where the grid
// already holds the neighbour one step behind, the image spacing measured
// from it says how many steps the match really is; the step stands when the
// two agree within a quarter (the confusions are k against k - 1 steps, a
// third or more apart for k <= 3; perspective changes the spacing by less
// over so few steps). Without that neighbour the frame's word stands.
bool Labeller::StepAgreesWithLattice(const Grid& g, int col, int row, const int dir[2], int step,
                                     size_t from, const Eigen::Vector2d& to) const {
  const FieldMarker* behind = grid_.At(col - dir[0], row - dir[1]);
  if (behind == nullptr) return true;
  for (size_t k = 0; k < found_.size(); ++k) {
    if (!g.labels[k] || *g.labels[k] != behind->code) continue;
    const double spacing = (found_[from].pixel - found_[k].pixel).norm();
    const double ratio = (to - found_[from].pixel).norm() / (step * spacing);
    return ratio > 0.8 && ratio < 1.25;
  }
  return true;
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
    if (m.kind != MarkerKind::kCoded || (i < prerejected_.size() && !prerejected_[i].empty()))
      continue;
    const FieldMarker* f = grid_.field().FindByInternal(m.internal);
    if (f == nullptr || !f->position) continue;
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

ImageDetections Labeller::Run() {
  PerDetection per = Label();
  RejectCodesTheirNeighboursContradict(&per);
  return AssembleDetections(found_, grid_.field(), per, image_size_);
}

PerDetection Labeller::Label() const {
  const size_t n = found_.size();
  std::vector<std::optional<uint16_t>> labels(n);
  std::vector<std::string> why = prerejected_;
  why.resize(n);
  std::vector<bool> confirmed(n, false);
  const std::vector<int> seeds = FindSeeds(&why);
  if (options_.label_mode == LabelMode::kTwoStep) {
    LabelTwoStep(seeds, &labels, &why);
  } else {
    LabelByGrids(seeds, &labels, &why, &confirmed);
  }
  return {std::move(labels), std::move(why), std::move(confirmed)};
}

// The coded detections whose internal code the field has: the grids'
// seeds. The others are rejected (why).
std::vector<int> Labeller::FindSeeds(std::vector<std::string>* why_out) const {
  const Field& field = grid_.field();
  std::vector<std::string>& why = *why_out;
  std::vector<int> seeds;
  for (size_t i = 0; i < found_.size(); ++i) {
    if (found_[i].kind != MarkerKind::kCoded || !why[i].empty()) continue;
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
                            std::vector<std::string>* why, std::vector<bool>* confirmed) const {
  std::vector<Grid> grids;
  for (const int s : seeds) grids.push_back(GrowFrom(s));
  const GridVerdicts verdicts = CompareGrids(grids, found_.size());
  const std::vector<size_t> order = ConsensusOrder(grids, verdicts);
  std::vector<size_t> accepted, seed_only;
  AcceptGrids(grids, verdicts, order, why, &accepted, &seed_only);
  DropUnconfirmed(grids, verdicts, why, &accepted, &seed_only);
  for (size_t a = 0; a < grids.size(); ++a) {
    for (size_t b = 0; b < grids.size(); ++b) {
      if (b != a && verdicts.agree[a][b] && (*why)[static_cast<size_t>(grids[b].seed)].empty()) {
        (*confirmed)[static_cast<size_t>(grids[a].seed)] = true;
      }
    }
  }
  std::vector<int> group;
  MergeGridLabels(grids, verdicts, accepted, seed_only, labels, &group);
  ResectAndCheck(labels, why, group);
}

void Labeller::ResectAndCheck(std::vector<std::optional<uint16_t>>* labels_out,
                              std::vector<std::string>* why_out,
                              const std::vector<int>& group) const {
  std::vector<std::optional<uint16_t>>& labels = *labels_out;
  std::vector<std::string>& why = *why_out;
  const auto model = Resect(&labels, &why, &group);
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

ImageDetections AssembleDetections(const std::vector<MeasuredMarker>& found, const Field& field,
                                   const PerDetection& per, cv::Size image_size) {
  const auto& labels = per.labels;
  const auto& why = per.why;
  ImageDetections out;
  out.width = image_size.width;
  out.height = image_size.height;
  std::vector<bool> code_taken(65536, false);
  for (size_t i = 0; i < found.size(); ++i) {
    MarkerDetection d;
    d.kind = found[i].kind;
    d.internal = found[i].internal;
    d.pixel = found[i].pixel;
    d.outline = found[i].outline;
    if (!why[i].empty()) {
      d.why = why[i];
      out.rejected.push_back(std::move(d));
      continue;
    }
    const FieldMarker* f = labels[i] ? field.FindByCode(*labels[i]) : nullptr;
    if (f != nullptr && KindMatches(found[i], *f) && !code_taken[f->code]) {
      code_taken[f->code] = true;
      d.code = f->code;
      out.markers.push_back(std::move(d));
    } else {
      out.unlabelled.push_back(std::move(d));
    }
  }
  return out;
}

}  // namespace label_internal

ImageDetections LabelMarkers(const std::vector<MeasuredMarker>& found, const Field& field,
                             const DecodeOptions& options, cv::Size image_size) {
  if (!field.surveyed()) return label_internal::LabelUnsurveyed(found, field, options, image_size);
  return label_internal::Labeller(found, field, options, image_size).Run();
}

}  // namespace rigcal::decode
