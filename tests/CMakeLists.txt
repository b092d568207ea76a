include(GoogleTest)
add_subdirectory(dataset)
add_subdirectory(tools)
