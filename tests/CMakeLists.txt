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
    LIBRARIES decouple_motion decouple_synth)
  decouple_add_test(features_tests SOURCES features_test.cpp LIBRARIES decouple_features decouple_synth)
  decouple_add_test(data_tests SOURCES data_test.cpp settings_test.cpp LIBRARIES decouple_data)
  target_compile_definitions(data_tests PRIVATE DECOUPLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  decouple_add_test(infer_tests SOURCES infer_test.cpp LIBRARIES decouple_runtime decouple_synth)
  decouple_add_test(render_tests SOURCES render_test.cpp LIBRARIES decouple_render decouple_synth PkgConfig::CAIRO)
  target_compile_definitions(infer_tests PRIVATE DECOUPLE_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  # Live streams in threads on one model (CI also runs it under ThreadSanitizer).
  decouple_add_test(concurrency_tests SOURCES concurrency_test.cpp LIBRARIES decouple_runtime decouple_synth Threads::Threads)
  target_compile_definitions(concurrency_tests PRIVATE DECOUPLE_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data")
  if(DECOUPLE_BUILD_TRAINING)
    decouple_add_test(train_tests SOURCES runtime_info_test.cpp train_test.cpp LIBRARIES decouple_train)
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
  # The command line end to end (exit codes, one-line errors, files written).
  add_test(NAME cli.decouple COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh ${PROJECT_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
  set_tests_properties(cli.decouple PROPERTIES TIMEOUT 300)
endif()

if(DECOUPLE_BUILD_BENCHMARKS AND DECOUPLE_BUILD_TRAINING)
  # The Eigen runtime against LibTorch's forward of the same networks.
  add_executable(runtime_bench bench/runtime_bench.cpp)
  target_link_libraries(runtime_bench PRIVATE decouple_train benchmark::benchmark decouple_settings)
  set_target_properties(runtime_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
endif()

# The web viewer in headless Chromium (Debian's chromium; playwright-core from the viewer's lockfile).
find_program(DECOUPLE_CHROMIUM chromium)
find_program(DECOUPLE_NODE node)
if(DECOUPLE_BUILD_TESTS AND DECOUPLE_NPM AND DECOUPLE_NODE AND DECOUPLE_CHROMIUM)
  add_test(NAME viewer.browser COMMAND ${DECOUPLE_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/viewer_test.mjs ${PROJECT_BINARY_DIR}/bin
                                       ${PROJECT_BINARY_DIR}/viewer ${PROJECT_BINARY_DIR})
  set_tests_properties(viewer.browser PROPERTIES TIMEOUT 180)
elseif(DECOUPLE_BUILD_TESTS AND DEFINED ENV{CI})
  message(FATAL_ERROR "CI needs node, npm and chromium for the viewer's browser test (scripts/setup.sh installs them)")
endif()
