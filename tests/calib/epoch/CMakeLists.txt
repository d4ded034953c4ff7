# SPDX-License-Identifier: Apache-2.0
rigcal_test(calib_epoch_test SOURCES epoch_test.cpp LINKS rigcal_epoch opencv_imgcodecs)
