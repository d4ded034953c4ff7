# SPDX-License-Identifier: Apache-2.0
add_test(NAME systemd_units_verify
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/verify_units.sh
    ${PROJECT_BINARY_DIR}/systemd/test/rigcald.service
    ${PROJECT_SOURCE_DIR}/systemd/rigcal.sysusers
    ${PROJECT_SOURCE_DIR}/systemd/rigcal.tmpfiles)
set_tests_properties(systemd_units_verify PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60)
