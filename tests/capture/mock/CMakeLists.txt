# SPDX-License-Identifier: Apache-2.0
rigcal_test(capture_mock_test SOURCES mock_v4l2_test.cpp LINKS rigcal_capture_mock)
