# SPDX-License-Identifier: Apache-2.0
rigcal_test(engine_test
  SOURCES calibration_process_test.cpp config_test.cpp control_socket_test.cpp
    epoch_pipeline_test.cpp epoch_store_test.cpp epoch_store_crash_test.cpp live_status_test.cpp
    still_detector_test.cpp worker_pool_test.cpp
  LINKS rigcal_engine rigcal_epoch opencv_imgcodecs nlohmann_json::nlohmann_json Threads::Threads)
# The exports beside the on-board result are read with the export tests' readers.
find_package(yaml-cpp REQUIRED)
rigcal_test(engine_rig_test
  SOURCES rig_engine_test.cpp
  LINKS rigcal_engine rigcal_virtual_rig rigcal_epoch rigcal_export rigcal_result rigcal_sim
    yaml-cpp opencv_calib3d fmt::fmt nlohmann_json::nlohmann_json Threads::Threads)
rigcal_test(engine_onboard_test
  SOURCES onboard_calibrator_test.cpp
  LINKS rigcal_engine rigcal_sim nlohmann_json::nlohmann_json)
add_subdirectory(virtual_rig)
add_subdirectory(demo)
