# SPDX-License-Identifier: Apache-2.0
rigcal_test(engine_demo_test SOURCES demo_test.cpp LINKS rigcal_demo rigcal_result)
