# SPDX-License-Identifier: Apache-2.0
# Which capture backends this build has (V4L2 always, libcamera when found),
# answered once for every caller.
rigcal_library(rigcal_capture_backends
  SOURCES backends.cpp
  PUBLIC_LINKS rigcal_capture)
if(TARGET rigcal_capture_libcamera)
  target_link_libraries(rigcal_capture_backends PRIVATE rigcal_capture_libcamera)
else()
  target_compile_definitions(rigcal_capture_backends PRIVATE RIGCAL_HAVE_LIBCAMERA=0)
endif()
