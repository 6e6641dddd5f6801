# The inference side: Eigen only, never LibTorch. The runtime library (model file, network,
# decoupler) is what deployment links; the `decouple` command line adds the editing tools.
add_library(decouple_runtime STATIC
  runtime/decoupler.cpp
  runtime/model_file.cpp
  runtime/network.cpp
)
target_include_directories(decouple_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(decouple_runtime PUBLIC decouple_features PRIVATE decouple_settings)

# Pictures of clips (cairo).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET GLOBAL cairo)
add_library(decouple_render STATIC render/renderer.cpp)
target_include_directories(decouple_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(decouple_render PUBLIC decouple_motion PRIVATE PkgConfig::CAIRO decouple_settings)

add_executable(decouple
  cli/main.cpp
  cli/commands.cpp
  cli/edit_commands.cpp
)
set_target_properties(decouple PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_include_directories(decouple PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(decouple PRIVATE decouple_runtime decouple_render decouple_data CLI11::CLI11 decouple_settings)
