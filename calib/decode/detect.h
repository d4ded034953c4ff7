// SPDX-License-Identifier: Apache-2.0
#pragma once
// Marker detection, decoding and labelling on one gray image, per
// docs/markers.md:
//  1. regions: coded markers by their elliptic outline, common markers by
//     their quadrilateral outline, found on a downscaled, locally thresholded
//     copy and then measured at full resolution; a marker whose outline or
//     sampling area leaves the image is dropped (a coded marker's outline is
//     refined on the rays across its rim that stay inside the image);
//  2. common markers: the intersection of the two bars' sub-pixel centre
//     lines;
//  3. coded markers: orientation dots by the distance rule (in the frame in
//     which the outline ellipse is a circle), code dots read on the lattice,
//     internal code; image point = image of the disk centre: the origin of
//     the homography that carries the rim onto the outline ellipse and the
//     dots onto their blobs (outline_homography.h), not the ellipse centre;
//  4. external codes: grid growing from each coded marker with local
//     predictions, then resection against the field's 3D coordinates and
//     guided matching (default), or the paper's two-step rule (baseline).
//     Coded markers that disagree with the others are rejected.
//
// One call works on one thread; detections of different images are
// independent, so callers may run images in parallel.

#include <opencv2/core/mat.hpp>

#include "calib/decode/detections.h"
#include "calib/field/field.h"
#include "util/expected.h"

namespace rigcal {

enum class LabelMode {
  kGridAndResection,  // default: grid growing + resection + guided matching
  kTwoStep,           // the paper's two-step rule (section 3.3), baseline
};

struct DecodeOptions {
  LabelMode label_mode = LabelMode::kGridAndResection;
  // Regions are searched on a copy downscaled by this factor (1, 2 or 4);
  // 0 picks 2 for images of at least 1280x720 and 1 otherwise.
  int downscale = 0;
  // A pixel of the downscaled copy is dark when it is below this fraction of
  // the mean over a window of `threshold_window_fraction` of the image's
  // smaller side (at least 15 px): insensitive to vignetting and slow light
  // gradients.
  double threshold_ratio = 0.75;
  double threshold_window_fraction = 0.125;
  // Smallest marker outline (disk diameter, square side) searched, full-res px.
  double min_marker_px = 16.0;
  // Minimum contrast between a marker's black and the white around it, DN.
  double min_contrast = 20.0;
  // Guided matching: a detection is matched to a predicted marker when it lies
  // within this fraction of the local grid pitch of the prediction.
  double match_tolerance = 0.25;

  // Empty when usable; otherwise what is wrong.
  Status Validate() const;
};

// Detects, decodes and labels the markers of `field` in `gray` (CV_8UC1; a
// 3-channel 8-bit image is converted). Errors: empty image, unsupported
// depth or channels, invalid options. A tiny image gives an empty result.
// `image.image` of the result is empty; the caller names it.
Expected<ImageDetections> DetectMarkers(const cv::Mat& gray, const Field& field,
                                        const DecodeOptions& options = {});

// Finds, measures and decodes markers without a field (before it is
// surveyed: to see which markers a camera sees): every marker is returned
// unlabelled, coded ones with their internal code; nothing is labelled or
// rejected.
Expected<ImageDetections> DetectMarkersWithoutField(const cv::Mat& gray,
                                                    const DecodeOptions& options = {});

// Draws outlines, centres and codes onto a BGR copy of `gray`, in green
// (labelled), orange (unlabelled) and red (rejected), markers too small to
// read ringed in magenta; with `legend` (rigcal decode --overlay), a legend
// saying so in the top-left corner (the live previews have none: the field
// page explains its colours itself).
cv::Mat DrawDetections(const cv::Mat& gray, const ImageDetections& detections, bool legend = false);

}  // namespace rigcal
