# SPDX-License-Identifier: Apache-2.0
# Using a calibration: a result's camera projects and unprojects points in
# the master's frame, and its images are undistorted to a pinhole or a
# stereo pair is rectified (docs/using-a-calibration.md).
rigcal_library(rigcal_apply
  SOURCES projection.cpp undistort.cpp
  PUBLIC_LINKS rigcal_model rigcal_result rigcal_util opencv_core
  PRIVATE_LINKS opencv_imgproc opencv_calib3d fmt::fmt)
