# The only folder that includes LibTorch. Keep <torch/torch.h> to few .cpp files (modules.cpp,
# optimizers.cpp, trainer.cpp, runtime_info.cpp): each costs about 30 s to compile here.
add_library(decouple_train STATIC
  experiment.cpp
  modules.cpp
  optimizers.cpp
  runtime_info.cpp
  trainer.cpp
)
target_include_directories(decouple_train PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(decouple_train PUBLIC decouple_data decouple_runtime torch PRIVATE ${CMAKE_DL_LIBS} decouple_settings)

add_executable(decouple-train main.cpp)
set_target_properties(decouple-train PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
target_link_libraries(decouple-train PRIVATE decouple_train CLI11::CLI11 decouple_settings)
