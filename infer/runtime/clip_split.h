#pragma once
// The whole-clip split, the one place it is built: a clip on any rig mapped onto the model's
// skeleton, its dynamics features extracted once (for the network and for the foot fix), the
// network's body mechanics B, the layers (decoupling/layers.h), the feet of B' held where the
// input's are (runtime/foot_fix.h), and the layers taken back to the input's rig. `decouple split`,
// `modulate`, `mix` and `blend` start from it; a take too long to hold is split as a stream instead
// (runtime/take_split.h), and a live stream frame by frame (runtime/live_session.h), into the
// same files. Eigen only.

#include "decoupling/layers.h"
#include "features/clip_features.h"
#include "runtime/actor_constants.h"
#include "runtime/decoupler.h"

#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace decouple {

/// How a clip is split.
struct SplitSettings {
  ActivityFilter filter;
  bool foot_fix = true;  ///< B' keeps the input's planted feet (the mechanics layer written and edited)
  /// The actor's constant C_j per model joint (ActorCalibration, runtime/actor.h), removed from
  /// the residual before the activity filter; following the motion frame by frame when it was
  /// calibrated on several takes (runtime/actor_constants.h); empty for none.
  ActorConstants actor;
  /// The fingers' and thumbs' posture is the take's own: their constant is the mean of their
  /// residual over the take's frames so far, this one included (split_clip's posture_joints), in
  /// place of what `actor` holds for them. Measured as posture, not motion (experiments/
  /// generalisation/posture.md): 4 degrees of spread within a take, 20-23 between people, which
  /// no model of motion predicts for a person it never saw. Frame by frame, so a stream
  /// (LiveSessionOptions) splits a take as this does. Off: `--finger-posture model`, the model's
  /// prediction, whose rest is E*.
  bool finger_posture_from_take = true;
};

/// Success when `actor` (SplitSettings::actor, LiveSessionOptions::actor) is empty or holds one
/// offset per model joint (`joints`), for itself and each of its takes; else one line naming `source`.
Status check_actor_size(const ActorConstants& actor, int joints, const std::string& source);

/// A clip's layers, in memory. Rotations follow core/quaternion.h; every clip has the input's
/// frames and rate.
struct ClipSplit {
  Clip input;                ///< the clip as read, on its own rig
  ModelClip mapped;          ///< the input on the model's skeleton (itself when it has the model's hierarchy)
  ClipFeatures features;     ///< of mapped.clip, with the model's settings: contacts, floor (model units), actor size
  ClipLayers layers;         ///< on the model's skeleton: B' (feet not fixed), E*, B, A
  Clip mechanics;            ///< B' with its feet fixed (SplitSettings::foot_fix), else layers.mechanics; model's skeleton
  FeatureSettings settings;  ///< the model's features, whose footstep detector drives every edit's foot fix

  /// The layers on the input's rig. Rig joints the model lacks hold the input's rotation in the
  /// mechanics and network layers and the identity in the expression, so mechanics * expression is
  /// the input on every joint.
  Clip mechanics_on_rig() const { return mapped.on_rig(mechanics, input); }
  Clip expression_on_rig() const { return mapped.on_rig(layers.expression, input, RigMapping::RigOnly::kIdentity); }
  Clip network_on_rig() const { return mapped.on_rig(layers.network, input); }
  /// The floor the features and the foot fix used, along the model's up axis, in model units.
  double floor_height() const { return features.floor_height; }
  /// The rig's name of model joint `j`, or "" when no rig joint plays it.
  std::string rig_name(int j) const;
};

/// What the model's network reads of a clip: the clip mapped onto the model's skeleton (`request`
/// says how, for a clip on another rig) and its dynamics features with the model's settings
/// (velocities per actor height a second in the heading frame, contacts, air times in seconds;
/// floor and sizes in model units). Errors name `source`. split_whole_clip starts from it;
/// `decouple features --model` and Python's Model.features print it.
struct ModelInput {
  ModelClip mapped;
  ClipFeatures features;
};
Result<ModelInput> model_input(const Decoupler& model, const Clip& input, const MapRequest& request, const std::string& source);

/// Splits `input` (on any rig: `request` says how it is mapped) with `model`. Errors name `source`:
/// a rig that cannot be mapped, a body the features cannot read.
Result<ClipSplit> split_whole_clip(const Decoupler& model, Clip input, const MapRequest& request, const SplitSettings& settings,
                                   const std::string& source);

/// `split` (split_whole_clip's) split again with other `settings` (actor, fingers' posture,
/// filter, foot fix) from its mapping, features and network B, which no setting changes: one
/// clip scored several ways without mapping it or running the network again. Equal to
/// split_whole_clip with those settings to rounding (B enters renormalised). Errors name `source`.
Result<ClipSplit> resplit(const ClipSplit& split, const SplitSettings& settings, const std::string& source);

/// The additive layer that engines apply on top of a base clip, in the joint's own frame (result =
/// base * D: Blender's NLA Combine, three.js's additive blend mode): per joint D = M^-1 * O, so
/// `mechanics` M composed with it gives `original` O exactly, whatever M holds. Translations are
/// added, so theirs are O - M. Same rig and frames.
Clip additive_layer(const Clip& mechanics, const Clip& original);

/// The files of a split folder; a path "" skips that file. Written new (inside a StagedFolder).
struct SplitFiles {
  std::string mechanics, expression, network;  ///< BVH: B' (feet fixed), E*, B
  std::string additive;                        ///< BVH: the additive layer M^-1 O
  std::string frame_activity;                  ///< CSV: A per frame and joint (frame_activity_header)
  std::string activity;                        ///< CSV: mean and largest A and mean E* per joint (activity_csv)
};

/// Writes `split`'s layers on the input's rig to `files`. Returns the per-joint activity (model
/// joints, named on the input's rig; joints without a rig joint left out), for a report.
Result<std::vector<JointActivity>> write_split_files(const ClipSplit& split, const SplitFiles& files);

/// expression.activity.csv, shared by the whole-clip and the streaming split: the header
/// "time_s,<name>..." and one row per frame, time in seconds to 5 decimals and A to 3.
/// `columns` are (joint index into `activity`, name) pairs.
std::string frame_activity_header(const std::vector<std::pair<int, std::string>>& columns);
void append_frame_activity(std::string& out, double time_s, const float* activity, const std::vector<std::pair<int, std::string>>& columns);

/// The mean angle of E* over a split's frames and the joints activity.csv lists (every model joint
/// a rig joint plays, but the root and hips), in degrees: how much of the clip the split calls
/// expressive. On neutral motion it is noise; the studies and `decouple-train cv` score by it.
double mean_expression_deg(const ClipSplit& s);
/// The same per joint: (model joint name, mean angle of E* over the frames in degrees) for each
/// joint mean_expression_deg averages, in skeleton order.
std::vector<std::pair<std::string, double>> joint_expression_deg(const ClipSplit& s);

/// activity.csv: "joint,mean_activity,max_activity,mean_expression_deg", one row per entry of
/// `activity` whose joint name is not empty (A to 4 decimals, E* in degrees to 3).
std::string activity_csv(const std::vector<JointActivity>& activity);

}  // namespace decouple
