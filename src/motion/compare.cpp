#include "motion/compare.h"

#include "motion/kinematics.h"

#include <algorithm>

namespace decouple {

Result<std::vector<JointDifference>> compare_clips(const Clip& a, const Clip& b, const std::string& source_b) {
  // The same joints in the same tree: channel orders may differ (a file's Euler order is its own
  // layout; the rotations are compared as rotations, positions through the hierarchy).
  bool same = a.num_joints() == b.num_joints();
  for (int j = 0; same && j < a.num_joints(); ++j)
    same = a.skeleton.joints[j].name == b.skeleton.joints[j].name && a.skeleton.joints[j].parent == b.skeleton.joints[j].parent;
  if (!same) return error_at(source_b, "not the same skeleton: " + a.skeleton.hierarchy_differences(b.skeleton));
  if (a.num_frames != b.num_frames)
    return error_at(source_b, std::to_string(b.num_frames) + " frames where the first clip has " + std::to_string(a.num_frames));
  const GlobalPoses ga = forward_kinematics(a), gb = forward_kinematics(b);
  const int joints = a.num_joints();
  std::vector<JointDifference> out(joints + 1);
  out[joints].joint = "all joints";
  for (int j = 0; j < joints; ++j) {
    JointDifference& d = out[j];
    d.joint = a.skeleton.joints[j].name;
    double sum = 0;
    for (int f = 0; f < a.num_frames; ++f) {
      const double angle = angle_between(a.rotation(f, j), b.rotation(f, j)) * kDegreesPerRadian;
      sum += angle;
      d.max_angle_deg = std::max(d.max_angle_deg, angle);
      d.max_distance = std::max(d.max_distance, (ga.position(f, j) - gb.position(f, j)).norm());
    }
    d.mean_angle_deg = a.num_frames > 0 ? sum / a.num_frames : 0.0;
    out[joints].mean_angle_deg += d.mean_angle_deg / joints;
    out[joints].max_angle_deg = std::max(out[joints].max_angle_deg, d.max_angle_deg);
    out[joints].max_distance = std::max(out[joints].max_distance, d.max_distance);
  }
  return out;
}

}  // namespace decouple
