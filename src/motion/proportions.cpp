#include "motion/proportions.h"

#include "motion/joint_map.h"

#include <cassert>

namespace decouple {
namespace {

bool is_leg(const std::string& name) {
  const std::string role = joint_role(name);
  for (const char* part : {"upper leg", "lower leg", "foot", "toe", "hip joint"})
    if (role.find(part) != std::string::npos) return true;
  return false;
}

}  // namespace

Clip with_proportions(const Clip& clip, const std::vector<double>& scale) {
  assert(static_cast<int>(scale.size()) == clip.num_joints());
  Clip out = clip;
  double before = 0.0, after = 0.0, all_before = 0.0, all_after = 0.0;
  for (int j = 1; j < clip.num_joints(); ++j) {
    Joint& joint = out.skeleton.joints[j];
    const double length = joint.offset.norm();
    joint.offset *= scale[j];
    if (joint.end_site) *joint.end_site *= scale[j];
    all_before += length;
    all_after += length * scale[j];
    if (is_leg(joint.name)) {
      before += length;
      after += length * scale[j];
    }
  }
  const double body = before > 0.0 ? after / before : all_before > 0.0 ? all_after / all_before : 1.0;
  if (clip.skeleton.joints[0].end_site) *out.skeleton.joints[0].end_site *= body;
  for (int f = 0; f < clip.num_frames; ++f)
    for (int j = 0; j < clip.num_joints(); ++j)
      if (clip.skeleton.joints[j].has_position_channels())
        out.set_local_translation(f, j, clip.local_translation(f, j) * (j == 0 ? body : scale[j]));
  return out;
}

}  // namespace decouple
