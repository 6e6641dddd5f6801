#pragma once
// Decoupling clips with a model: dynamics features -> network -> body mechanics B -> the layers
// (decoupling/layers.h). Eigen only: this is what deployment links.

#include "decoupling/layers.h"
#include "features/clip_features.h"
#include "motion/retarget.h"
#include "runtime/network.h"

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

namespace decouple {

/// How a clip on another rig is mapped onto the model's skeleton: the user's corrections to the
/// joint correspondence (a joint map) and how the rig's rest pose, units and up axis are read.
struct MapRequest {
  std::vector<JointPair> joints;
  RigOptions rig;
  /// A mapping saved whole (`decouple map --save-map`): used as it is, nothing decided again;
  /// `joints` then names the rig joint of every model joint.
  std::optional<FrozenMapping> frozen;
  /// The floor the offline split of the clip the mapping was made from used (model units, along the
  /// model's up axis): a stream takes it instead of its first frame's.
  std::optional<double> floor;
};

/// A clip as the model sees it: the clip itself when it has the model's hierarchy, else the clip
/// mapped onto the model's skeleton, with the mapping that takes results back to the clip's rig.
struct ModelClip {
  Clip clip;                          ///< on the model's skeleton
  std::optional<RigMapping> mapping;  ///< set when the input is on another rig
  /// A clip made from `clip` (a layer, an edit; same frames) on the input's rig: itself when the
  /// input has the model's hierarchy, else mapped back with `input` giving the translations and,
  /// as `rig_only` says, the rotations of the rig joints the model lacks (the input's for body
  /// mechanics and edits, the identity for the expression).
  Clip on_rig(const Clip& layer, const Clip& input, RigMapping::RigOnly rig_only = RigMapping::RigOnly::kInput) const {
    return mapping ? mapping->to_rig(layer, input, rig_only) : layer;
  }
  /// The rig joint that plays model joint `j` (j itself on the model's skeleton), or -1.
  int rig_joint(int j) const { return mapping ? mapping->rig_joint(j) : j; }
  /// The input rig's names for model joints, for options that name joints (rig name, model
  /// joint); empty on the model's skeleton.
  std::vector<std::pair<std::string, int>> rig_names(const Skeleton& rig) const;
  /// `edit` (an edit of `input`, on the input's rig) with every rig joint whose model joint
  /// `edited` [model joints] leaves out set back to `input`'s own local rotation, bit for bit.
  void keep_unedited(Clip& edit, const Clip& input, const std::vector<char>& edited) const;
};

class Decoupler {
 public:
  /// Loads and verifies a model file: its reference outputs must reproduce within
  /// reference_tolerance (1e-5 for float32, 5e-3 for float16 weights, 3e-2 computed in bfloat16).
  /// `options` choose the network's precision (network().precision() says what runs).
  static Result<Decoupler> load(const std::string& path, const NetworkOptions& options = {});
  static Result<Decoupler> from_bytes(std::string_view bytes, const std::string& source, const NetworkOptions& options = {});

  const ModelData& model() const { return *model_; }
  const Network& network() const { return *network_; }
  /// Largest difference between the runtime and LibTorch on the embedded references.
  double reference_error() const { return reference_error_; }
  /// The model file's checksum (FNV-1a of its payload, infer/FORMAT.md): what a calibration
  /// (runtime/actor.h) was made with.
  std::uint64_t checksum() const { return model_->checksum; }
  /// A person's model (runtime/adapt.h): how fast each take it was adapted to moves (actor heights
  /// a second, kAdaptationSpeeds); empty for a trained model or a file from before they were kept.
  std::vector<double> adaptation_speeds() const {
    const NamedTensor* t = model_->find(kAdaptationSpeeds);
    return t ? std::vector<double>(t->data.begin(), t->data.end()) : std::vector<double>{};
  }

  /// Success when `skeleton` has the model's hierarchy (joint names and parents; bone lengths may
  /// differ). Otherwise the message names `source` and the joints that differ.
  Status check_skeleton(const Skeleton& skeleton, const std::string& source) const;

  /// Success when `skeleton` (on the model's hierarchy) is a body the features can read: a rest
  /// pose with height that stands along the model's up axis, thighs and shins with length, a
  /// spine from the hips to the head. Otherwise the message names `source` and what is missing.
  Status check_body(const Skeleton& skeleton, const std::string& source) const;

  /// The network's body mechanics for every frame: [frames * joints] local rotations, unit
  /// quaternions (renormalised), O's rotation for the joints the network does not predict.
  Result<std::vector<Quat>> predict(const Clip& clip, const std::string& source) const;
  /// The same from the clip's features, already extracted with the model's settings
  /// (extract_clip_features(clip, model().features)): a split extracts them once for the network
  /// and the foot fix.
  Result<std::vector<Quat>> predict(const Clip& clip, const ClipFeatures& features, const std::string& source) const;

  /// `clip` ready for predict and split: as it is when it has the model's hierarchy, else mapped
  /// onto the model's skeleton (motion/retarget.h). Errors name `source`: a rig that cannot be
  /// mapped, or a format 1 model file (it has no rest pose to map onto).
  Result<ModelClip> on_model(const Clip& clip, const MapRequest& request, const std::string& source) const;

  /// The joints of `skeleton` the model does not predict (root and hips, whose transforms are
  /// global): those its pose layout leaves out. They keep O in every layer.
  std::vector<int> global_joints(const Skeleton& skeleton) const;

  /// predict, then the layers (split_clip), every joint's residual from the model's B: the
  /// fingers' posture too, as `--finger-posture model`. The commands run split_whole_clip
  /// (runtime/clip_split.h), whose SplitSettings take the fingers' posture from the take.
  Result<ClipLayers> split(const Clip& clip, const std::string& source, const ActivityFilter& filter = {}) const;

 private:
  // predict's work once the clip and its features are checked.
  std::vector<Quat> run_network(const Clip& clip, const ClipFeatures& features) const;

  std::shared_ptr<const ModelData> model_;
  std::shared_ptr<const Network> network_;
  double reference_error_ = 0.0;
};

}  // namespace decouple
