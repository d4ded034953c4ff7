# SPDX-License-Identifier: Apache-2.0
# Exports of a calibration for OpenCV, ROS, Kalibr, COLMAP and mrcal
# (docs/formats.md, "Exports"): the pinhole fit and the writers.
rigcal_library(rigcal_export
  SOURCES pinhole_fit.cpp export.cpp export_format.cpp
  PUBLIC_LINKS rigcal_model rigcal_result rigcal_util
  PRIVATE_LINKS rigcal_quality Ceres::ceres fmt::fmt nlohmann_json::nlohmann_json opencv_core)
