# SPDX-License-Identifier: Apache-2.0
# The help layout shared by rigcal's commands and rigcald.
rigcal_library(rigcal_help SOURCES help_formatter.cpp PUBLIC_LINKS CLI11::CLI11)
