# SPDX-License-Identifier: Apache-2.0
rigcal_test(calib_field_test SOURCES field_test.cpp field_layout_test.cpp LINKS rigcal_field)
