# SPDX-License-Identifier: Apache-2.0
# rigcald.service for installation (ExecStart = the installed binary) and a
# copy for the tests whose ExecStart is the rigcald just built.
include(GNUInstallDirs)
set(RIGCALD_PATH "$<TARGET_FILE:rigcald>")
configure_file(rigcald.service.in ${CMAKE_CURRENT_BINARY_DIR}/rigcald.service.test.in @ONLY)
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/test/rigcald.service
  INPUT ${CMAKE_CURRENT_BINARY_DIR}/rigcald.service.test.in)

# The installed unit names rigcald where this installation puts it; the
# prefix is known only when installing (cmake --install --prefix, cpack's /usr).
install(CODE "
  set(RIGCALD_PATH \"\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/rigcald\")
  configure_file(\"${CMAKE_CURRENT_SOURCE_DIR}/rigcald.service.in\"
                 \"${CMAKE_CURRENT_BINARY_DIR}/install/rigcald.service\" @ONLY)")
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/install/rigcald.service DESTINATION lib/systemd/system)
install(FILES rigcal.sysusers DESTINATION lib/sysusers.d RENAME rigcal.conf)
install(FILES rigcal.tmpfiles DESTINATION lib/tmpfiles.d RENAME rigcal.conf)
install(FILES 70-rigcal-cameras.rules.example rigcald.conf.example
  DESTINATION ${CMAKE_INSTALL_DOCDIR})
