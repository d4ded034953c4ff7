# SPDX-License-Identifier: Apache-2.0
rigcal_test(calib_apply_test SOURCES projection_test.cpp undistort_test.cpp
  LINKS rigcal_apply rigcal_sim opencv_calib3d opencv_imgproc)
