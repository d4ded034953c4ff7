add_subdirectory(rigcald)
add_subdirectory(rigcal)
