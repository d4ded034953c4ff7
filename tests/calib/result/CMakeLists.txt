# SPDX-License-Identifier: Apache-2.0
rigcal_test(calib_result_test SOURCES result_test.cpp truth_comparison_test.cpp LINKS rigcal_result)
