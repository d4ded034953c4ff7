# SPDX-License-Identifier: Apache-2.0
# The acquisition engine that rigcald and `rigcal capture` run: the loop that
# keeps every camera streaming and takes epochs, the pipeline that decodes and
# stores them off the loop, the epoch store, camera setup, the still trigger,
# the worker pool, the config, the control socket and its client, the live
# figures, and the on-board calibrator (calib/chain on stored epochs). This is
# where capture/ and calib/ meet.
rigcal_library(rigcal_engine
  SOURCES calibration_process.cpp camera_setup.cpp config.cpp control_socket.cpp
    epoch_pipeline.cpp epoch_store.cpp live_status.cpp onboard_calibrator.cpp rig_engine.cpp
    still_detector.cpp worker_pool.cpp
  PUBLIC_LINKS rigcal_util rigcal_capture rigcal_decode rigcal_field rigcal_export rigcal_quality
  PRIVATE_LINKS rigcal_epoch rigcal_observations rigcal_ingest rigcal_chain rigcal_result opencv_imgproc
    opencv_imgcodecs fmt::fmt nlohmann_json::nlohmann_json Threads::Threads PkgConfig::INIH)

# The embedded default rig, and rigcald end to end on it.
add_subdirectory(virtual_rig)
add_subdirectory(demo)
