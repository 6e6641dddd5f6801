#pragma once
// Which joint of a user's rig plays each joint of a model's skeleton: the first step of skeleton
// mapping (issue 11), shown by `decouple map`. A rig joint named as a model joint, with or without
// a namespace prefix ("mixamorig:", "Armature|"), plays it; the other joints are matched by role, found from their names
// with the usual synonyms of humanoid rigs (Hips/pelvis, UpLeg/thigh/femur/UpperLeg,
// ForeArm/LowerArm/elbow, Foot/ankle, ...), a side from Left/Right/L/R in any position, and
// prefixes such as Mixamo's "mixamorig:" ignored. Chains of several joints (the spine, the neck)
// are matched by their order from the hips, so a rig with fewer spine joints than the model leaves
// the rest of the model's at rest.

#include "core/result.h"
#include "motion/skeleton.h"

#include <string>
#include <vector>

namespace decouple {

struct JointMap {
  std::vector<int> rig_joint;           ///< per model joint: the rig's joint that plays it, or -1
  std::vector<std::string> model_only;  ///< model joints the rig lacks (they stay at the model's rest)
  std::vector<std::string> rig_only;    ///< rig joints the model lacks (they pass through an edit unchanged)
};

/// `name` without a namespace prefix: what follows the last ':' or '|' ("mixamorig:Hips" and
/// "Armature|Hips" -> "Hips").
std::string unprefixed_name(const std::string& name);

/// The role a joint name plays ("hips", "left upper leg", "spine", ...), "" when none is known.
std::string joint_role(const std::string& name);

/// A user's correction to the matching by role: model joint `model` is played by rig joint `rig`,
/// or by none when `rig` is empty (it then stays at rest).
struct JointPair {
  std::string model, rig;
  /// Where the user wrote the pair ("map.yaml:3"), for its errors; "" names the clip instead.
  std::string where;
};

/// Matches `rig` onto `model` by role, then applies `pairs` (a user's joint map), which win over
/// the roles. Error naming the pair's `where` when a pair names a joint the skeleton lacks, gives
/// one rig joint for two model joints, or breaks the hierarchy (a rig joint for a model joint that
/// is not below the rig joint of its model parent); error naming `source` when no rig
/// joint plays the hips or one of the two legs (upper leg, lower leg, foot on each side): it lists
/// the roles found and those missing, and how to write a joint map.
Result<JointMap> map_joints(const Skeleton& model, const Skeleton& rig, const std::string& source,
                            const std::vector<JointPair>& pairs = {});

}  // namespace decouple
