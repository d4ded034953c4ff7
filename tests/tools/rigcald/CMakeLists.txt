# SPDX-License-Identifier: Apache-2.0
# 20 kills; 8 under the sanitizers, whose every start takes several seconds
# (the test is about the store's renames, which each run exercises alike).
if(RIGCAL_SANITIZE)
  set(RIGCAL_KILL_RUNS 8)
else()
  set(RIGCAL_KILL_RUNS 20)
endif()
add_test(NAME rigcald_kill_nine_during_writes
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/kill_test.sh $<TARGET_FILE:rigcald> ${RIGCAL_KILL_RUNS})
set_tests_properties(rigcald_kill_nine_during_writes PROPERTIES TIMEOUT 300 COST 50)

add_test(NAME rigcald_sigterm_at_any_moment
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sigterm_test.sh $<TARGET_FILE:rigcald>)
set_tests_properties(rigcald_sigterm_at_any_moment PROPERTIES TIMEOUT 300 COST 20)

# The power cut: rigcald in a qemu guest on an ext4 disk, the guest killed
# dead 20 times at random moments (powercut/powercut_test.sh). Skipped (77)
# where qemu, busybox-static or the kernel package cannot be had.
add_executable(powercut_epoch_check powercut/epoch_check.cpp)
target_link_libraries(powercut_epoch_check PRIVATE rigcal_util nlohmann_json::nlohmann_json
  libjpeg-turbo::turbojpeg)
rigcal_target_defaults(powercut_epoch_check)
# Not sanitized: it is preloaded into rigcald, whose own runtime comes first.
add_library(skip_directory_fsync MODULE powercut/skip_directory_fsync.cpp)
target_link_libraries(skip_directory_fsync PRIVATE ${CMAKE_DL_LIBS})
# Under the sanitizers each boot of the guest takes several times longer, so
# that build cuts fewer times to keep CI's time bounded.
if(RIGCAL_SANITIZE)
  set(RIGCAL_POWERCUT_CUTS 2 CACHE STRING "power cuts in rigcald_power_cut_qemu")
else()
  set(RIGCAL_POWERCUT_CUTS 20 CACHE STRING "power cuts in rigcald_power_cut_qemu")
endif()
set(RIGCAL_POWERCUT_CACHE "${CMAKE_BINARY_DIR}/powercut-kernel" CACHE PATH
    "where the power-cut test keeps Debian's kernel")
add_test(NAME rigcald_power_cut_qemu
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/powercut/powercut_test.sh $<TARGET_FILE:rigcald>
          $<TARGET_FILE:powercut_epoch_check> $<TARGET_FILE:skip_directory_fsync>
          ${RIGCAL_POWERCUT_CACHE} --cuts ${RIGCAL_POWERCUT_CUTS})
# COST (here and on the other long tests): a fresh build dir has no timings,
# and ctest starts the costliest tests first, so the guests never start last.
set_tests_properties(rigcald_power_cut_qemu PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200
  COST 1000)
