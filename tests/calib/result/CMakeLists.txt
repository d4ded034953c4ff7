rigcal_test(calib_result_test SOURCES result_test.cpp LINKS rigcal_result)
