# SPDX-License-Identifier: Apache-2.0
# Header-only photogrammetric core, templated for Ceres Jets.
add_library(rigcal_model INTERFACE)
target_include_directories(rigcal_model INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(rigcal_model INTERFACE Eigen3::Eigen Ceres::ceres)
