# SPDX-License-Identifier: Apache-2.0
rigcal_test(capture_libcamera_test SOURCES libcamera_test.cpp LINKS rigcal_capture_libcamera)
