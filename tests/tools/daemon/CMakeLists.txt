rigcal_test(tools_daemon_test
  SOURCES config_test.cpp control_socket_test.cpp epoch_store_test.cpp epoch_store_crash_test.cpp still_detector_test.cpp worker_pool_test.cpp
  LINKS rigcal_daemon Threads::Threads)
