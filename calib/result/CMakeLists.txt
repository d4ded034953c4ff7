# SPDX-License-Identifier: Apache-2.0
# result.json of docs/formats.md: writer (atomic) and reader.
rigcal_library(rigcal_result
  SOURCES result.cpp truth_comparison.cpp
  PUBLIC_LINKS rigcal_model rigcal_util nlohmann_json::nlohmann_json Eigen3::Eigen
  PRIVATE_LINKS rigcal_field fmt::fmt)
