// SPDX-License-Identifier: Apache-2.0
#pragma once
// Renders what a camera of the simulator sees: the field's planes and every
// marker exactly as docs/markers.md prints it, through the full camera model of
// docs/camera-model.md (distortion included), anti-aliased, with optical blur,
// sensor noise, an illumination gradient and vignetting. 8-bit grey.
//
// Per pixel the mapping runs backwards: pixel -> measured image point ->
// corrected point (closed form) -> ray -> nearest plane of the field ->
// marker-frame coordinates -> ink or paper. Only pixels whose footprint on
// the plane comes near an outline (marker shapes, sheet, plane border) are
// supersampled; the rest take the value at their centre.
//
// Deterministic: the same field, camera, pose, options and seed give the
// same image bit for bit.

#include <cstdint>
#include <functional>
#include <opencv2/core/mat.hpp>
#include <string>
#include <vector>

#include "calib/model/rigid3.h"
#include "calib/sim/field_generator.h"
#include "calib/sim/rig_generator.h"
#include "util/expected.h"

namespace rigcal {

struct RenderOptions {
  int supersampling = 4;  // n x n samples in a pixel near an outline

  // Reflectances (0..1).
  double ink = 0.05;
  double paper = 0.92;
  double wall = 0.60;
  double floor = 0.40;
  double background = 0.20;  // where a ray meets no plane
  // Grey level of reflectance 1 at the image centre.
  double gain = 240.0;

  // Brightness changes linearly across the image by this fraction of the
  // centre value from one end of the diagonal to the other, in a direction
  // drawn from the seed.
  double illumination_gradient = 0.25;
  // Brightness at the image corners falls by this fraction (quadratic in
  // the distance from the centre).
  double vignetting = 0.30;
  double blur_sigma_px = 0.6;  // Gaussian optics blur; 0 = none
  double noise_sigma = 2.0;    // grey levels, Gaussian; 0 = none

  Status Validate() const;
};

// The image of `field` as `camera` at `world_from_cam` sees it, sized by
// camera.geometry, CV_8UC1.
Expected<cv::Mat> RenderImage(const SimField& field, const SimCamera& camera,
                              const Rigid3d& world_from_cam, const RenderOptions& options,
                              uint64_t seed);

// The image of any scene: `sample` gives the reflectance (0..1) at a pixel
// position (col, row) and, when `edge` is not null, whether an outline comes
// near enough to need supersampling; shading, blur and noise are applied as
// by RenderImage. Deterministic from `seed`.
using ReflectanceSampler = std::function<double(double col, double row, bool* edge)>;
Expected<cv::Mat> RenderReflectance(const ImageGeometry& geometry, const RenderOptions& options,
                                    uint64_t seed, const ReflectanceSampler& sample);

enum class ImageFormat { kPng, kJpeg, kPgm };

// "png", "jpg" or "pgm".
std::string ImageFormatExtension(ImageFormat format);

// Encodes an 8-bit grey image (OpenCV imgcodecs).
Expected<std::vector<unsigned char>> EncodeImage(const cv::Mat& image, ImageFormat format,
                                                 int jpeg_quality = 92);

}  // namespace rigcal
