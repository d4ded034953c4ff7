# SPDX-License-Identifier: Apache-2.0
# Presentation of a calibration: result.json's content and the text summary,
# built from what the adjustment computed.
rigcal_library(rigcal_present
  SOURCES calibration_result.cpp summary.cpp
  PUBLIC_LINKS rigcal_adjust rigcal_result
  PUBLIC_LINKS nlohmann_json::nlohmann_json)
