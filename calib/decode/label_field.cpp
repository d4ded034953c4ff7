// SPDX-License-Identifier: Apache-2.0
// The labeller's checks against the surveyed field: the resection of the
// labelled markers and the guided matching it allows, the propagation of
// labels plane by plane, and the final check of the labels against every
// marker of the field the resection projects into the image.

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

namespace rigcal::decode::label_internal {

namespace {

// The resection check of every labelled point under `model`: its residual as
// a share of the tolerance that applies to it (above 1: the label fails).
struct FitCheck {
  std::vector<double> share;
  double limit = 0.0;  // px: six times the median residual, at least 3
  size_t worst = 0;    // the point of the largest share
  size_t failing = 0;  // points whose share is above 1
};

FitCheck CheckFit(const Resection& model, const std::vector<Eigen::Vector3d>& world,
                  const std::vector<Eigen::Vector2d>& image, bool physical) {
  const size_t n = world.size();
  std::vector<double> residual(n, std::numeric_limits<double>::infinity());
  for (size_t k = 0; k < n; ++k) {
    if (const auto p = model.Project(world[k])) {
      residual[k] = (*p - image[k]).norm();
    } else if (!physical) {
      residual[k] = 0.0;  // off a plane model's plane: for the physical camera to check
    }
  }
  std::vector<double> sorted = residual;
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(n / 2), sorted.end());
  FitCheck check;
  check.limit = std::max(3.0, 6.0 * sorted[n / 2]);
  check.share.resize(n, 0.0);
  double worst_share = 0.0;
  for (size_t k = 0; k < n; ++k) {
    double spacing = std::numeric_limits<double>::infinity();
    for (size_t l = 0; l < n; ++l) {
      if (l != k) spacing = std::min(spacing, (image[l] - image[k]).norm());
    }
    // The physical camera judges a point only where the other points
    // fix it: where they do not (a few points on a second plane that
    // alone give the focal length), its prediction is uncertain.
    // Its residuals grow towards the corners, where the lens departs
    // from its one radial term, so it judges by the spacing alone: a
    // wrong label is about a pitch off.
    double tolerance = std::min(check.limit, 0.4 * spacing);
    if (model.physical()) {
      tolerance = std::max(0.4 * spacing, 4.0 * model.PredictionSigma(world[k]));
    }
    check.share[k] = residual[k] / tolerance;
    check.failing += check.share[k] > 1.0;
    if (check.share[k] > worst_share) check.worst = k, worst_share = check.share[k];
  }
  return check;
}

// Of the points `use` indexes, the position in `use` of the one that lies
// farther from their median point than five times their median distance
// from it (the farthest such), if any.
std::optional<size_t> FarFromTheOthers(const std::vector<Eigen::Vector3d>& world,
                                       const std::vector<size_t>& use) {
  if (use.size() < 3) return std::nullopt;
  const PointSpread spread = SpreadAroundMedian(world, &use);
  const std::vector<double>& distance = spread.distance;
  const double typical = spread.typical;
  const size_t farthest =
      static_cast<size_t>(std::max_element(distance.begin(), distance.end()) - distance.begin());
  if (!(typical > 0.0) || distance[farthest] <= 5.0 * typical) return std::nullopt;
  return farthest;
}

}  // namespace

