#pragma once
// Skeleton mapping (issue 11): a clip on another humanoid rig re-expressed on a model's skeleton,
// and the model's results taken back onto the rig.
//
// Each model joint j played by rig joint r gets one constant rotation A_j (from r's local frame to
// j's) and the world one W (from the rig's world to the model's: another up axis). Per frame
//
//   M_j = W * G_r * A_j^-1        (G_r: r's global rotation, M_j: j's)
//
// and back G_r = W^-1 * M_j * A_j, so the round trip is exact whatever A_j is. A_j is what makes
// the mapped pose mean the same: it takes r's bone (towards the next mapped joint) onto j's in the
// model's rest pose, and fixes the twist about the bone with a second direction:
//   - joints where the body branches (hips, chest) use their children, rigid in their own frame:
//     the bone up the spine and the line from the right leg (shoulder) to the left;
//   - other joints, when the rig's zero pose stands like a body (legs below the hips, chest and
//     hips facing one way: CMU, Mixamo, SFU, A- or T-pose), the body's forward (or up) direction
//     in that zero pose, so an A-pose arm maps onto a T-pose one by the swing between them alone;
//   - otherwise (Bandai's zero pose lies folded along X, its joint frames twisted against each
//     other) the twist that gives the joint no mean twist against its parent over the clip.
// Bone lengths come from the rig, bone directions from the model: the mapped clip is the model's
// skeleton with the rig actor's proportions, in the model's units (cm, m, inches and feet are told
// apart by the actor's height). Model joints the rig lacks stay at rest; rig joints the model lacks
// and every translation but the hips' come from the rig clip unchanged on the way back.

#include "core/result.h"
#include "motion/clip.h"
#include "motion/joint_map.h"

#include <optional>
#include <string>
#include <vector>

namespace decouple {

/// How the twist of the rig's bones is found (see the file comment).
enum class RigRest : std::uint8_t {
  kAuto,        ///< the zero pose when it stands like a body, else the motion
  kZeroPose,    ///< the rig's zero pose (all rotations zero) is its rest pose
  kFromMotion,  ///< no mean twist between a joint and its parent over the clip
};
template <>
const std::vector<const char*>& enum_names<RigRest>();

struct RigOptions {
  RigRest rest = RigRest::kAuto;
  /// Model units per rig unit (100 for a rig in metres under a centimetre model); 0 = the ratio of
  /// the common length units (mm, cm, m, in, ft) that best matches the two actors' heights.
  double units = 0.0;
  /// The rig's world up direction (unit, one of +-X, +-Y, +-Z); nullopt = the mean direction from
  /// its hips to its head over the clip, rounded to the nearest axis.
  std::optional<Eigen::Vector3d> up;
};

class RigMapping {
 public:
  /// The mapping of clips on `rig_clip`'s skeleton onto `model` (a skeleton with its rest pose,
  /// standing up along `model_up`; its root must be its hips). `rig_clip` also gives the up axis,
  /// the units and, without a standing zero pose, the twists. Errors name `source`.
  static Result<RigMapping> make(const Skeleton& model, Axis model_up, const JointMap& map, const Clip& rig_clip, const RigOptions& options,
                                 const std::string& source);

  /// The model's hierarchy with the rig actor's bone lengths, in model units.
  const Skeleton& skeleton() const { return mapped_; }
  const Skeleton& rig() const { return rig_; }
  /// Model units per rig unit.
  double units() const { return units_; }
  /// Whether the twists came from the motion (the rig's zero pose is not a standing body).
  bool twist_from_motion() const { return from_motion_; }
  /// The rig joint playing model joint `j`, or -1.
  int rig_joint(int j) const { return rig_joint_[j]; }

  /// `clip` (on the rig's hierarchy) on the model's skeleton().
  Clip to_model(const Clip& clip) const;
  /// `layer` (on skeleton(), `rig_clip`'s frame count) back on the rig: mapped joints from
  /// `layer`, the hips' position from `layer`'s root, everything else from `rig_clip`.
  Clip to_rig(const Clip& layer, const Clip& rig_clip) const;

 private:
  RigMapping() = default;

  Skeleton model_, mapped_, rig_;
  std::vector<int> rig_joint_;  // per model joint: its rig joint or -1
  std::vector<int> model_of_;   // per rig joint: the model joint it plays or -1
  std::vector<Quat> align_;     // per model joint: A_j (identity where unmapped)
  Quat world_ = Quat::Identity();
  double units_ = 1.0;
  int rig_hips_ = 0;
  bool from_motion_ = false;
};

}  // namespace decouple
