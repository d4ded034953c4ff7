# Tests mirror the source tree.
add_subdirectory(util)
add_subdirectory(image)
add_subdirectory(calib)
add_subdirectory(capture)
add_subdirectory(tools)
add_subdirectory(systemd)
