# SPDX-License-Identifier: Apache-2.0
rigcal_test(calib_decode_test SOURCES detect_test.cpp
  LINKS rigcal_decode opencv_imgproc opencv_imgcodecs)
rigcal_test(calib_decode_sim_test SOURCES sim_accuracy_test.cpp
  LINKS rigcal_decode rigcal_sim rigcal_model)
rigcal_test(calib_decode_hard_views_test SOURCES hard_views_test.cpp
  LINKS rigcal_decode rigcal_sim rigcal_model opencv_imgcodecs)
rigcal_test(calib_decode_geometry_test SOURCES geometry_test.cpp LINKS rigcal_decode)
rigcal_test(calib_decode_min_size_test SOURCES min_size_test.cpp
  LINKS rigcal_decode rigcal_sim rigcal_model)
rigcal_test(calib_decode_label_unsurveyed_test SOURCES label_unsurveyed_test.cpp
  LINKS rigcal_decode rigcal_sim rigcal_model)
