# SPDX-License-Identifier: Apache-2.0
rigcal_test(calib_target_test SOURCES sheet_test.cpp tiling_test.cpp
  LINKS rigcal_target rigcal_sim rigcal_board rigcal_decode opencv_imgproc)
