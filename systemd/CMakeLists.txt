# rigcald.service for installation (ExecStart = the installed binary) and a
# copy for the tests whose ExecStart is the rigcald just built.
include(GNUInstallDirs)
set(RIGCALD_PATH ${CMAKE_INSTALL_FULL_BINDIR}/rigcald)
configure_file(rigcald.service.in ${CMAKE_CURRENT_BINARY_DIR}/rigcald.service @ONLY)
set(RIGCALD_PATH "$<TARGET_FILE:rigcald>")
configure_file(rigcald.service.in ${CMAKE_CURRENT_BINARY_DIR}/rigcald.service.test.in @ONLY)
file(GENERATE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/test/rigcald.service
  INPUT ${CMAKE_CURRENT_BINARY_DIR}/rigcald.service.test.in)

install(TARGETS rigcald)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/rigcald.service DESTINATION lib/systemd/system)
install(FILES rigcal.sysusers DESTINATION lib/sysusers.d RENAME rigcal.conf)
install(FILES rigcal.tmpfiles DESTINATION lib/tmpfiles.d RENAME rigcal.conf)
install(FILES 70-rigcal-cameras.rules.example DESTINATION ${CMAKE_INSTALL_DOCDIR})
