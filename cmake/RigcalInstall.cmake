# SPDX-License-Identifier: Apache-2.0
# What `cmake --install` and the Debian package install, in two components:
#   runtime  the stripped programs, the unit, the documentation (the package
#            rigcal)
#   debug    the programs' debug information, split off by build id under
#            lib/debug/.build-id/ (the package rigcal-dbgsym)
# `cmake --install build --component runtime` installs the programs alone.
include(GNUInstallDirs)
set(CMAKE_INSTALL_DEFAULT_COMPONENT_NAME runtime)

# Installs executable `target` as bin/<target>, stripped, and its debug
# information as lib/debug/.build-id/NN/REST.debug (component debug). The
# split runs after each link (objcopy, under a second for rigcal), so the
# files to install exist whenever the program does.
function(rigcal_install_program target)
  rigcal_install_split(${target} ${CMAKE_INSTALL_BINDIR})
endfunction()

# rigcal_install_split(TARGET DESTINATION): an executable or module, stripped
# into DESTINATION, its debug information beside the programs'.
function(rigcal_install_split target destination)
  if(NOT CMAKE_OBJCOPY OR NOT CMAKE_READELF)
    message(STATUS "${target}: no objcopy/readelf, installed with its debug information")
    install(TARGETS ${target} DESTINATION ${destination} COMPONENT runtime)
    return()
  endif()
  set(stripped ${PROJECT_BINARY_DIR}/install-programs/${target}/$<TARGET_FILE_NAME:${target}>)
  set(debug_root ${PROJECT_BINARY_DIR}/install-debug/${target})
  add_custom_command(TARGET ${target} POST_BUILD
    COMMAND ${CMAKE_COMMAND} -DINPUT=$<TARGET_FILE:${target}> -DSTRIPPED=${stripped}
            -DDEBUG_ROOT=${debug_root} -DOBJCOPY=${CMAKE_OBJCOPY} -DREADELF=${CMAKE_READELF}
            -P ${PROJECT_SOURCE_DIR}/cmake/SplitDebugInfo.cmake
    COMMENT "Splitting the debug information off ${target}"
    VERBATIM)
  install(PROGRAMS ${stripped} DESTINATION ${destination} COMPONENT runtime)
  install(DIRECTORY ${debug_root}/ DESTINATION lib/debug COMPONENT debug)
endfunction()
