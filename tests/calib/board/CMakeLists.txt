rigcal_test(calib_board_test SOURCES board_test.cpp LINKS rigcal_board rigcal_adjust opencv_core)
