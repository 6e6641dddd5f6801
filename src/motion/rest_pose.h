#pragma once
// Facts about the actor that the dynamics features normalise by, computed from the skeleton's rest
// pose (all rotations zero, every joint at its OFFSET).
//
// For the CMU skeleton the rest pose stands upright (arms straight out, legs about 20 degrees
// apart), so its extent along the up axis is the actor's height. Skeletons whose zero pose is not
// standing (the Bandai one lies along X) give meaningless numbers here; RestPoseFacts::upright
// says so.

#include "core/result.h"
#include "motion/clip.h"
#include "motion/skeleton.h"

#include <vector>

namespace decouple {

struct RestPoseFacts {
  double height = 0.0;       ///< top of the highest joint or End Site above the lowest (file units)
  double hips_height = 0.0;  ///< the hips joint above the lowest point (file units)
  int hips_joint = 0;        ///< which joint was taken as the hips (see find_hips_joint)
  /// True when the rest pose looks like a standing body: taller along `up` than it is wide in
  /// either horizontal direction's half-extent, with the hips strictly between feet and head.
  bool upright = false;
};

/// The hips: the joint named "Hips" when there is one, else the first joint with two or more
/// children (the pelvis, where legs and spine branch), else the root.
int find_hips_joint(const Skeleton& skeleton);

/// Joint positions of the zero pose (every rotation zero, every joint at its OFFSET), [joints] in
/// file units. In that pose every joint's frame is the world's, so differences of these are also
/// directions in each joint's own frame.
std::vector<Eigen::Vector3d> rest_positions(const Skeleton& skeleton);

/// The length units rigs come in, in millimetres: mm, cm, m, inches, feet. Guesses of a file's
/// units (skeleton mapping, the foot metrics) choose among these.
inline constexpr double kLengthUnitsMm[] = {1.0, 10.0, 1000.0, 25.4, 304.8};

/// The common length unit (mm, cm, m, inches, feet) under which an actor `height` file units tall
/// is closest to 1.7 m: its count per metre (100 for centimetres).
double units_per_metre_of(double height);

/// Rest-pose facts along the `up` axis (Y for the CMU and Bandai clips).
RestPoseFacts rest_pose_facts(const Skeleton& skeleton, Axis up = Axis::Y);

/// `clip` with the pose of its frame `frame` as its rest pose, for files whose zero pose is not
/// one (an FBX without a skinned mesh holds the pose it was saved in): every OFFSET and End Site
/// is turned by its parent's (its own) global rotation at that frame, and every rotation becomes
/// the turn from that pose (global G' = G G_frame^-1, so `frame` is all identity). Joint
/// positions in every frame are unchanged. Error when `frame` is not one of the clip's
/// (`source` names the file).
Result<Clip> with_rest_at_frame(const Clip& clip, int frame, const std::string& source);

}  // namespace decouple
