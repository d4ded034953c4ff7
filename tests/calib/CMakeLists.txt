add_subdirectory(model)
add_subdirectory(field)
add_subdirectory(sim)
add_subdirectory(epoch)
