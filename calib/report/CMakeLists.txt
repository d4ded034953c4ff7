# SPDX-License-Identifier: Apache-2.0
# The SVG writer of the report's figures (no dependency beyond the standard
# library, tested on its own).
rigcal_library(rigcal_svg SOURCES svg.cpp)

# The calibration report: the residuals sidecar of rigcal calibrate, the
# plotted numbers, and the self-contained HTML page.
rigcal_library(rigcal_report
  SOURCES residuals.cpp figures.cpp report.cpp field_section.cpp lens_model_section.cpp
  PUBLIC_LINKS rigcal_adjust rigcal_result rigcal_model rigcal_quality rigcal_util nlohmann_json::nlohmann_json
    Eigen3::Eigen
  PRIVATE_LINKS rigcal_svg rigcal_field Ceres::ceres)
