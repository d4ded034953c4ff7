# SPDX-License-Identifier: Apache-2.0
rigcal_library(rigcal_field SOURCES field.cpp field_layout.cpp PUBLIC_LINKS rigcal_util
                   Eigen3::Eigen PRIVATE_LINKS fmt::fmt)
