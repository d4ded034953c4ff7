# rigcald's parts that are not the capture or the calibration themselves.
rigcal_library(rigcal_daemon
  SOURCES config.cpp control_socket.cpp epoch_store.cpp still_detector.cpp systemd_notify.cpp worker_pool.cpp
  PUBLIC_LINKS rigcal_util
  PRIVATE_LINKS fmt::fmt Threads::Threads)
if(SYSTEMD_FOUND)
  target_link_libraries(rigcal_daemon PRIVATE PkgConfig::SYSTEMD)
  target_compile_definitions(rigcal_daemon PRIVATE RIGCAL_HAVE_SYSTEMD=1)
else()
  target_compile_definitions(rigcal_daemon PRIVATE RIGCAL_HAVE_SYSTEMD=0)
endif()
