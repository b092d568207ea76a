include(GoogleTest)
add_subdirectory(dataset)
