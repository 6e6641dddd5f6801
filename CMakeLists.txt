cmake_minimum_required(VERSION 3.18)
project(Decouple VERSION 0.1.0 DESCRIPTION "Layered editing of human motion capture" LANGUAGES CXX)

# ---- Options -----------------------------------------------------------------------------------
option(DECOUPLE_BUILD_TRAINING "Build train/ (needs LibTorch); OFF builds the rest with no LibTorch" ON)
option(DECOUPLE_BUILD_TESTS "Build the GoogleTest suites in tests/" ON)
option(DECOUPLE_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(DECOUPLE_BUILD_PYTHON "Build the Python module decouple (pybind11, the system python3)" ON)
option(DECOUPLE_CHECK_HEADERS "With the tests, compile every public header on its own (decouple_header_check)" ON)
option(DECOUPLE_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(DECOUPLE_NATIVE "Compile for this machine's CPU (-march=native): the runtime's matrix products use its widest vector units" ON)
set(DECOUPLE_SANITIZE "" CACHE STRING
    "Sanitizers for every project target: 'address,undefined' (ASan + UBSan) or 'thread' (TSan); empty for none")
set_property(CACHE DECOUPLE_SANITIZE PROPERTY STRINGS "" "address,undefined" "thread")
option(DECOUPLE_BUILD_FUZZERS "Build the libFuzzer targets in tests/fuzz (clang only; with ASan + UBSan, coverage in every library)" OFF)
if(NOT DECOUPLE_SANITIZE MATCHES "^(|address,undefined|address|undefined|thread)$")
  message(FATAL_ERROR "DECOUPLE_SANITIZE must be empty, 'address,undefined' or 'thread', not '${DECOUPLE_SANITIZE}'")
endif()
if(DECOUPLE_BUILD_FUZZERS)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "DECOUPLE_BUILD_FUZZERS needs clang (CXX=clang++); scripts/fuzz.sh configures it")
  endif()
  set(DECOUPLE_SANITIZE "address,undefined")
endif()

# Real motion capture for tests and experiments; never copied into the tree.
set(_decouple_default_data "")
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/../shared/mocap")
  get_filename_component(_decouple_default_data "${CMAKE_CURRENT_SOURCE_DIR}/../shared/mocap" ABSOLUTE)
endif()
set(DECOUPLE_DATA_DIR "${_decouple_default_data}" CACHE PATH
    "Folder of real BVH clips (default ../shared/mocap when it exists); the environment variable of the same name overrides it at run time")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# ---- Shared per-target settings ----------------------------------------------------------------
# Every project target links this; nothing is set globally, so Torch's or anyone's flags stay put.
add_library(decouple_settings INTERFACE)
target_compile_features(decouple_settings INTERFACE cxx_std_17)
target_compile_options(decouple_settings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wshadow -Wnon-virtual-dtor>
  $<$<AND:$<BOOL:${DECOUPLE_WARNINGS_AS_ERRORS}>,$<CXX_COMPILER_ID:GNU,Clang>>:-Werror>
  # Every project target gets the same flags: Eigen's alignment depends on them, so mixing would
  # break the one-definition rule. With AVX-512 Eigen's matrix products use it; runtime/kernels
  # chooses its own vector unit at run time, so a portable build runs them too.
  # -mtune=generic: Debian 12's GCC 12.2 miscompiles with the tuning -march=native picks on Intel
  # server CPUs (skylake to sapphirerapids tunings): in `for (a...) s + (a == 0 ? "x" : a == 1 ? "y"
  # : "z")` a cmov reads the flags of a later inc, so the feature names came out x, z, z. The
  # instruction set (what the speed needs) stays native; only the scheduling model is generic.
  # FeatureSettings.NamesAndDimensionFollowTheSwitches keeps that loop as a regression test.
  $<$<AND:$<BOOL:${DECOUPLE_NATIVE}>,$<CXX_COMPILER_ID:GNU,Clang>>:-march=native -mtune=generic>
  # GCC 12's false "may be used uninitialized" inside its own AVX-512 intrinsic headers, muted for
  # those headers' lines only (cmake/gcc12_avx512_intrinsics.h says how).
  $<$<AND:$<BOOL:${DECOUPLE_NATIVE}>,$<CXX_COMPILER_ID:GNU>,$<VERSION_LESS:$<CXX_COMPILER_VERSION>,13>>:SHELL:-include ${CMAKE_CURRENT_SOURCE_DIR}/cmake/gcc12_avx512_intrinsics.h>)
# Sanitizers go on every target alike (mixing instrumented and plain code of one library hides
# errors); UBSan findings stop the program so a test fails instead of printing and going on.
if(DECOUPLE_SANITIZE)
  target_compile_options(decouple_settings INTERFACE -fsanitize=${DECOUPLE_SANITIZE} -fno-omit-frame-pointer)
  target_link_options(decouple_settings INTERFACE -fsanitize=${DECOUPLE_SANITIZE})
  if(DECOUPLE_SANITIZE MATCHES "undefined")
    target_compile_options(decouple_settings INTERFACE -fno-sanitize-recover=undefined)
  endif()
  if(DECOUPLE_BUILD_FUZZERS)
    target_compile_options(decouple_settings INTERFACE -fsanitize=fuzzer-no-link)
  endif()
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(TinyGLTF REQUIRED)  # glTF 2.0 (src/formats; Debian: libtinygltf-dev)
find_package(assimp 5 REQUIRED)  # FBX in (src/formats; Debian: libassimp-dev)

include(cmake/layers.cmake)
add_subdirectory(src)
add_subdirectory(infer)
if(DECOUPLE_BUILD_PYTHON)  # the Blender add-on carries the Python module
  add_subdirectory(blender)
endif()
if(DECOUPLE_BUILD_TRAINING)
  find_package(Torch REQUIRED)
  # Gloo itself (libgloo-dev, which LibTorch's c10d is built on): the mini-batch sums run on its
  # ring directly, on pairs the training thread polls (train/distributed.cpp).
  find_package(Gloo REQUIRED)
  add_subdirectory(train)
endif()
if(DECOUPLE_BUILD_TESTS OR DECOUPLE_BUILD_BENCHMARKS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DECOUPLE_BUILD_FUZZERS)
  add_subdirectory(tests/fuzz)
endif()

# ---- Summary -----------------------------------------------------------------------------------
message(STATUS "")
message(STATUS "Decouple ${PROJECT_VERSION} configuration")
message(STATUS "  build type                  ${CMAKE_BUILD_TYPE}")
message(STATUS "  compiler                    ${CMAKE_CXX_COMPILER_ID} ${CMAKE_CXX_COMPILER_VERSION}")
message(STATUS "  DECOUPLE_BUILD_TRAINING     ${DECOUPLE_BUILD_TRAINING}")
if(DECOUPLE_BUILD_TRAINING)
  message(STATUS "    LibTorch                  ${Torch_VERSION} (${TORCH_LIBRARIES})")
endif()
message(STATUS "  DECOUPLE_BUILD_TESTS        ${DECOUPLE_BUILD_TESTS}")
message(STATUS "  DECOUPLE_BUILD_BENCHMARKS   ${DECOUPLE_BUILD_BENCHMARKS}")
message(STATUS "  DECOUPLE_BUILD_PYTHON       ${DECOUPLE_BUILD_PYTHON}")
message(STATUS "  DECOUPLE_CHECK_HEADERS      ${DECOUPLE_CHECK_HEADERS}")
message(STATUS "  DECOUPLE_WARNINGS_AS_ERRORS ${DECOUPLE_WARNINGS_AS_ERRORS}")
message(STATUS "  DECOUPLE_NATIVE             ${DECOUPLE_NATIVE}")
message(STATUS "  DECOUPLE_SANITIZE           ${DECOUPLE_SANITIZE}")
message(STATUS "  DECOUPLE_BUILD_FUZZERS      ${DECOUPLE_BUILD_FUZZERS}")
if(DECOUPLE_DATA_DIR)
  message(STATUS "  DECOUPLE_DATA_DIR           ${DECOUPLE_DATA_DIR}")
else()
  message(STATUS "  DECOUPLE_DATA_DIR           (none: tests on real clips will report it)")
endif()
message(STATUS "  Eigen                       ${Eigen3_VERSION}")
message(STATUS "")
