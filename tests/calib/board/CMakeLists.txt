# SPDX-License-Identifier: Apache-2.0
rigcal_test(calib_board_test SOURCES board_test.cpp LINKS rigcal_board rigcal_adjust rigcal_sim opencv_core)
