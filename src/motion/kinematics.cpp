#include "motion/kinematics.h"

namespace decouple {

void forward_kinematics_local(const Skeleton& s, const std::vector<int>& translation_slot, const Quat* local,
                              const Eigen::Vector3d* translations, Eigen::Vector3d* positions, Quat* rotations) noexcept {
  for (int j = 0; j < s.size(); ++j) {
    const int parent = s.joints[j].parent;
    const int slot = translation_slot[j];
    const Eigen::Vector3d& t = slot < 0 ? s.joints[j].offset : translations[slot];
    const Quat& q = local[j];
    if (parent < 0) {
      rotations[j] = q;
      positions[j] = t;
    } else {
      // Parents come before children (Skeleton::validate), so the parent is already done.
      rotations[j] = rotations[parent] * q;
      positions[j] = positions[parent] + rotations[parent] * t;
    }
  }
}

void forward_kinematics_frame(const Clip& clip, int frame, Eigen::Vector3d* positions, Quat* rotations) noexcept {
  const std::size_t f = static_cast<std::size_t>(frame);
  forward_kinematics_local(clip.skeleton, clip.translation_slot, &clip.rotations[f * clip.num_joints()],
                           clip.translations.data() + f * clip.num_translated, positions, rotations);
}

GlobalPoses forward_kinematics(const Clip& clip) {
  GlobalPoses out;
  out.num_frames = clip.num_frames;
  out.num_joints = clip.num_joints();
  const std::size_t n = static_cast<std::size_t>(out.num_frames) * out.num_joints;
  out.positions.resize(n);
  out.rotations.resize(n);
  for (int j = 0; j < out.num_joints; ++j)
    if (clip.skeleton.joints[j].end_site) out.end_site_joints.push_back(j);
  const std::size_t sites = out.end_site_joints.size();
  out.end_sites.resize(static_cast<std::size_t>(out.num_frames) * sites);
  for (int f = 0; f < out.num_frames; ++f) {
    const std::size_t base = static_cast<std::size_t>(f) * out.num_joints;
    forward_kinematics_frame(clip, f, &out.positions[base], &out.rotations[base]);
    for (std::size_t e = 0; e < sites; ++e) {
      const int j = out.end_site_joints[e];
      out.end_sites[f * sites + e] = out.positions[base + j] + out.rotations[base + j] * *clip.skeleton.joints[j].end_site;
    }
  }
  return out;
}

}  // namespace decouple
