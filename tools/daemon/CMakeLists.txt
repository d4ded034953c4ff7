# rigcald's parts: the daemon loop, the pipeline that decodes and stores epochs
# off the loop, the epoch store, the control socket, the config, systemd
# notification, and the on-board calibrator that binds the calibration engine
# to stored epochs. tools/ is where capture and calib meet.
rigcal_library(rigcal_daemon
  SOURCES camera_setup.cpp config.cpp control_socket.cpp epoch_pipeline.cpp epoch_store.cpp
    live_status.cpp onboard_calibrator.cpp rig_daemon.cpp still_detector.cpp systemd_notify.cpp
    worker_pool.cpp
  PUBLIC_LINKS rigcal_util rigcal_capture rigcal_decode rigcal_field rigcal_export
  PRIVATE_LINKS rigcal_epoch rigcal_ingest rigcal_adjust rigcal_result rigcal_report opencv_imgproc
    opencv_imgcodecs fmt::fmt
    nlohmann_json::nlohmann_json Threads::Threads PkgConfig::INIH)
if(SYSTEMD_FOUND)
  target_link_libraries(rigcal_daemon PRIVATE PkgConfig::SYSTEMD)
  target_compile_definitions(rigcal_daemon PRIVATE RIGCAL_HAVE_SYSTEMD=1)
else()
  target_compile_definitions(rigcal_daemon PRIVATE RIGCAL_HAVE_SYSTEMD=0)
endif()
