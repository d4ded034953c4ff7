# SPDX-License-Identifier: Apache-2.0
# The embedded default: rigcald end to end on the virtual rig.
rigcal_library(rigcal_demo
  SOURCES demo.cpp
  PUBLIC_LINKS rigcal_virtual_rig rigcal_engine
  PRIVATE_LINKS fmt::fmt nlohmann_json::nlohmann_json Threads::Threads)