// Resection of the image against the labelled markers' surveyed points, then
// guided matching of the rest: each unlabelled detection that is the mutual
// nearest of a projected field marker of its kind, within the match
// tolerance of the local projected pitch, takes that code. Rounds repeat
// while they add labels. Labelled markers the resection cannot place within
// a few pixels lose their label (coded ones are rejected); when half of the
// labels or more would go, none stand (nullopt).
std::optional<Resection> Labeller::Resect(std::vector<std::optional<uint16_t>>* labels,
                                          std::vector<std::string>* why,
                                          const std::vector<int>* group) const {
  const Field& field = grid_.field();
  if (group != nullptr) DropInconsistentGroups(labels, why, *group);
  constexpr int kRounds = 6;
  // Labels the check took away are not given again by the matching.
  std::vector<std::pair<size_t, uint16_t>> refused;
  std::optional<double> previous_radial;  // the round before's estimate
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
    // The labels this round's check starts from, and how many it took away.
    size_t given = 0;
    size_t taken_away = 0;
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
        radial = Resection::EstimateRadial(world, image, image_size_, previous_radial);
        radial_estimated = true;
        previous_radial = radial;
      }
      if (given == 0) given = dets.size();
      model = Resection::Fit(world, image, image_size_, radial, physical);
      if (!model) return std::nullopt;
      const FitCheck check = CheckFit(*model, world, image, physical);
      limit = check.limit;
      size_t worst = check.worst;
      const double worst_share = check.share[worst];
      // One wrong survey coordinate (a typo of metres) pulls the DLT's 11
      // parameters towards itself, most where it lies far from the others:
      // its own residual can then be small while good points fail. Where
      // more than one point fails, the label to take away is the one whose
      // absence lets the most of the others pass.
      if (worst_share > 1.0 && !physical && check.failing > 1 && dets.size() > 6) {
        size_t best_passing = 0;
        for (size_t k = 0; k < dets.size(); ++k) {
          std::vector<Eigen::Vector3d> world_k = world;
          std::vector<Eigen::Vector2d> image_k = image;
          world_k.erase(world_k.begin() + static_cast<std::ptrdiff_t>(k));
          image_k.erase(image_k.begin() + static_cast<std::ptrdiff_t>(k));
          const auto without = Resection::Fit(world_k, image_k, image_size_, radial, false);
          if (!without) continue;
          const size_t passing =
              image_k.size() - CheckFit(*without, world_k, image_k, false).failing;
          if (passing > best_passing || (passing == best_passing && k == check.worst)) {
            best_passing = passing;
            worst = k;
          }
        }
      }
      if (worst_share <= 1.0) {
        if (physical) break;
        physical = true;
        continue;
      }
      const size_t i = dets[worst];
      // A check may take away a minority of wrong labels; when it has to
      // take away half of them or more, the labels it would keep are no
      // more evidence than those it refused (a fit through a wrong majority
      // keeps the wrong ones): nothing decides the image's labels, and all
      // are withdrawn.
      if (2 * (taken_away + 1) >= given) {
        const std::string reason = "the resection refuses " + std::to_string(taken_away + 1) +
                                   " of the image's " + std::to_string(given) +
                                   " labels: they do not decide the labelling";
        for (size_t j = 0; j < found_.size(); ++j) {
          if (ByCodeAlone((*labels)[j])) continue;
          (*labels)[j].reset();
          if (found_[j].kind == MarkerKind::kCoded && (*why)[j].empty()) (*why)[j] = reason;
        }
        return std::nullopt;
      }
      ++taken_away;
      refused.emplace_back(i, *(*labels)[i]);
      (*labels)[i].reset();
      if (found_[i].kind == MarkerKind::kCoded) {
        (*why)[i] = std::string(kOffItsFieldPoint) + std::to_string(dets.size() - 1) +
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
      // check would let a label stand, more the prediction's own
      // uncertainty (three standard deviations of the physical camera's
      // image of the marker): a prediction off by more is the fit
      // extrapolating beyond what its points fix, not a match. Where the
      // points fix the camera to an eighth of the pitch (a marker a pitch
      // away is then eight deviations off), a prediction across a fold
      // from one plane's labels is good enough, and the next round's check
      // then rests on both planes.
      const double sigma = model->PredictionSigma(*pred.marker->position);
      if (!std::isfinite(pitch) ||
          d1 > std::min(options_.match_tolerance * pitch, limit + 3.0 * sigma)) {
        continue;
      }
      if (d2 < 0.5 * pitch) continue;
      if (model->physical() && 2.0 * sigma > options_.match_tolerance * pitch) continue;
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

// The field markers `model` puts inside the image, without those whose back
// it sees (where it fixes its centre).
std::vector<ProjectedMarker> Labeller::ProjectField(const Resection& model) const {
  const auto centre = model.CameraCentre();
  std::vector<ProjectedMarker> projected;
  for (const FieldMarker& f : grid_.field().markers) {
    if (!f.position) continue;
    if (centre && f.normal && f.normal->dot(*centre - *f.position) <= 0.0) continue;  // its back
    const auto p = model.Project(*f.position);
    if (!p || p->x() < 0 || p->y() < 0 || p->x() > image_size_.width - 1 ||
        p->y() > image_size_.height - 1) {
      continue;
    }
    projected.push_back({&f, *p});
  }
  return projected;
}

// The projected marker nearest `p`, its distance `d` and the local
// projected pitch (from it to the nearest other); nullptr when none.
const ProjectedMarker* NearestProjected(const std::vector<ProjectedMarker>& projected,
                                        const Eigen::Vector2d& p, double* d, double* pitch) {
  const ProjectedMarker* best = nullptr;
  *d = *pitch = std::numeric_limits<double>::infinity();
  for (const ProjectedMarker& q : projected) {
    const double dq = (q.pixel - p).norm();
    if (dq < *d) *d = dq, best = &q;
  }
  if (best == nullptr) return nullptr;
  for (const ProjectedMarker& q : projected) {
    if (q.marker != best->marker) *pitch = std::min(*pitch, (q.pixel - best->pixel).norm());
  }
  return best;
}

// The labels come in groups, one per grid that gave them (grids that agree
// are one group), and a wrong group is wrong as a whole: a misprinted,
// swapped or misread coded marker grows a self-consistent grid at another
// place of the field. A least-squares fit through every label bends
// towards such a group, and the worst-first check that follows then takes
// away right labels with the wrong ones. So each group large enough to fix
// a camera on its own (six labels) is a hypothesis, and so is the fit
// through all of them: the camera it gives (its own radial term, the
// physical camera where its points fix one) is scored by the field's
// irregularities it explains (see `explains`), and judges every label: right
// within a third of its distance to the nearest other label (a wrong label
// is about a pitch off), not judged off its plane or where it predicts with
// a standard deviation beyond a quarter of that. The best-scoring camera
// withdraws the groups it places wrongly at more than half of the labels it
// judges, and those it does not place at all (they rest on their own seed's
// code, which nothing else confirms). When another camera that judges the
// groups otherwise scores within one coded marker of the best, the groups
// it finds wrong go too: nothing in the image decides them. A withdrawn
// group's coded markers are rejected with the reason. Single wrong labels
// inside a right group are left to the worst-first check.
void Labeller::DropInconsistentGroups(std::vector<std::optional<uint16_t>>* labels,
                                      std::vector<std::string>* why,
                                      const std::vector<int>& group) const {
  const Field& field = grid_.field();
  std::vector<Eigen::Vector3d> world;
  std::vector<Eigen::Vector2d> image;
  std::vector<size_t> dets;
  std::map<int, std::vector<size_t>> members;  // group -> indices into dets
  for (size_t i = 0; i < found_.size(); ++i) {
    if (!(*labels)[i] || group[i] < 0) continue;
    const FieldMarker* f = field.FindByCode(*(*labels)[i]);
    if (f == nullptr || !f->position) continue;
    members[group[i]].push_back(dets.size());
    world.push_back(*f->position);
    image.push_back(found_[i].pixel);
    dets.push_back(i);
  }
  if (members.size() < 2 || dets.size() < 8) return;
  constexpr size_t kMinHypothesis = 6;
  std::vector<double> tolerance(dets.size(), std::numeric_limits<double>::infinity());
  for (size_t k = 0; k < dets.size(); ++k) {
    for (size_t l = 0; l < dets.size(); ++l) {
      if (l != k) tolerance[k] = std::min(tolerance[k], (image[l] - image[k]).norm());
    }
    tolerance[k] = std::max(3.0, tolerance[k] / 3.0);
  }
  // Per label: +1 placed right, -1 placed wrong, 0 not fixed.
  auto judge = [&](const Resection& model) {
    std::vector<int> verdict(dets.size(), 0);
    for (size_t k = 0; k < dets.size(); ++k) {
      const auto p = model.Project(world[k]);
      if (!p) continue;
      if (model.physical() && 4.0 * model.PredictionSigma(world[k]) > tolerance[k]) continue;
      verdict[k] = (*p - image[k]).norm() <= tolerance[k] ? 1 : -1;
    }
    return verdict;
  };
  auto fit = [&](const std::vector<size_t>& use) -> std::optional<Resection> {
    std::vector<Eigen::Vector3d> w;
    std::vector<Eigen::Vector2d> m;
    for (const size_t k : use) w.push_back(world[k]), m.push_back(image[k]);
    return Resection::Fit(w, m, image_size_, Resection::EstimateRadial(w, m, image_size_), true);
  };
  // How well a camera explains the detections against the whole field.
  // Every lattice explains common markers at common positions, shifted or
  // not, so they are no evidence; the field's irregularities are: a coded
  // detection at the image of a field marker with its internal code counts
  // one, a detection at a marker of the other kind or a coded one of
  // another code minus one. Only where the camera fixes the image to a
  // third of the local pitch.
  auto explains = [&](const Resection& model) {
    const std::vector<ProjectedMarker> predicted = ProjectField(model);
    int score = 0;
    for (size_t i = 0; i < found_.size(); ++i) {
      double d1 = 0.0, pitch = 0.0;
      const ProjectedMarker* best = NearestProjected(predicted, found_[i].pixel, &d1, &pitch);
      if (best == nullptr) continue;
      if (!std::isfinite(pitch) || d1 > pitch / 3.0) continue;
      if (model.physical() && 4.0 * model.PredictionSigma(*best->marker->position) > pitch / 3.0)
        continue;
      if (!KindMatches(found_[i], *best->marker)) {
        score -= 1;
      } else if (found_[i].kind == MarkerKind::kCoded) {
        score += 1;
      }
    }
    return score;
  };
  // Per hypothesis: its score, how many labels it places right, and the
  // groups it finds wrong.
  struct Verdict {
    int score = 0, placed = 0;
    std::vector<int> wrong_groups, unjudged_groups;
  };
  std::vector<Verdict> verdicts;
  auto consider = [&](const std::vector<size_t>& use) {
    const auto model = fit(use);
    if (!model) return;
    Verdict v;
    v.score = explains(*model);
    const std::vector<int> per_label = judge(*model);
    v.placed = static_cast<int>(std::count(per_label.begin(), per_label.end(), 1));
    for (const auto& [g, members_of_g] : members) {
      int judged = 0, wrong = 0;
      for (const size_t k : members_of_g) {
        judged += per_label[k] != 0;
        wrong += per_label[k] < 0;
      }
      if (judged > 0 && 2 * wrong > judged) v.wrong_groups.push_back(g);
      if (judged == 0) v.unjudged_groups.push_back(g);
    }
    verdicts.push_back(std::move(v));
  };
  // A label whose surveyed point lies far from all the others (a typo of
  // metres in the field file) pulls every fit that holds it; each
  // hypothesis is also tried without such points.
  auto consider_with_and_without_far = [&](std::vector<size_t> use) {
    consider(use);
    bool dropped = false;
    for (int far = 0; far < 2 && use.size() > kMinHypothesis; ++far) {
      const std::optional<size_t> k = FarFromTheOthers(world, use);
      if (!k) break;
      use.erase(use.begin() + static_cast<std::ptrdiff_t>(*k));
      dropped = true;
    }
    if (dropped) consider(use);
  };
  std::vector<size_t> all(dets.size());
  for (size_t k = 0; k < dets.size(); ++k) all[k] = k;
  consider_with_and_without_far(all);
  for (const auto& [g, use] : members) {
    if (use.size() >= kMinHypothesis && use.size() < dets.size())
      consider_with_and_without_far(use);
  }
  if (verdicts.empty()) return;
  // The best explanation decides when no other that judges the groups
  // otherwise comes within one coded marker of it; else the groups they
  // dispute are withdrawn, for nothing in the image decides them.
  std::stable_sort(verdicts.begin(), verdicts.end(), [](const Verdict& l, const Verdict& r) {
    return l.score != r.score ? l.score > r.score : l.placed > r.placed;
  });
  // A group that the best camera does not place at all rests on its own
  // seed's code alone, which the others cannot confirm: withdrawn too.
  std::vector<int> withdrawn = verdicts[0].wrong_groups;
  withdrawn.insert(withdrawn.end(), verdicts[0].unjudged_groups.begin(),
                   verdicts[0].unjudged_groups.end());
  for (size_t h = 1; h < verdicts.size(); ++h) {
    if (verdicts[h].wrong_groups == verdicts[0].wrong_groups) continue;
    if (verdicts[0].score - verdicts[h].score >= 2) continue;
    withdrawn.insert(withdrawn.end(), verdicts[h].wrong_groups.begin(),
                     verdicts[h].wrong_groups.end());
  }
  for (const auto& [g, use] : members) {
    if (std::find(withdrawn.begin(), withdrawn.end(), g) == withdrawn.end()) continue;
    const std::string reason = "its grid (" + std::to_string(use.size()) +
                               " labels) is where the resection of " +
                               std::to_string(verdicts[0].placed) +
                               " other labelled markers does not put it, or the field does not "
                               "decide between them";
    for (const size_t k : use) {
      const size_t i = dets[k];
      (*labels)[i].reset();
      if (found_[i].kind == MarkerKind::kCoded && (*why)[i].empty()) (*why)[i] = reason;
    }
  }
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
  const std::vector<ProjectedMarker> predictions = ProjectField(model);
  int clashes = 0;
  for (size_t i = 0; i < found_.size(); ++i) {
    if (!(*why)[i].empty()) continue;
    double d1 = 0.0, pitch = 0.0;
    const ProjectedMarker* best = NearestProjected(predictions, found_[i].pixel, &d1, &pitch);
    if (best == nullptr) continue;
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
    if (ByCodeAlone((*labels)[i])) continue;
    (*labels)[i].reset();
    if (found_[i].kind == MarkerKind::kCoded && (*why)[i].empty()) (*why)[i] = reason;
  }
  return false;
}

}  // namespace rigcal::decode::label_internal
