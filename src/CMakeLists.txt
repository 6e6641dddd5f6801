# Torch-free shared code. Everything here depends on Eigen only.
add_library(decouple_motion STATIC
  core/file_io.cpp
  core/quaternion.cpp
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
