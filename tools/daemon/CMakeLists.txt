# rigcald's parts that are not the capture or the calibration themselves.
rigcal_library(rigcal_daemon
  SOURCES config.cpp control_socket.cpp still_detector.cpp worker_pool.cpp
  PUBLIC_LINKS rigcal_util
  PRIVATE_LINKS fmt::fmt Threads::Threads)
