add_test(NAME rigcald_kill_nine_during_writes
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/kill_test.sh $<TARGET_FILE:rigcald>)
set_tests_properties(rigcald_kill_nine_during_writes PROPERTIES TIMEOUT 300)
