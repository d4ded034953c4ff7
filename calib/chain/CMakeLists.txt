# SPDX-License-Identifier: Apache-2.0
# The calibration chain that every caller runs: sessions -> adjustment ->
# result.json, exports, residuals, report, summary.
rigcal_library(rigcal_chain
  SOURCES calibration_chain.cpp
  PUBLIC_LINKS rigcal_adjust rigcal_export rigcal_ingest rigcal_report rigcal_result rigcal_util
  PRIVATE_LINKS rigcal_present fmt::fmt)
