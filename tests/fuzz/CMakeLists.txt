# Coverage-guided fuzz targets (clang's libFuzzer with AddressSanitizer and UBSan). Configured only
# with -DDECOUPLE_BUILD_FUZZERS=ON and clang as the compiler; scripts/fuzz.sh does both.
# Each target links only the library it exercises.
function(decouple_add_fuzzer name library)
  add_executable(${name} ${name}.cpp)
  target_link_libraries(${name} PRIVATE ${library} decouple_settings)
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
endfunction()

decouple_add_fuzzer(fuzz_bvh decouple_motion)
decouple_add_fuzzer(fuzz_bvh_stream decouple_motion)
decouple_add_fuzzer(fuzz_asf_amc decouple_motion)
decouple_add_fuzzer(fuzz_gltf decouple_formats)
decouple_add_fuzzer(fuzz_model decouple_runtime)
decouple_add_fuzzer(fuzz_config decouple_data)
decouple_add_fuzzer(fuzz_user_files decouple_files)
