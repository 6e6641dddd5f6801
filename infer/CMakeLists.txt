# The inference side: Eigen only, never LibTorch. The runtime library (model file, network,
# decoupler) is what deployment links; the `decouple` command line adds the editing tools.
add_library(decouple_runtime STATIC
  runtime/decoupler.cpp
  runtime/live_decoupler.cpp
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
  cli/view_command.cpp
)
set_target_properties(decouple PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_include_directories(decouple PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(decouple PRIVATE decouple_runtime decouple_render decouple_data CLI11::CLI11 decouple_settings)

# The web viewer: its files and three.js (from the committed package-lock.json) in the build tree.
set(DECOUPLE_VIEWER_BUILD_DIR ${PROJECT_BINARY_DIR}/viewer)
target_compile_definitions(decouple PRIVATE DECOUPLE_VIEWER_DIR="${DECOUPLE_VIEWER_BUILD_DIR}")
find_program(DECOUPLE_NPM npm)
if(DECOUPLE_NPM)
  set(_viewer_files index.html viewer.js package.json package-lock.json)
  set(_viewer_outputs "")
  foreach(f ${_viewer_files})
    list(APPEND _viewer_outputs ${DECOUPLE_VIEWER_BUILD_DIR}/${f})
  endforeach()
  add_custom_command(
    OUTPUT ${DECOUPLE_VIEWER_BUILD_DIR}/node_modules/three/build/three.module.js ${_viewer_outputs}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${DECOUPLE_VIEWER_BUILD_DIR}
    COMMAND ${CMAKE_COMMAND} -E copy ${_viewer_files} ${DECOUPLE_VIEWER_BUILD_DIR}
    COMMAND ${DECOUPLE_NPM} ci --prefix ${DECOUPLE_VIEWER_BUILD_DIR} --no-audit --no-fund --loglevel=error
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/viewer
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/viewer/package-lock.json ${CMAKE_CURRENT_SOURCE_DIR}/viewer/index.html
            ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer.js
    COMMENT "Building the web viewer (npm ci)")
  add_custom_target(viewer ALL DEPENDS ${DECOUPLE_VIEWER_BUILD_DIR}/node_modules/three/build/three.module.js)
endif()
