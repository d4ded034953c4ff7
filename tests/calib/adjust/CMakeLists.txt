# SPDX-License-Identifier: Apache-2.0
rigcal_test(calib_adjust_test
  SOURCES cost_test.cpp dlt_test.cpp initialise_test.cpp adjustment_tiny_test.cpp weighted_control_test.cpp accuracy_test.cpp
    check_points_test.cpp quiet_logging_test.cpp lens_models_accuracy_test.cpp model_comparison_test.cpp
    self_calibration_test.cpp free_network_test.cpp
  LINKS rigcal_adjust rigcal_present rigcal_sim rigcal_result glog::glog)
rigcal_test(calib_adjust_peer_test
  SOURCES peer_opencv_test.cpp
  LINKS rigcal_adjust rigcal_board rigcal_sim opencv_calib3d glog::glog)
