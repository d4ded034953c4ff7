# SPDX-License-Identifier: Apache-2.0
# The mock V4L2 kernel: tests, benchmarks and `rigcal grab --mock`.
rigcal_library(rigcal_capture_mock
  SOURCES mock_v4l2.cpp mock_v4l2_ioctl.cpp
  PUBLIC_LINKS rigcal_capture)
