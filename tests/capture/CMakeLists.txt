# SPDX-License-Identifier: Apache-2.0
rigcal_test(capture_test
  SOURCES v4l2_device_test.cpp luma_test.cpp grabber_test.cpp discovery_test.cpp
  LINKS rigcal_capture rigcal_capture_mock libjpeg-turbo::turbojpeg)
add_subdirectory(mock)
if(TARGET rigcal_capture_libcamera)
  add_subdirectory(libcamera)
endif()

# The real kernel: vivid in a qemu guest (tests/capture/vivid/vivid_test.sh).
# The Debian kernel package is downloaded once into the cache; exit code 77
# (qemu cannot run here) is reported as skipped.
set(RIGCAL_VIVID_CACHE "${CMAKE_BINARY_DIR}/vivid-kernel" CACHE PATH
    "where the vivid test keeps Debian's kernel")
add_test(NAME capture_vivid_qemu
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vivid/vivid_test.sh $<TARGET_FILE:rigcal> ${RIGCAL_VIVID_CACHE})
set_tests_properties(capture_vivid_qemu PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900 COST 500)
