# SPDX-License-Identifier: Apache-2.0
rigcal_test(calib_quality_test SOURCES coverage_test.cpp LINKS rigcal_quality)
