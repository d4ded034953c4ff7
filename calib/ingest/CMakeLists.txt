# SPDX-License-Identifier: Apache-2.0
# Epoch sessions -> calibration input, from stored detections, a decoder or a chessboard.
rigcal_library(rigcal_ingest
  SOURCES ingest.cpp session_folders.cpp
  PUBLIC_LINKS rigcal_observations rigcal_board rigcal_epoch rigcal_field
  PRIVATE_LINKS nlohmann_json::nlohmann_json)
