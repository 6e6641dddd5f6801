# The only folder that includes LibTorch. <torch/torch.h> costs about 30 s per file to compile
# here, so the files that include it share one precompiled header (built once); data_parts.cpp,
# run_record.cpp, study_runs.cpp, sweep.cpp and cross_validation.cpp do not need it.
decouple_library(train FOLDER ${CMAKE_CURRENT_SOURCE_DIR}
  SOURCES checkpoint.cpp data_parts.cpp distributed.cpp epoch_runner.cpp export.cpp modules.cpp optimizers.cpp run_record.cpp runtime_info.cpp
          launcher.cpp run_lock.cpp style_classifier.cpp study_runs.cpp sweep.cpp cross_validation.cpp trainer.cpp
  DEPENDS data runtime config
  PUBLIC_LIBRARIES torch
  LIBRARIES ${CMAKE_DL_LIBS} nlohmann_json::nlohmann_json gloo)
target_include_directories(decouple_train PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_precompile_headers(decouple_train PRIVATE <torch/torch.h>)
set_source_files_properties(data_parts.cpp launcher.cpp run_lock.cpp run_record.cpp study_runs.cpp sweep.cpp cross_validation.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON)

add_executable(decouple-train main.cpp)
set_target_properties(decouple-train PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_link_libraries(decouple-train PRIVATE decouple_train CLI11::CLI11 decouple_settings)
