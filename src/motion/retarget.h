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
//     other) the bones and the lines across the body are read in each joint's own frame,
//     averaged over the motion (the zero pose's world directions mix the frames of the joints in
//     between), and the twist is the one that gives the joint no mean twist against its parent
//     over the clip.
// Bone lengths come from the rig, bone directions from the model: the mapped clip is the model's
// skeleton with the rig actor's proportions, in the model's units (cm, m, inches and feet are told
// apart by the actor's height). Model joints the rig lacks stay at rest. On the way back rig joints
// the model lacks hold the input's rotation in the body mechanics and in edits, and the identity in
// the expression (the model cannot judge them), so B' * E* = O on every joint; every translation
// but the hips' comes from the rig clip unchanged.
//
// A rig that is the model's skeleton up to names, prefixes, joint order, units and extra leaf
// joints (a CMU clip after a round trip through another tool) is mapped directly: every A_j is the
// identity and the rig's own bones are used, so it splits exactly as the model's skeleton does.

#include "core/result.h"
#include "motion/clip.h"
#include "motion/joint_map.h"
#include "motion/kinematics.h"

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
  /// The rig's world up direction (unit, one of +-X, +-Y, +-Z); zero = the mean direction from
  /// its hips to its head over the clip, rounded to the nearest axis.
  Eigen::Vector3d up = Eigen::Vector3d::Zero();
};

/// The circular mean of the twist about unit `axis` of `count` rotations `stride` apart (radians,
/// each weighted by how well its twist is defined).
double mean_twist(const Quat* rotations, int count, int stride, const Eigen::Vector3d& axis);
/// The mean of `count` rotations (the normalised sum of their quaternions, signs matched to the
/// first): close to the rotation nearest them all when they are spread by less than a right angle.
Quat mean_rotation(const Quat* rotations, int count);

/// Everything a finished mapping decided, so it can be saved (a joint map's `mapping:` section)
/// and used again as it is: a stream then maps its frames exactly as the offline split of the
/// clip it was made from, instead of deciding from its first second.
struct FrozenMapping {
  Quat world = Quat::Identity();                         ///< W: the rig's world onto the model's
  double units = 1.0;                                    ///< model units per rig unit
  bool from_motion = false, direct = false;              ///< how it was made (reported)
  std::vector<std::string> joints;                       ///< [model joints] the names the vectors below belong to, in order
  std::vector<Quat> align;                               ///< [model joints] A_j (identity where unmapped)
  std::vector<Eigen::Vector3d> offset;                   ///< [model joints] the mapped skeleton's bones (model units)
  std::vector<std::optional<Eigen::Vector3d>> end_site;  ///< [model joints] and its End Sites
};

class RigMapping {
 public:
  /// The mapping of clips on `rig_clip`'s skeleton onto `model` (a skeleton with its rest pose,
  /// standing up along `model_up`; its root must be its hips). `rig_clip` also gives the up axis,
  /// the units and, without a standing zero pose, the twists. Errors name `source`.
  static Result<RigMapping> make(const Skeleton& model, Axis model_up, const JointMap& map, const Clip& rig_clip, const RigOptions& options,
                                 const std::string& source);

  /// A mapping as `frozen` holds it, for the rig of `rig_clip` with the correspondence `map`
  /// (both as when it was made). Errors name `source`: sizes that are not the model's, a root
  /// not played.
  static Result<RigMapping> restore(const Skeleton& model, const JointMap& map, const Skeleton& rig, const FrozenMapping& frozen,
                                    const std::string& source);
  /// What this mapping decided (restore() gives it back).
  FrozenMapping frozen() const;

  /// The model's hierarchy with the rig actor's bone lengths, in model units.
  const Skeleton& skeleton() const { return mapped_; }
  const Skeleton& rig() const { return rig_; }
  /// Model units per rig unit.
  double units() const { return units_; }
  /// Whether the twists came from the motion (the rig's zero pose is not a standing body).
  bool twist_from_motion() const { return from_motion_; }
  /// Whether the rig is the model's skeleton up to joint names, prefixes, joint order, units and
  /// extra leaf joints: then each model joint's frame is its rig joint's own (every A_j is the
  /// identity), so the mapped clip is the clip as it would be on the model's skeleton, and its
  /// split is that clip's split.
  bool direct() const { return direct_; }
  /// The rig joint playing model joint `j`, or -1.
  int rig_joint(int j) const { return rig_joint_[j]; }

