# SPDX-License-Identifier: Apache-2.0
rigcal_test(util_test SOURCES atomic_file_test.cpp base64_test.cpp checked_file_test.cpp expected_test.cpp progress_test.cpp wrap_test.cpp
  LINKS rigcal_util)
