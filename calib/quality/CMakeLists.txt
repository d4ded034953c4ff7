# SPDX-License-Identifier: Apache-2.0
# What "enough" means for a camera (coverage on one grid, points per image,
# epochs), shared by the live view, rigcald, the summary and the report.
rigcal_library(rigcal_quality SOURCES coverage.cpp)
