// SPDX-License-Identifier: Apache-2.0
#include "engine/live_status.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "calib/decode/detect.h"
#include "calib/decode/too_small.h"
#include "calib/observations/observations.h"

namespace rigcal::engine {
namespace {

// A labelled marker whose image point the adjustment will use.
bool InAdjustment(const Field& field, const MarkerDetection& m) {
  if (!m.code) return false;
  const FieldMarker* marker = field.FindByCode(*m.code);
  return marker != nullptr && IsControlPoint(field, *marker);
}

using json = nlohmann::json;

constexpr int kClipStep = 4;

// The detections moved onto an image scaled by `s`.
ImageDetections Scaled(const ImageDetections& d, double s) {
  ImageDetections out = d;
  auto scale = [s](std::vector<MarkerDetection>& markers) {
    for (MarkerDetection& m : markers) {
      m.pixel *= s;
      m.outline.ellipse_centre *= s;
      m.outline.semi_axis_a *= s;
      m.outline.semi_axis_b *= s;
      for (Eigen::Vector2d& c : m.outline.corners) c *= s;
    }
  };
  scale(out.markers);
  scale(out.unlabelled);
  scale(out.rejected);
  for (TooSmallMarker& m : out.too_small) {
    m.pixel *= s;
    m.size_px *= s;
  }
  return out;
}

}  // namespace

Status LiveOptions::Validate() const {
  if (!(preview_hz >= 0.0 && preview_hz <= 30.0))
    return MakeError("preview_hz must be within 0..30");
  if (points_needed < 1) return MakeError("points_needed must be at least 1");
  if (enough_epochs < 1) return MakeError("enough_epochs must be at least 1");
  if (!(enough_coverage >= 0.0 && enough_coverage <= 1.0))
    return MakeError("enough_coverage must be 0..1");
  if (!(max_projection_sigma_px > 0.0) || !std::isfinite(max_projection_sigma_px))
    return MakeError("max_projection_sigma_px must be > 0");
  if (!(uncertainty_distance_mm > 0.0) || !std::isfinite(uncertainty_distance_mm))
    return MakeError("uncertainty_distance_mm must be > 0");
  if (clip_dark < 0 || clip_bright > 255 || clip_dark >= clip_bright) {
    return MakeError("clip_dark < clip_bright, within 0..255");
  }
  if (thumbnail_width < 32) return MakeError("thumbnail_width must be at least 32");
  return OkStatus();
}

void MeasureClipping(const capture::LumaImage& luma, int dark, int bright, double* over,
                     double* under) {
  size_t n = 0, high = 0, low = 0;
  for (uint32_t y = 0; y < luma.height; y += kClipStep) {
    const uint8_t* row = luma.pixels.data() + static_cast<size_t>(y) * luma.width;
    for (uint32_t x = 0; x < luma.width; x += kClipStep) {
      high += row[x] >= bright;
      low += row[x] <= dark;
      ++n;
    }
  }
  *over = n ? static_cast<double>(high) / static_cast<double>(n) : 0.0;
  *under = n ? static_cast<double>(low) / static_cast<double>(n) : 0.0;
}

CameraPreview MakePreview(const capture::LumaImage& luma, const ImageDetections& detections,
                          const Field& field, const LiveOptions& options) {
  CameraPreview p;
  p.width = static_cast<int>(luma.width);
  p.height = static_cast<int>(luma.height);
  p.labelled = static_cast<int>(
      std::count_if(detections.markers.begin(), detections.markers.end(),
                    [&](const MarkerDetection& m) { return InAdjustment(field, m); }));
  for (const MarkerDetection& m : detections.markers) p.coded += m.kind == MarkerKind::kCoded;
  p.unlabelled = static_cast<int>(detections.unlabelled.size());
  p.rejected = static_cast<int>(detections.rejected.size());
  p.too_small = static_cast<int>(detections.too_small.size());
  if (p.labelled < options.points_needed) p.too_small_note = TooSmallWarning(detections);
  MeasureClipping(luma, options.clip_dark, options.clip_bright, &p.clipped_over, &p.clipped_under);
  auto mark = [&](const std::vector<MarkerDetection>& markers, char kind) {
    for (const MarkerDetection& m : markers) {
      p.marks.push_back({static_cast<float>(m.pixel.x()), static_cast<float>(m.pixel.y()), kind});
    }
  };
  mark(detections.markers, 'l');
  mark(detections.unlabelled, 'u');
  mark(detections.rejected, 'r');
  for (const TooSmallMarker& m : detections.too_small) {
    p.marks.push_back({static_cast<float>(m.pixel.x()), static_cast<float>(m.pixel.y()), 's'});
  }
  if (luma.width == 0 || luma.height == 0) return p;

  const cv::Mat gray(static_cast<int>(luma.height), static_cast<int>(luma.width), CV_8UC1,
                     const_cast<uint8_t*>(luma.pixels.data()));
  const double s = std::min(1.0, static_cast<double>(options.thumbnail_width) / luma.width);
  cv::Mat small;
  cv::resize(gray, small, cv::Size(), s, s, cv::INTER_AREA);
  const cv::Mat drawn = DrawDetections(small, Scaled(detections, s));
  std::vector<uchar> jpeg;
  if (cv::imencode(".jpg", drawn, jpeg, {cv::IMWRITE_JPEG_QUALITY, 80})) {
    p.jpeg = std::make_shared<const std::string>(jpeg.begin(), jpeg.end());
  }
  return p;
}

CameraLive::CameraLive(const LiveOptions& options) : options_(options) {}

void CameraLive::AddStored(const ImageDetections& detections, const Field& field, int width,
                           int height) {
  if (!grid_ || grid_->width() != width || grid_->height() != height) grid_.emplace(width, height);
  int labelled = 0;
  for (const MarkerDetection& m : detections.markers) {
    if (!InAdjustment(field, m)) continue;
    grid_->Add(m.pixel.x(), m.pixel.y());
    ++labelled;
  }
  usable_epochs_ += labelled >= options_.points_needed;
  stored_labelled_ = labelled;
  stored_too_small_ = static_cast<int>(detections.too_small.size());
  stored_too_small_note_ =
      *stored_labelled_ < options_.points_needed ? TooSmallWarning(detections) : std::string();
  stored_coded_ = 0;
  for (const MarkerDetection& m : detections.markers) stored_coded_ += m.kind == MarkerKind::kCoded;
}

bool CameraLive::CountsEnough() const {
  return usable_epochs_ >= options_.enough_epochs && grid_ &&
         grid_->Fraction() >= options_.enough_coverage;
}

bool CameraLive::PreciseEnough() const {
  if (!options_.judge_precision || judging_ == Judging::kNoFigure) return true;
  return precision_ && precision_->median_px <= options_.max_projection_sigma_px;
}

void CameraLive::StartJudging(int epochs) {
  judging_ = Judging::kJudging;
  judging_epochs_ = epochs;
}

void CameraLive::SetJudged(std::optional<CameraPrecision> figure, int epochs) {
  judging_epochs_ = epochs;
  judging_ = figure ? Judging::kJudged : Judging::kNoFigure;
  if (figure) precision_ = std::move(figure);
  judging_failure_.clear();
}

void CameraLive::SetJudgingFailed(const std::string& why) {
  judging_ = Judging::kFailed;
  judging_failure_ = why;
}

std::string CameraLive::Verdict() const {
  if (CountsEnough() && PreciseEnough()) return "enough";
  const int in_view = preview_ ? preview_->labelled : stored_labelled_.value_or(0);
  return in_view >= options_.points_needed ? "ok" : "aim";
}

std::string CameraLive::Advice() const {
  const std::string verdict = Verdict();
  if (verdict == "enough") return "";
  std::vector<std::string> wants;
  if (const int more = options_.enough_epochs - usable_epochs_; more > 0) {
    wants.push_back(fmt::format("{} more epoch{} in which it sees at least {} labelled points",
                                more, more == 1 ? "" : "s", options_.points_needed));
  }
  const double covered = grid_ ? grid_->Fraction() : 0.0;
  if (covered < options_.enough_coverage) {
    const std::string parts = grid_ ? grid_->EmptiestParts() : "";
    wants.push_back(fmt::format(
        "{}markers in the {} of its image (its points cover {:.0f} % of the {} x {} cells, {:.0f} "
        "% wanted)",
        wants.empty() ? "more epochs with " : "with ", parts.empty() ? "every part" : parts,
        100.0 * covered, kCoverageCols, kCoverageRows, 100.0 * options_.enough_coverage));
  }
  std::string advice;
  if (!wants.empty()) {
    advice = "take " + wants[0];
    for (size_t k = 1; k < wants.size(); ++k) advice += ", " + wants[k];
  } else {
    // The counts are enough; the precision is not (yet).
    const std::string at = fmt::format("{:g} m", options_.uncertainty_distance_mm / 1000.0);
    if (precision_ && judging_ != Judging::kFailed) {
      advice = fmt::format(
          "its projection σ at {} is {:.2f} px over most of its image ({:g} px wanted), {:.2f} px "
          "in the {}: take more epochs, with markers there and in every part of its image, from "
          "nearer and farther and with the rig turned and tilted",
          at, precision_->median_px, options_.max_projection_sigma_px, precision_->worst_px,
          precision_->worst_part.empty() ? "worst part" : precision_->worst_part);
      if (judging_ == Judging::kJudging) {
        advice += fmt::format(" (judging again over {} epochs)", judging_epochs_);
      }
    } else if (judging_ == Judging::kJudging) {
      advice = fmt::format(
          "its points and coverage are enough; its precision is being judged by a calibration "
          "over {} epochs (keep taking epochs meanwhile)",
          judging_epochs_);
    } else if (judging_ == Judging::kFailed) {
      advice = fmt::format(
          "its points and coverage are enough, but the calibration over {} epochs that judges "
          "its precision failed ({}): take more epochs, from nearer and farther and with the rig "
          "turned and tilted",
          judging_epochs_, judging_failure_);
    } else {
      advice = fmt::format(
          "its points and coverage are enough; its precision (projection σ at {} of {:g} px or "
          "less) is judged by a calibration once every camera's points and coverage are enough",
          at, options_.max_projection_sigma_px);
    }
  }
  if (verdict == "aim") {
    const std::string& too_small = preview_ ? preview_->too_small_note : stored_too_small_note_;
    if (!too_small.empty()) {
      // Markers in view that a nearer rig (or larger prints) would make readable.
      advice += fmt::format(
          "; it sees fewer than {} labelled points now, and {}: bring the rig closer or print "
          "larger markers",
          options_.points_needed, too_small);
    } else {
      advice += fmt::format(
          "; it sees fewer than {} labelled points now: aim it at the field, "
          "light it, focus it",
          options_.points_needed);
    }
  }
  return advice;
}

json CameraLive::ToJson() const {
  json j;
  if (preview_) {
    const CameraPreview& p = *preview_;
    j["labelled"] = p.labelled;
    j["coded"] = p.coded;
    j["unlabelled"] = p.unlabelled;
    j["rejected"] = p.rejected;
    j["too_small"] = p.too_small;
    j["clipped_over"] = p.clipped_over;
    j["clipped_under"] = p.clipped_under;
    json marks = json::array();
    for (const PreviewMark& m : p.marks) {
      marks.push_back(
          {std::round(m.col * 10) / 10, std::round(m.row * 10) / 10, std::string(1, m.kind)});
    }
    j["preview"] = {{"seq", p.seq}, {"width", p.width}, {"height", p.height}, {"markers", marks}};
  } else {
    // Before any preview: what the last stored epoch saw.
    j["labelled"] = stored_labelled_.value_or(0);
    j["coded"] = stored_coded_;
    j["unlabelled"] = 0;
    j["rejected"] = 0;
    j["too_small"] = stored_too_small_;
    j["clipped_over"] = 0.0;
    j["clipped_under"] = 0.0;
  }
  const CoverageGrid grid = grid_.value_or(CoverageGrid(1, 1));
  j["coverage"] = grid.Fraction();
  j["coverage_grid"] = {{"cols", grid.cols()}, {"rows", grid.rows()}, {"counts", grid.counts()}};
  j["usable_epochs"] = usable_epochs_;
  j["stored_labelled"] = stored_labelled_.value_or(0);
  j["stored_coded"] = stored_coded_;
  j["stored_too_small"] = stored_too_small_;
  if (options_.judge_precision) {
    static constexpr const char* kStates[] = {"not judged", "judging", "judged", "no figure",
                                              "failed"};
    json precision = {{"state", kStates[static_cast<int>(judging_)]}, {"epochs", judging_epochs_}};
    if (precision_) {
      precision["median_px"] = precision_->median_px;
      precision["worst_px"] = precision_->worst_px;
      precision["worst_part"] = precision_->worst_part;
    }
    if (!judging_failure_.empty()) precision["message"] = judging_failure_;
    j["precision"] = precision;
  }
  j["verdict"] = Verdict();
  j["advice"] = Advice();
  return j;
}

std::string RigVerdict(const std::vector<std::string>& verdicts) {
  if (verdicts.empty()) return "aim";
  if (std::all_of(verdicts.begin(), verdicts.end(), [](const auto& v) { return v == "enough"; })) {
    return "enough";
  }
  if (std::any_of(verdicts.begin(), verdicts.end(), [](const auto& v) { return v == "aim"; })) {
    return "aim";
  }
  return "ok";
}

json ThresholdsJson(const LiveOptions& o) {
  return {{"points", o.points_needed},
          {"epochs", o.enough_epochs},
          {"coverage", o.enough_coverage},
          {"grid", {kCoverageCols, kCoverageRows}},
          {"judge_precision", o.judge_precision},
          {"projection_sigma_px", o.max_projection_sigma_px},
          {"uncertainty_distance_mm", o.uncertainty_distance_mm},
          {"preview_hz", o.preview_hz}};
}

}  // namespace rigcal::engine
