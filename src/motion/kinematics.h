#pragma once
// Forward kinematics: global joint positions and rotations from a clip's local ones.
//
// Global rotation G_j = G_parent * q_j; global position p_j = p_parent + G_parent * t_j, where t_j
// is the joint's local translation (position channels or OFFSET). The root's parent is the world.
// Positions are in the clip's units (centimetres for CMU), in the clip's world frame.

#include "motion/clip.h"

#include <vector>

namespace decouple {

/// Global pose of every joint for every frame. Frame-major like Clip: index f * joints + j.
struct GlobalPoses {
  int num_frames = 0;
  int num_joints = 0;
  std::vector<Eigen::Vector3d> positions;  ///< [num_frames * num_joints]
  std::vector<Quat> rotations;             ///< [num_frames * num_joints]
  std::vector<int> end_site_joints;        ///< joints that carry an End Site, in skeleton order
  std::vector<Eigen::Vector3d> end_sites;  ///< [num_frames * end_site_joints.size()]

  const Eigen::Vector3d& position(int frame, int joint) const { return positions[static_cast<std::size_t>(frame) * num_joints + joint]; }
  const Quat& rotation(int frame, int joint) const { return rotations[static_cast<std::size_t>(frame) * num_joints + joint]; }
};

/// Global pose of one frame given as arrays: `rotations` [joints] local rotations, `translations`
/// [number of joints with position channels] their local translations in slot order (see
/// Clip::translation_slot; joints without a slot use their OFFSET). Writes `positions` and
/// `global_rotations` [joints]. Does not allocate: the streaming feature extractor runs this.
void forward_kinematics_local(const Skeleton& skeleton, const std::vector<int>& translation_slot, const Quat* rotations,
                              const Eigen::Vector3d* translations, Eigen::Vector3d* positions, Quat* global_rotations) noexcept;

/// Global pose of one frame into caller-owned arrays of clip.num_joints() entries each. Does not
/// allocate.
void forward_kinematics_frame(const Clip& clip, int frame, Eigen::Vector3d* positions, Quat* rotations) noexcept;

/// Global poses for all frames (batched over frames), including End Sites.
GlobalPoses forward_kinematics(const Clip& clip);

}  // namespace decouple
