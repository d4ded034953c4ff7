# SPDX-License-Identifier: Apache-2.0
# Installation (cmake --install) and the Debian packages (cpack -G DEB).
# The binaries, the unit, sysusers and tmpfiles entries and the examples are
# installed by their own folders (tools/rigcal, systemd/); here the README,
# the user documentation (docs/, which the help texts cite as docs/<page>.md,
# so share/doc/rigcal/docs/<page>.md beside the README) and the
# machine-readable (DEP-5) copyright file: Apache-2.0 (LICENSE), in
# share/doc/rigcal/copyright where Debian looks for a package's licence.
include(GNUInstallDirs)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${PROJECT_SOURCE_DIR}/cmake/package/copyright
        DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/docs/ DESTINATION ${CMAKE_INSTALL_DOCDIR}/docs
        FILES_MATCHING PATTERN "*.md" PATTERN "*.png" PATTERN "*.py")

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME rigcal)
set(CPACK_PACKAGE_VENDOR rigcal)
set(CPACK_PACKAGE_CONTACT "rigcal developers <rigcal@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "calibration of multi-camera rigs built from USB webcams")
set(CPACK_PACKAGE_DESCRIPTION
  "rigcald captures synchronised epochs from every webcam of a rig (V4L2), decodes the markers of its calibration field on the device (surveyed, or printed and taped to a room) and calibrates the cameras' interior orientation and their relative orientations on board (Ceres). rigcal is its command line: capture, decode, calibrate offline, simulate, print targets, and export calibrations to OpenCV, ROS, Kalibr, COLMAP and mrcal.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
# Two packages from the two install components (RigcalInstall.cmake): rigcal
# (stripped programs, unit, documentation) and rigcal-dbgsym (their debug
# information by build id, where gdb looks: /usr/lib/debug/.build-id/).
set(CPACK_DEB_COMPONENT_INSTALL ON)
set(CPACK_COMPONENTS_ALL runtime debug)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
set(CPACK_DEBIAN_RUNTIME_PACKAGE_NAME rigcal)
set(CPACK_DEBIAN_RUNTIME_FILE_NAME DEB-DEFAULT)
# The runtime dependencies are the Debian packages of the shared libraries
# the binaries link (dpkg-shlibdeps), plus systemd for the unit's helpers.
set(CPACK_DEBIAN_RUNTIME_PACKAGE_SHLIBDEPS ON)
# The Python module: Debian's python3 it was built for, and NumPy.
set(CPACK_DEBIAN_RUNTIME_PACKAGE_DEPENDS "systemd")
if(RIGCAL_BUILD_PYTHON)
  math(EXPR python_next_minor "${Python_VERSION_MINOR} + 1")
  string(APPEND CPACK_DEBIAN_RUNTIME_PACKAGE_DEPENDS
    ", python3 (>= ${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}), "
    "python3 (<< ${Python_VERSION_MAJOR}.${python_next_minor}), python3-numpy")
endif()
set(CPACK_DEBIAN_RUNTIME_PACKAGE_CONTROL_EXTRA ${PROJECT_SOURCE_DIR}/cmake/package/postinst)
set(CPACK_DEBIAN_RUNTIME_DESCRIPTION "${CPACK_PACKAGE_DESCRIPTION}")
set(CPACK_DEBIAN_DEBUG_PACKAGE_NAME rigcal-dbgsym)
set(CPACK_DEBIAN_DEBUG_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_DEBUG_PACKAGE_SECTION debug)
set(CPACK_DEBIAN_DEBUG_PACKAGE_DEPENDS "rigcal (= ${PROJECT_VERSION})")
set(CPACK_DEBIAN_DEBUG_DESCRIPTION
  "Debug symbols of rigcal and rigcald: the debug information split off the programs of the package rigcal, by build id under /usr/lib/debug/.build-id/, where gdb and debuginfod look.")
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
# The programs are stripped when installed; the debug files must keep theirs.
set(CPACK_STRIP_FILES OFF)
include(CPack)
