#pragma once
// Body parts of a skeleton and per-joint edit control: which joints an edit touches (`--joints
// left_arm,head`) and by how much (`--gain arms=1.5,head=0.5,*=1`).
//
// Parts come from the skeleton itself: each joint's role from its name (motion/joint_map.h, the
// same reading that maps rigs), and a joint without a role (a finger, an end joint) belongs to
// the parts of its nearest ancestor that has one. The parts:
//
//   legs        both legs: hip joints, thighs, knees, feet, toes  (left_leg, right_leg: one side)
//   spine       the joints between the hips and the neck
//   head        neck and head
//   arms        both arms from the shoulder (clavicle) to the fingers  (left_arm, right_arm: one side)
//   hands       both hands and their fingers
//
// The root and the hips carry the clip's global motion and have no expression layer: no part
// holds them and naming them is refused.

#include "core/result.h"
#include "motion/skeleton.h"

#include <string>
#include <utility>
#include <vector>

namespace decouple {

/// The part names, in the order the help lists them.
const std::vector<std::string>& body_part_names();

/// Per part name (body_part_names() order), the joints of `skeleton` in it, in skeleton order.
/// `global_joints` (root and hips) are in none.
std::vector<std::vector<int>> body_part_joints(const Skeleton& skeleton, const std::vector<int>& global_joints);

/// The joints of the `hands` part below a hand: fingers and thumbs, not the wrists. In skeleton
/// order; empty for a rig without finger joints.
std::vector<int> finger_joints(const Skeleton& skeleton, const std::vector<int>& global_joints);

/// What an edit does per joint of a skeleton.
struct JointControl {
  std::vector<char> edited;  ///< [joints] 1 where the edit applies; elsewhere the joint keeps its input pose
  std::vector<double> gain;  ///< [joints] the edit's gain where edited (1 elsewhere)

  /// Every joint but `global_joints` edited with `gain`.
  static JointControl all(int joints, const std::vector<int>& global_joints, double gain = 1.0);
};

/// Reads edit control for `skeleton`:
///  - `joints`: "" (every joint) or a comma-separated list of part names and joint names;
///  - `gains`: a number (every edited joint), or a comma-separated list of NAME=GAIN where NAME is
///    a part, a joint or `*` (every other edited joint), each gain in [min_gain, max_gain]. A joint
///    takes the gain of the most specific entry that holds it: a joint name, then `hands`, then
///    one side or the spine or head, then `arms` or `legs`, then `*`. Joints no entry holds take
///    `default_gain`.
/// `aliases` are further names for joints (a mapped rig's own joint names: rig name, model joint).
/// Errors name `option_joints` or `option_gains` (e.g. "--joints"), the entry, and the parts and
/// joints there are.
Result<JointControl> read_joint_control(const Skeleton& skeleton, const std::vector<int>& global_joints, const std::string& joints,
                                        const std::string& gains, double default_gain, double min_gain, double max_gain,
                                        const std::vector<std::pair<std::string, int>>& aliases = {},
                                        const std::string& option_joints = "--joints", const std::string& option_gains = "--gain");

}  // namespace decouple
