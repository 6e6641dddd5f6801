#pragma once
// The compact model file (.dcm): the one definition of the format, shared by the exporter (train/)
// and the loader, so writer and reader cannot drift. Layout and rules: infer/FORMAT.md.

#include "core/result.h"
#include "features/feature_settings.h"
#include "motion/skeleton.h"

#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace decouple {

/// Format versions. Values are never reused: a changed layout gets a new value and the loader
/// keeps reading every older one it lists here.
/// Version 1 stored the skeleton's joint names and parents; version 2 adds its rest pose (OFFSETs,
/// channels, End Sites), which skeleton mapping needs.
enum class FormatVersion : std::uint32_t { kV1 = 1, kV2 = 2 };
constexpr FormatVersion kCurrentFormat = FormatVersion::kV2;

/// How weights are stored. Reference outputs are always float32.
enum class WeightStorage : std::uint32_t { kFloat32 = 0, kFloat16 = 1 };

/// A named tensor: row-major float data with its shape.
struct NamedTensor {
  std::string name;
  std::vector<std::uint32_t> shape;
  std::vector<float> data;
  std::size_t size() const;
};

/// The optional tensor of a person's model (runtime/adapt.h): [takes] how fast each take it was
/// adapted to moves (motion_speed, actor heights a second), for a split's warning that its clip
/// moves unlike every one of them. Files without it load as before, and older loaders ignore it.
constexpr std::string_view kAdaptationSpeeds = "adaptation.take_speeds";

/// Everything a model file holds, as plain values.
struct ModelData {
  /// The skeleton the model was trained on, with the rest pose of the training set's first clip
  /// (file units, centimetres for CMU). Clips on this hierarchy are split directly; clips on other
  /// rigs are mapped onto it (motion/retarget.h).
  Skeleton skeleton;
  /// False for format 1 files: their skeleton has names and parents only (zero OFFSETs, the CMU
  /// channel layout), enough to check a clip's hierarchy but not to map another rig.
  bool has_rest_pose = true;
  FormatVersion version = kCurrentFormat;  ///< as read by decode_model (encode_model writes kCurrentFormat)
  std::vector<std::string> pose_joints;    ///< pose layout: joints in order, 4 values each (w x y z)
  FeatureSettings features;
  /// Layers in order: tensors "<layer>.weight" [out, in] and "<layer>.bias" [out]; activations
  /// "tanh" or "linear", one per layer.
  std::vector<std::string> layers;
  std::vector<std::string> activations;
  /// Weights, normalisation ("features.mean", "features.std" [feature_dim]) and references
  /// ("reference.features" [n, feature_dim] raw inputs, "reference.poses" [n, pose_dim] outputs).
  std::vector<NamedTensor> tensors;
  std::string description;                          ///< free text: run, config, metrics
  WeightStorage storage = WeightStorage::kFloat32;  ///< as read by decode_model (encode_model takes it as an argument)
  std::uint64_t checksum = 0;                       ///< the file's payload checksum, as read by decode_model (encode_model writes its own)

  const NamedTensor* find(std::string_view name) const;
  /// The tensor named `name`, to change (runtime/adapt.h refits the output layer); null without one.
  NamedTensor* find(std::string_view name) { return const_cast<NamedTensor*>(std::as_const(*this).find(name)); }
};

/// The file's bytes for `model` (weights in `storage`).
std::string encode_model(const ModelData& model, WeightStorage storage = WeightStorage::kFloat32);

/// Parses and validates a model file: magic, version, checksum, every size against the bytes left
/// and sane caps before allocating, required tensors with consistent shapes. `source` names the
/// file in messages.
Result<ModelData> decode_model(std::string_view bytes, const std::string& source);

/// IEEE half precision conversions (round to nearest even), for float16 storage.
std::uint16_t float_to_half(float f);
float half_to_float(std::uint16_t h);

}  // namespace decouple
