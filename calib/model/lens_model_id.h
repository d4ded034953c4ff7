// SPDX-License-Identifier: Apache-2.0
#pragma once
// Which lens model a camera carries (docs/camera-model.md, "Lens models"). The
// models themselves, their parameters and equations are the table of
// lens_models.h; this header only names them, for the containers that hold a
// camera's parameters.

#include <cstdint>

namespace rigcal {

enum class LensModelId : uint8_t {
  kFraser,          // the paper's 9 parameters (camera_model.h), the default
  kFraserK3,        // the same with k3
  kOpenCv,          // OpenCV projectPoints with k1 k2 p1 p2 k3
  kOpenCvRational,  // the same with the rational k4 k5 k6
  kKannalaBrandt,   // OpenCV fisheye, Kalibr pinhole-equi, COLMAP OPENCV_FISHEYE
  kDoubleSphere,    // Usenko et al. 2018, Kalibr ds
};

// The most parameters any model has (opencv-rational: 12).
inline constexpr int kMaxInteriorParams = 12;

// Each model's number of parameters, by id (lens_models.h checks them).
inline constexpr int kLensModelParamCounts[] = {9, 10, 9, 12, 8, 6};
inline constexpr int NumInteriorParams(LensModelId id) {
  return kLensModelParamCounts[static_cast<int>(id)];
}

}  // namespace rigcal
