# The inference side: Eigen only, never LibTorch. For now the `decouple` command line.
add_executable(decouple
  cli/main.cpp
  cli/commands.cpp
)
set_target_properties(decouple PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_include_directories(decouple PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(decouple PRIVATE decouple_data CLI11::CLI11 decouple_settings)
