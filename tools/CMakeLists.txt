# SPDX-License-Identifier: Apache-2.0
# Executables only: their mains, command files and systemd notification.
add_subdirectory(help)
add_subdirectory(rigcald)
add_subdirectory(rigcal)
