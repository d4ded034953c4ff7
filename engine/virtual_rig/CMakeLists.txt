# SPDX-License-Identifier: Apache-2.0
# The embedded default rig: mock V4L2 webcams that see the simulated field.
rigcal_library(rigcal_virtual_rig
  SOURCES virtual_rig.cpp
  PUBLIC_LINKS rigcal_capture_mock rigcal_sim rigcal_field
  PRIVATE_LINKS fmt::fmt Threads::Threads)
