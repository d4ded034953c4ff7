# SPDX-License-Identifier: Apache-2.0
# V4L2 capture: knows cameras, never markers (no calib/ dependency).
rigcal_library(rigcal_capture
  SOURCES v4l2_io.cpp v4l2_device.cpp luma.cpp frame_generator.cpp controls.cpp epoch.cpp discovery.cpp
    grabber.cpp
  PUBLIC_LINKS rigcal_image rigcal_util)

add_subdirectory(mock)
if(LIBCAMERA_FOUND)
  add_subdirectory(libcamera)
endif()
add_subdirectory(backends)
