# SPDX-License-Identifier: Apache-2.0
rigcal_test(calib_svg_test SOURCES svg_test.cpp LINKS rigcal_svg)
rigcal_test(calib_report_test SOURCES figures_test.cpp report_test.cpp field_section_test.cpp lens_model_section_test.cpp
  LINKS rigcal_report rigcal_present rigcal_sim rigcal_field)
