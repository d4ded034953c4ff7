# SPDX-License-Identifier: Apache-2.0
# The libcamera backend: only when Debian's libcamera-dev is found.
rigcal_library(rigcal_capture_libcamera
  SOURCES libcamera_backend.cpp
  PUBLIC_LINKS rigcal_capture
  PRIVATE_LINKS PkgConfig::LIBCAMERA)
target_compile_definitions(rigcal_capture_libcamera PUBLIC RIGCAL_HAVE_LIBCAMERA=1)
