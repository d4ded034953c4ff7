# SPDX-License-Identifier: Apache-2.0
rigcal_test(engine_virtual_rig_test SOURCES virtual_rig_test.cpp LINKS rigcal_virtual_rig rigcal_capture)
