rigcal_test(calib_field_test SOURCES field_test.cpp field_layout_test.cpp LINKS rigcal_field)
