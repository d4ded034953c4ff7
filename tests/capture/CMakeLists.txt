rigcal_test(capture_test
  SOURCES v4l2_device_test.cpp luma_test.cpp grabber_test.cpp discovery_test.cpp
  LINKS rigcal_capture rigcal_capture_mock libjpeg-turbo::turbojpeg)
add_subdirectory(mock)
