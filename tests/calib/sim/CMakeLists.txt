rigcal_test(calib_sim_test SOURCES scene_test.cpp LINKS rigcal_sim)
