# SPDX-License-Identifier: Apache-2.0
rigcal_library(rigcal_decode
  SOURCES detect.cpp detections.cpp geometry.cpp label.cpp label_codes.cpp label_field.cpp label_unsurveyed.cpp
    markers.cpp outline_homography.cpp regions.cpp resection.cpp too_small.cpp
  PUBLIC_LINKS rigcal_field rigcal_util Eigen3::Eigen opencv_core
  PRIVATE_LINKS opencv_imgproc opencv_calib3d nlohmann_json::nlohmann_json)
