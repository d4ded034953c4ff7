# SPDX-License-Identifier: Apache-2.0
# Installation (cmake --install) and the Debian package (cpack -G DEB).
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
        FILES_MATCHING PATTERN "*.md" PATTERN "*.png")

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME rigcal)
set(CPACK_PACKAGE_VENDOR rigcal)
set(CPACK_PACKAGE_CONTACT "rigcal developers <rigcal@localhost>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "calibration of multi-camera rigs built from USB webcams")
set(CPACK_PACKAGE_DESCRIPTION
  "rigcald captures synchronised epochs from every webcam of a rig (V4L2), decodes the markers of a surveyed field on the device and calibrates the cameras' interior orientation and their relative orientations on board (Ceres). rigcal is its command line: capture, decode, calibrate offline, simulate, print targets, and export calibrations to OpenCV, ROS, Kalibr, COLMAP and mrcal.")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
# The runtime dependencies are the Debian packages of the shared libraries
# the binaries link (dpkg-shlibdeps), plus systemd for the unit's helpers.
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(CPACK_DEBIAN_PACKAGE_DEPENDS "systemd")
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA ${PROJECT_SOURCE_DIR}/cmake/package/postinst)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_STRIP_FILES ON)
include(CPack)
