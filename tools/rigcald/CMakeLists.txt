# SPDX-License-Identifier: Apache-2.0
add_executable(rigcald main.cpp systemd_notify.cpp)
target_link_libraries(rigcald PRIVATE rigcal_engine rigcal_virtual_rig rigcal_help CLI11::CLI11 fmt::fmt
                      Threads::Threads)
target_compile_definitions(rigcald PRIVATE RIGCAL_VERSION="${PROJECT_VERSION}")
rigcal_install_program(rigcald)
if(SYSTEMD_FOUND)
  target_link_libraries(rigcald PRIVATE PkgConfig::SYSTEMD)
  target_compile_definitions(rigcald PRIVATE RIGCAL_HAVE_SYSTEMD=1)
else()
  target_compile_definitions(rigcald PRIVATE RIGCAL_HAVE_SYSTEMD=0)
endif()
rigcal_target_defaults(rigcald)
