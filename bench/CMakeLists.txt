# SPDX-License-Identifier: Apache-2.0

add_subdirectory(sim)
add_subdirectory(capture)
add_subdirectory(decode)
add_subdirectory(adjust)
add_subdirectory(engine)
