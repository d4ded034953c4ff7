# SPDX-License-Identifier: Apache-2.0
rigcal_test(calib_sim_test SOURCES scene_test.cpp renderer_test.cpp board_scene_test.cpp
  LINKS rigcal_sim opencv_imgproc opencv_imgcodecs)
