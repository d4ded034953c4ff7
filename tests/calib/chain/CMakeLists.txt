# SPDX-License-Identifier: Apache-2.0
rigcal_test(calib_chain_test SOURCES calibration_chain_test.cpp
  LINKS rigcal_chain rigcal_sim rigcal_result)
