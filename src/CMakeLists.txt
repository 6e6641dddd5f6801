# Torch-free shared code. Everything here depends on Eigen only.
add_library(decouple_motion STATIC
  core/file_io.cpp
  core/machine.cpp
  core/quaternion.cpp
  decoupling/layers.cpp
  motion/bvh.cpp
  motion/clip.cpp
  motion/kinematics.cpp
  motion/resample.cpp
  motion/rest_pose.cpp
  motion/skeleton.cpp
  synth/actor.cpp
  synth/body_mechanics.cpp
  synth/corpus.cpp
  synth/gestures.cpp
)
target_include_directories(decouple_motion PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(decouple_motion PUBLIC Eigen3::Eigen PRIVATE decouple_settings)
target_compile_features(decouple_motion PUBLIC cxx_std_17)

# Dynamics features and pose vectors: shared by training and the real-time runtime.
add_library(decouple_features STATIC
  features/clip_features.cpp
  features/feature_extractor.cpp
)
target_include_directories(decouple_features PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(decouple_features PUBLIC decouple_motion PRIVATE decouple_settings)

# YAML configs and data sets (training data preparation; not needed by the runtime).
find_package(yaml-cpp REQUIRED)
add_library(decouple_data STATIC
  config/config_reader.cpp
  data/config_readers.cpp
  data/dataset.cpp
)
target_include_directories(decouple_data PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(decouple_data PUBLIC decouple_features PRIVATE yaml-cpp decouple_settings)
