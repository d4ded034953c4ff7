# SPDX-License-Identifier: Apache-2.0
# cmake -P SplitDebugInfo.cmake: splits one built executable into the
# stripped program that is installed and its debug information, the way
# Debian's dh_strip does (objcopy --only-keep-debug, then strip, then a
# .gnu_debuglink to the debug file).
#
#   -DINPUT=built executable       -DSTRIPPED=stripped copy to install
#   -DDEBUG_ROOT=folder that receives .build-id/NN/REST.debug (emptied first)
#   -DOBJCOPY=objcopy -DREADELF=readelf
#
# The debug file is named by the executable's GNU build id, so gdb and
# debuginfod find it under <debug-file-directory>/.build-id/ (/usr/lib/debug
# for a /usr installation) wherever the program itself is installed.
foreach(var INPUT STRIPPED DEBUG_ROOT OBJCOPY READELF)
  if(NOT ${var})
    message(FATAL_ERROR "SplitDebugInfo.cmake: -D${var}= is required")
  endif()
endforeach()

execute_process(COMMAND ${READELF} -n ${INPUT} OUTPUT_VARIABLE notes RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${INPUT}: readelf -n failed (${rc})")
endif()
if(NOT notes MATCHES "Build ID: ([0-9a-f][0-9a-f])([0-9a-f]+)")
  message(FATAL_ERROR "${INPUT}: has no GNU build id (link with -Wl,--build-id)")
endif()
set(debug_file ${DEBUG_ROOT}/.build-id/${CMAKE_MATCH_1}/${CMAKE_MATCH_2}.debug)

file(REMOVE_RECURSE ${DEBUG_ROOT})
get_filename_component(debug_dir ${debug_file} DIRECTORY)
file(MAKE_DIRECTORY ${debug_dir})
get_filename_component(stripped_dir ${STRIPPED} DIRECTORY)
file(MAKE_DIRECTORY ${stripped_dir})

execute_process(COMMAND ${OBJCOPY} --only-keep-debug --compress-debug-sections ${INPUT} ${debug_file}
                RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "${INPUT}: objcopy --only-keep-debug failed (${rc})")
endif()
file(CHMOD ${debug_file} PERMISSIONS OWNER_READ OWNER_WRITE GROUP_READ WORLD_READ)
# Written beside and renamed, so an interrupted split never leaves a
# half-written program to install.
execute_process(
  COMMAND ${OBJCOPY} --strip-debug --strip-unneeded --remove-section=.comment
          --add-gnu-debuglink=${debug_file} ${INPUT} ${STRIPPED}.part
  RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  file(REMOVE ${STRIPPED}.part)
  message(FATAL_ERROR "${INPUT}: objcopy --strip-debug failed (${rc})")
endif()
file(RENAME ${STRIPPED}.part ${STRIPPED})
