include(GoogleTest)
find_package(GTest REQUIRED)
find_package(Threads REQUIRED)

# decouple_add_test(NAME SOURCES ... LIBRARIES ...): one GoogleTest executable, registered with
# CTest test by test. Tests find real clips through DECOUPLE_DATA_DIR (environment first, then the
# configured default compiled in).
function(decouple_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBRARIES" ${ARGN})
  add_executable(${name} ${ARG_SOURCES} test_support.cpp)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${ARG_LIBRARIES} GTest::gtest GTest::gtest_main decouple_settings)
  target_compile_definitions(${name} PRIVATE DECOUPLE_DEFAULT_DATA_DIR="${DECOUPLE_DATA_DIR}")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 120 PROPERTIES TIMEOUT 600)
endfunction()

if(DECOUPLE_BUILD_TESTS)
  decouple_add_test(motion_tests
    SOURCES
      quaternion_test.cpp
      skeleton_test.cpp
      bvh_reader_test.cpp
      bvh_writer_test.cpp
      file_io_test.cpp
      kinematics_test.cpp
      resample_test.cpp
      real_clips_test.cpp
      synth_test.cpp
      asf_amc_test.cpp
      joint_map_test.cpp
      mirror_test.cpp
    LIBRARIES decouple_motion decouple_synth)
  decouple_add_test(formats_tests SOURCES gltf_test.cpp LIBRARIES decouple_formats TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)
  decouple_add_test(features_tests SOURCES features_test.cpp metrics_test.cpp LIBRARIES decouple_features decouple_metrics decouple_synth)
  decouple_add_test(data_tests SOURCES data_test.cpp settings_test.cpp LIBRARIES decouple_data)
  target_compile_definitions(data_tests PRIVATE DECOUPLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  decouple_add_test(infer_tests SOURCES infer_test.cpp body_parts_test.cpp foot_fix_test.cpp retarget_test.cpp take_split_test.cpp pipeline_test.cpp LIBRARIES decouple_runtime decouple_files decouple_synth)
  decouple_add_test(render_tests SOURCES render_test.cpp LIBRARIES decouple_render decouple_synth PkgConfig::CAIRO)
  target_compile_definitions(infer_tests PRIVATE DECOUPLE_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data" DECOUPLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # Live streams in threads on one model (CI also runs it under ThreadSanitizer).
  decouple_add_test(concurrency_tests SOURCES concurrency_test.cpp LIBRARIES decouple_runtime decouple_synth Threads::Threads)
  target_compile_definitions(concurrency_tests PRIVATE DECOUPLE_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  if(DECOUPLE_BUILD_TRAINING)
    decouple_add_test(train_tests SOURCES runtime_info_test.cpp train_test.cpp LIBRARIES decouple_train nlohmann_json::nlohmann_json)
    target_compile_definitions(train_tests PRIVATE DECOUPLE_TRAIN_BIN="$<TARGET_FILE:decouple-train>")
    add_dependencies(train_tests decouple-train)
  endif()
endif()

if(DECOUPLE_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_executable(bvh_bench bench/bvh_bench.cpp)
  target_link_libraries(bvh_bench PRIVATE decouple_motion benchmark::benchmark decouple_settings)
  target_compile_definitions(bvh_bench PRIVATE DECOUPLE_DEFAULT_DATA_DIR="${DECOUPLE_DATA_DIR}")
  set_target_properties(bvh_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endif()

if(DECOUPLE_BUILD_TESTS)
  # The layering of cmake/layers.cmake: the tree follows it, and a break of it is refused.
  set(_layers ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake)
  foreach(layer core motion synth features decoupling metrics config data)
    add_test(NAME layers.${layer} COMMAND ${CMAKE_COMMAND} -DLAYER=${layer} -DFOLDER=${PROJECT_SOURCE_DIR}/src/${layer} -P ${_layers})
  endforeach()
  foreach(layer runtime render cli)
    add_test(NAME layers.${layer} COMMAND ${CMAKE_COMMAND} -DLAYER=${layer} -DFOLDER=${PROJECT_SOURCE_DIR}/infer/${layer} -P ${_layers})
  endforeach()
  add_test(NAME layers.refuse-include
           COMMAND ${CMAKE_COMMAND} -DLAYER=runtime -DFOLDER=${CMAKE_CURRENT_SOURCE_DIR}/layers/runtime_includes_synth -P ${_layers})
  set_tests_properties(layers.refuse-include PROPERTIES WILL_FAIL ON)
  add_test(NAME layers.refuse-include-message
           COMMAND ${CMAKE_COMMAND} -DLAYER=runtime -DFOLDER=${CMAKE_CURRENT_SOURCE_DIR}/layers/runtime_includes_synth -P ${_layers})
  # CMake wraps its messages at word boundaries where the path length puts them.
  set_tests_properties(layers.refuse-include-message PROPERTIES
                       PASS_REGULAR_EXPRESSION "uses_the_corpus.cpp:[ \n]+error:[ \n]+the[ \n]+runtime[ \n]+layer[ \n]+may[ \n]+not[ \n]+include[ \n]+\"synth/")
  add_test(NAME layers.refuse-depends COMMAND ${CMAKE_COMMAND} -DLAYER=runtime "-DDEPENDS=features;synth" -P ${_layers})
  set_tests_properties(layers.refuse-depends PROPERTIES PASS_REGULAR_EXPRESSION
                       "decouple_runtime:[ \n]+error:[ \n]+may[ \n]+not[ \n]+depend[ \n]+on[ \n]+decouple_synth")

  # Every public header compiles on its own (design.md example 14): one generated .cpp each. A
  # compile-only check, the same in every configuration, so CI's sanitizer build leaves it to the
  # main build (DECOUPLE_CHECK_HEADERS=OFF; about 100 s of a 2-core build).
  if(DECOUPLE_CHECK_HEADERS)
    set(_headers "")
    foreach(folder src/core src/motion src/synth src/features src/decoupling src/metrics src/config src/data infer/runtime infer/render infer/cli)
      file(GLOB _found RELATIVE ${PROJECT_SOURCE_DIR} CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${folder}/*.h)
      list(APPEND _headers ${_found})
    endforeach()
    # train/'s headers without LibTorch (those with it cost 30 s each and are compiled by their .cpp).
    list(APPEND _headers train/data_parts.h train/run_record.h train/trainer.h train/runtime_info.h train/run_lock.h train/train_error.h train/launcher.h)
    set(_header_sources "")
    foreach(header ${_headers})
      string(MAKE_C_IDENTIFIER ${header} _name)
      set(_source ${CMAKE_CURRENT_BINARY_DIR}/header_check/${_name}.cpp)
      file(CONFIGURE OUTPUT ${_source} CONTENT "#include \"${PROJECT_SOURCE_DIR}/${header}\"\n#include \"${PROJECT_SOURCE_DIR}/${header}\"  // and include guards\n")
      list(APPEND _header_sources ${_source})
    endforeach()
    add_library(decouple_header_check OBJECT ${_header_sources})
    target_include_directories(decouple_header_check PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/infer ${PROJECT_SOURCE_DIR}/train)
    target_link_libraries(decouple_header_check PRIVATE Eigen3::Eigen CLI11::CLI11 decouple_settings)
  endif()

  # One owner of the message format (design.md example 16): only src/core/result.cpp writes
  # ": error: "; everything else calls error_at() or located().
  add_test(NAME messages.one-builder
           COMMAND bash -c "test -d src/core && test -d infer/runtime && test -d train && ! grep -rn --include=*.cpp --include=*.h ': error: ' src infer train | grep -v '^src/core/result' | grep -v '^[^:]*:[0-9]*: *//'"
           WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

  # The tree follows .clang-format (scripts/format.sh applies it).
  find_program(DECOUPLE_CLANG_FORMAT clang-format)
  find_program(DECOUPLE_GIT git)
  if(DECOUPLE_CLANG_FORMAT AND DECOUPLE_GIT AND EXISTS ${PROJECT_SOURCE_DIR}/.git)
    add_test(NAME format.check COMMAND ${CMAKE_COMMAND} -E env CLANG_FORMAT=${DECOUPLE_CLANG_FORMAT} bash
                                       ${PROJECT_SOURCE_DIR}/scripts/format.sh --check)
  elseif(DEFINED ENV{CI})
    message(FATAL_ERROR "CI needs clang-format, git and a git checkout for the format.check test (scripts/setup.sh installs clang-format)")
  endif()

  # The command line end to end (exit codes, one-line errors, files written).
  add_test(NAME cli.decouple COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR}
                                     "${DECOUPLE_DATA_DIR}")
  set_tests_properties(cli.decouple PROPERTIES TIMEOUT 300)

  # The Python module against the command line (pytest, the system python3 the module is built for).
  if(DECOUPLE_BUILD_PYTHON)
    add_test(NAME python.pytest COMMAND ${DECOUPLE_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python)
    set_tests_properties(python.pytest PROPERTIES TIMEOUT 300 ENVIRONMENT
      "PYTHONPATH=${PROJECT_BINARY_DIR}/python;DECOUPLE_BIN=${PROJECT_BINARY_DIR}/bin/decouple;DECOUPLE_SOURCE_DIR=${PROJECT_SOURCE_DIR};DECOUPLE_DEFAULT_DATA_DIR=${DECOUPLE_DATA_DIR}")
    # Debian's Blender runs the system python3: the module imports there too.
    find_program(DECOUPLE_BLENDER blender)
    if(DECOUPLE_BLENDER)
      add_test(NAME python.blender-import
               COMMAND ${DECOUPLE_BLENDER} -b --factory-startup --python-exit-code 1 --python-expr
                       "import decouple; m = decouple.load_model('${PROJECT_SOURCE_DIR}/models/cmu-neutral-300.dcm'); print('decouple in Blender:', m.precision, len(m.joint_names), 'joints')")
      set_tests_properties(python.blender-import PROPERTIES TIMEOUT 120 ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python"
                           PASS_REGULAR_EXPRESSION "decouple in Blender: float32 31 joints")
      # The add-on against the command line (CMU and Bandai clips imported as armatures), and its
      # zip installed from Blender's preferences into an empty scripts folder.
      add_test(NAME blender.addon
               COMMAND ${DECOUPLE_BLENDER} -b --factory-startup --python-exit-code 1 --python ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_addon.py
                       -- ${PROJECT_BINARY_DIR}/bin/decouple "${DECOUPLE_DATA_DIR}" ${CMAKE_CURRENT_BINARY_DIR}/blender-addon)
      set_tests_properties(blender.addon PROPERTIES TIMEOUT 600 ENVIRONMENT "PYTHONPATH=${PROJECT_BINARY_DIR}/python"
                           PASS_REGULAR_EXPRESSION "blender add-on: all checks passed")
      # glTF and FBX from Blender's own exporters read back, and a skinned character split into
      # layers.glb imported back into Blender (issue 28).
      add_test(NAME blender.exports
               COMMAND ${DECOUPLE_BLENDER} -b --factory-startup --python-exit-code 1 --python ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_exports.py
                       -- ${PROJECT_BINARY_DIR}/bin/decouple "${DECOUPLE_DATA_DIR}" ${CMAKE_CURRENT_BINARY_DIR}/blender-exports)
      set_tests_properties(blender.exports PROPERTIES TIMEOUT 300 PASS_REGULAR_EXPRESSION "blender exports: all checks passed")
      set(scripts ${CMAKE_CURRENT_BINARY_DIR}/blender-scripts)
      add_test(NAME blender.install
               COMMAND ${CMAKE_COMMAND} -E env --unset=PYTHONPATH --unset=DECOUPLE_MODEL BLENDER_USER_SCRIPTS=${scripts}
                       ${DECOUPLE_BLENDER} -b --factory-startup --python-exit-code 1 --python ${CMAKE_CURRENT_SOURCE_DIR}/blender/test_install.py
                       -- ${PROJECT_BINARY_DIR}/decouple_layers.zip "${DECOUPLE_DATA_DIR}/neutral/02_01.bvh")
      add_test(NAME blender.install-clean COMMAND ${CMAKE_COMMAND} -E rm -rf ${scripts})
      add_test(NAME blender.install-folder COMMAND ${CMAKE_COMMAND} -E make_directory ${scripts})
      set_tests_properties(blender.install-clean PROPERTIES FIXTURES_SETUP blender_scripts)
      set_tests_properties(blender.install-folder PROPERTIES FIXTURES_SETUP blender_scripts DEPENDS blender.install-clean)
      set_tests_properties(blender.install PROPERTIES TIMEOUT 120 FIXTURES_REQUIRED blender_scripts
                           PASS_REGULAR_EXPRESSION "blender add-on zip: all checks passed")
    elseif(DEFINED ENV{CI})
      message(FATAL_ERROR "CI needs Debian's blender for the Python module's Blender test (scripts/setup.sh installs it)")
    endif()
  endif()
endif()

if(DECOUPLE_BUILD_BENCHMARKS AND DECOUPLE_BUILD_TRAINING)
  # The Eigen runtime against LibTorch's forward of the same networks.
  add_executable(runtime_bench bench/runtime_bench.cpp)
  target_link_libraries(runtime_bench PRIVATE decouple_train benchmark::benchmark decouple_settings)
  set_target_properties(runtime_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
  # Training loops against the same loops in PyTorch's Python (tests/bench/train_epoch.py), in one
  # run. It shares train/'s precompiled <torch/torch.h>.
  add_executable(train_bench bench/train_bench.cpp)
  target_link_libraries(train_bench PRIVATE decouple_train benchmark::benchmark decouple_settings nlohmann_json::nlohmann_json)
  target_compile_definitions(train_bench PRIVATE DECOUPLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_precompile_headers(train_bench REUSE_FROM decouple_train)
  set_target_properties(train_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endif()

# The web viewer in headless Chromium (Debian's chromium; playwright-core from the viewer's lockfile).
find_program(DECOUPLE_CHROMIUM chromium)
find_program(DECOUPLE_NODE node)
if(DECOUPLE_BUILD_TESTS AND DECOUPLE_NPM AND DECOUPLE_NODE AND DECOUPLE_CHROMIUM)
  add_test(NAME viewer.browser COMMAND ${DECOUPLE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/viewer_test.mjs ${PROJECT_BINARY_DIR}/bin
                                       ${PROJECT_BINARY_DIR}/viewer ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR}
                                       ${CMAKE_CURRENT_BINARY_DIR}/blender-exports/character-split/layers.glb)
  set_tests_properties(viewer.browser PROPERTIES TIMEOUT 180)
  if(TEST blender.exports)
    set_tests_properties(viewer.browser PROPERTIES DEPENDS blender.exports)  # it leaves the character's layers.glb
  endif()
elseif(DECOUPLE_BUILD_TESTS AND DEFINED ENV{CI})
  message(FATAL_ERROR "CI needs node, npm and chromium for the viewer's browser test (scripts/setup.sh installs them)")
endif()
