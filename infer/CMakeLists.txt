# The inference side: Eigen only, never LibTorch. The runtime library (model file, network,
# decoupler) is what deployment links; the `decouple` command line adds the editing tools.
# Threads: the streaming split writes its layers on a second thread (runtime/take_split.cpp).
find_package(Threads REQUIRED)
decouple_library(runtime
  SOURCES runtime/actor.cpp runtime/actor_constants.cpp runtime/adapt.cpp runtime/clip_split.cpp runtime/decoupler.cpp runtime/edits.cpp runtime/foot_fix.cpp runtime/kernels.cpp runtime/live_decoupler.cpp runtime/live_session.cpp runtime/model_file.cpp runtime/network.cpp runtime/take_split.cpp
  DEPENDS decoupling features motion core
  PUBLIC_LIBRARIES Threads::Threads)
target_include_directories(decouple_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# The user's YAML files for the runtime: joint maps and actor calibrations (command line and Python).
decouple_library(files SOURCES files/user_files.cpp DEPENDS runtime config decoupling features motion core)
target_include_directories(decouple_files PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# Pictures of clips (cairo).
find_package(PkgConfig REQUIRED)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET GLOBAL cairo)
decouple_library(render SOURCES render/activity_map.cpp render/renderer.cpp DEPENDS motion core LIBRARIES PkgConfig::CAIRO)
target_include_directories(decouple_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})

# The command line: every layer but train/.
decouple_check_includes(cli ${CMAKE_CURRENT_SOURCE_DIR}/cli)
add_executable(decouple
  cli/main.cpp
  cli/calibrate_command.cpp
  cli/clip_commands.cpp
  cli/command_support.cpp
  cli/data_commands.cpp
  cli/evaluate_command.cpp
  cli/layer_commands.cpp
  cli/metrics_command.cpp
  cli/stream_command.cpp
  cli/view_command.cpp
)
set_target_properties(decouple PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_include_directories(decouple PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(decouple PRIVATE decouple_files decouple_formats decouple_runtime decouple_metrics decouple_render decouple_data decouple_config decouple_synth CLI11::CLI11 nlohmann_json::nlohmann_json decouple_settings)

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

# The Python module `decouple` (infer/python), for the system python3 and Debian's Blender, which
# runs it: build/python/decouple.cpython-*.so. The static libraries it links are built as
# position-independent code for it.
# An instrumented module cannot load into the uninstrumented interpreter (the sanitizer runtime
# must come first), so sanitizer and fuzzing builds leave it out; its C++ is the runtime those
# builds test.
if(DECOUPLE_BUILD_PYTHON AND (DECOUPLE_SANITIZE OR DECOUPLE_BUILD_FUZZERS))
  message(STATUS "Python module: not built with DECOUPLE_SANITIZE or DECOUPLE_BUILD_FUZZERS")
  set(DECOUPLE_BUILD_PYTHON OFF)
  set(DECOUPLE_BUILD_PYTHON OFF PARENT_SCOPE)
endif()
if(DECOUPLE_BUILD_PYTHON)
  # The system python3 (Debian's, which Blender runs), not another one first on the PATH.
  if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3)
  endif()
  find_package(Python3 3.9 REQUIRED COMPONENTS Interpreter Development)
  find_package(pybind11 2.6 CONFIG REQUIRED)
  set(DECOUPLE_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} CACHE INTERNAL "the python3 the module is built for (its tests run it)")
  decouple_check_includes(python ${CMAKE_CURRENT_SOURCE_DIR}/python)
  pybind11_add_module(decouple_python MODULE NO_EXTRAS python/decouple_module.cpp)
  set_target_properties(decouple_python PROPERTIES OUTPUT_NAME decouple LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
  target_link_libraries(decouple_python PRIVATE decouple_files decouple_runtime decouple_settings)
  foreach(lib core motion features decoupling config runtime files)
    set_property(TARGET decouple_${lib} PROPERTY POSITION_INDEPENDENT_CODE ON)
  endforeach()
  # Where Debian's python3 looks for modules under the install prefix (/usr/local by default).
  set(DECOUPLE_PYTHON_INSTALL_DIR lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages
      CACHE STRING "Where cmake --install puts the Python module, under the prefix")
  install(TARGETS decouple_python LIBRARY DESTINATION ${DECOUPLE_PYTHON_INSTALL_DIR})
endif()