  /// What the rig's zero pose leaves open about model joint `j`'s frame.
  enum class Open : std::uint8_t {
    kNothing,  ///< fixed: unmapped, where the body branches (hips, chest), or the zero pose stands
    kTwist,    ///< the twist about its bone (twist_axis)
    kAll,      ///< everything: a rig joint with no bone to aim (an End Site of length 0)
  };
  Open open(int j) const { return open_[j]; }
  /// The bone axis model joint `j` twists about (unit, in the model's rest pose; zero unless
  /// open(j) is kTwist).
  const Eigen::Vector3d& twist_axis(int j) const { return twist_axis_[j]; }
  /// Turns the mapping of joint `j` by `r`: its mapped rotations become q * r^-1 and its
  /// children's r * q. The round trip stays exact. For what a rig's zero pose leaves open, the
  /// runtime matches the mapped rotations to the model's body mechanics (Decoupler::on_model).
  void turn(int j, const Quat& r);

  /// Scratch space for the frame functions, sized for this mapping.
  struct Workspace {
    std::vector<Quat> rig_global, model_global;
    std::vector<Eigen::Vector3d> rig_position;
  };
  Workspace make_workspace() const;

  /// One frame onto the model: `rotations` [rig joints] and `translations` [rig joints with
  /// position channels] in the Clip layout; writes `model_rotations` [skeleton() joints] and
  /// `model_translations` [1: skeleton()'s root]. Does not allocate (a stream runs it per frame).
  void to_model_frame(const Quat* rotations, const Eigen::Vector3d* translations, Quat* model_rotations,
                      Eigen::Vector3d* model_translations, Workspace& w) const noexcept;
  /// One frame back: `model_rotations`/`model_translations` (a layer on skeleton()) onto the rig,
  /// with `rotations`/`translations` (the rig's input frame) for what the model lacks: `rotations`
  /// is read only at rig joints the model lacks (pass identities there for the expression layer,
  /// RigOnly::kIdentity). Writes `rig_rotations` and `rig_translations` (the rig's layout). Does
  /// not allocate.
  void to_rig_frame(const Quat* model_rotations, const Eigen::Vector3d* model_translations, const Quat* rotations,
                    const Eigen::Vector3d* translations, Quat* rig_rotations, Eigen::Vector3d* rig_translations,
                    Workspace& w) const noexcept;

  /// `clip` (on the rig's hierarchy) on the model's skeleton().
  Clip to_model(const Clip& clip) const;
  /// What rig joints the model lacks hold in a layer taken back to the rig.
  enum class RigOnly : std::uint8_t {
    kInput,     ///< the input's rotation (body mechanics, edits: they pass through unchanged)
    kIdentity,  ///< the identity (the expression: the model cannot judge those joints)
  };
  /// `layer` (on skeleton(), `rig_clip`'s frame count) back on the rig: mapped joints from
  /// `layer`, the hips' position from `layer`'s root, the other translations from `rig_clip`, and
  /// the rotations of rig joints the model lacks as `rig_only` says.
  Clip to_rig(const Clip& layer, const Clip& rig_clip, RigOnly rig_only = RigOnly::kInput) const;

 private:
  RigMapping() = default;
  // The part of make() and restore() that follows from the rig and the correspondence alone.
  Status init(const Skeleton& model, const JointMap& map, const Skeleton& rig, const std::string& source);
  // make()'s two ways to the mapped skeleton and the A_j (before units are applied).
  Status make_direct(const Skeleton& model);
  Status make_aligned(const Skeleton& model, const GlobalPoses& g, const RigOptions& options, const std::string& source);
  // mapped_'s bones from the rig's rest positions `pr` turned by A (model rest positions `pm`).
  void scale_bones(const Skeleton& model, const std::vector<Eigen::Vector3d>& pm, const std::vector<Eigen::Vector3d>& pr);
  // The nearest ancestor of model joint j that a rig joint plays (the root always is), or -1.
  int mapped_ancestor(const Skeleton& model, int j) const;

  Skeleton mapped_, rig_;
  std::vector<int> rig_joint_;  // per model joint: its rig joint or -1
  std::vector<int> model_of_;   // per rig joint: the model joint it plays or -1
  std::vector<Quat> align_;     // per model joint: A_j (identity where unmapped)
  std::vector<Eigen::Vector3d> twist_axis_;
  std::vector<Open> open_;
  Quat world_ = Quat::Identity();
  double units_ = 1.0;
  std::vector<int> rig_slots_;  // the rig's translation slots (Skeleton::translation_slots)
  int rig_hips_ = 0, anchor_ = -1;
  bool from_motion_ = false, direct_ = false;
};

}  // namespace decouple
