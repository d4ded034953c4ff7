add_subdirectory(model)
add_subdirectory(field)
add_subdirectory(target)
add_subdirectory(sim)
