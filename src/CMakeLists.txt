# Torch-free shared code: one library per folder, each with only the dependencies it has
# (cmake/layers.cmake holds the table and refuses any other).
decouple_library(core
  SOURCES core/file_io.cpp core/machine.cpp core/quaternion.cpp core/result.cpp core/settings.cpp core/text.cpp core/tsv.cpp
  PUBLIC_LIBRARIES Eigen3::Eigen)
target_include_directories(decouple_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_features(decouple_core PUBLIC cxx_std_17)

decouple_library(motion
  SOURCES motion/asf_amc.cpp motion/bvh.cpp motion/clip.cpp motion/compare.cpp motion/joint_map.cpp motion/kinematics.cpp motion/mirror.cpp motion/proportions.cpp motion/resample.cpp motion/rest_pose.cpp motion/retarget.cpp motion/skeleton.cpp motion/two_bone_ik.cpp
  DEPENDS core)

# Clip files of other tools: glTF 2.0 (tinygltf, which keeps a character's meshes, skins,
# materials and textures as they are when its animations are replaced) and FBX (assimp).
decouple_library(formats SOURCES formats/clip_files.cpp formats/fbx.cpp formats/gltf.cpp DEPENDS motion core LIBRARIES TinyGLTF::TinyGLTF assimp::assimp)

# The synthetic corpus with ground truth (training data and tests; never the runtime).
decouple_library(synth
  SOURCES synth/actor.cpp synth/body_mechanics.cpp synth/corpus.cpp synth/gestures.cpp
  DEPENDS motion core)

# Dynamics features and pose vectors: shared by training and the real-time runtime.
decouple_library(features
  SOURCES features/clip_features.cpp features/feature_extractor.cpp features/feature_settings.cpp
  DEPENDS motion core)

# E, A, E*, B' and the editing operations.
decouple_library(decoupling SOURCES decoupling/body_parts.cpp decoupling/evaluation.cpp decoupling/layers.cpp DEPENDS motion core)

# Measures of motion on real clips: foot skate, contacts and pose distance (CC, SC++) for experiments, tests and `decouple metrics`.
decouple_library(metrics SOURCES metrics/foot_metrics.cpp metrics/pose_metrics.cpp DEPENDS features motion core)

# Strict YAML configs and the settings-table reader.
find_package(yaml-cpp REQUIRED)
decouple_library(config SOURCES config/config_reader.cpp DEPENDS core LIBRARIES yaml-cpp)

# Experiment configs and data sets (training data preparation; not needed by the runtime).
decouple_library(data
  SOURCES data/config_readers.cpp data/dataset.cpp data/experiment.cpp
  DEPENDS config features synth motion core)
# The data cache's key holds a hash of the code that shapes the prepared arrays (clip readers,
# features, the synthetic corpus, the preparation itself), so arrays cached by other code are
# never used: a cache entry is only as good as the code that made it.
file(GLOB DECOUPLE_PREPARE_SOURCES CONFIGURE_DEPENDS
  ${CMAKE_CURRENT_SOURCE_DIR}/core/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/core/*.h
  ${CMAKE_CURRENT_SOURCE_DIR}/motion/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/motion/*.h
  ${CMAKE_CURRENT_SOURCE_DIR}/features/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/features/*.h
  ${CMAKE_CURRENT_SOURCE_DIR}/synth/*.cpp ${CMAKE_CURRENT_SOURCE_DIR}/synth/*.h
  ${CMAKE_CURRENT_SOURCE_DIR}/data/dataset.cpp ${CMAKE_CURRENT_SOURCE_DIR}/data/dataset.h)
list(SORT DECOUPLE_PREPARE_SOURCES)
list(JOIN DECOUPLE_PREPARE_SOURCES "\n" prepare_list)
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/generated/prepare_sources.txt "${prepare_list}\n")
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/prepare_source_hash.h
  COMMAND ${CMAKE_COMMAND} -DLIST=${CMAKE_CURRENT_BINARY_DIR}/generated/prepare_sources.txt
          -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/generated/prepare_source_hash.h -P ${PROJECT_SOURCE_DIR}/cmake/source_hash.cmake
  DEPENDS ${DECOUPLE_PREPARE_SOURCES} ${PROJECT_SOURCE_DIR}/cmake/source_hash.cmake
  COMMENT "Hashing the code behind prepared training arrays")
target_sources(decouple_data PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated/prepare_source_hash.h)
target_include_directories(decouple_data PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
