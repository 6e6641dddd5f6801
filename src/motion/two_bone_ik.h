#pragma once
// Two-bone inverse kinematics for a leg: hip (the thigh joint), knee and ankle.
//
// The solve is analytic and keeps the leg's own plane. First the knee bends or straightens about
// the axis the leg is already bent about until the hip-ankle distance is the target's; then the
// whole leg swings at the hip along the shortest arc until the ankle points at the target. The
// knee so keeps the direction it pointed in, and it never bends past straight: the reach is capped
// just short of the two bones' length (the knee stays bent by at least about 1.6 degrees).

#include "core/quaternion.h"

#include <Eigen/Core>

namespace decouple {

/// A leg in world space (any consistent units): joint positions and global rotations.
struct LegPose {
  Eigen::Vector3d hip, knee, ankle;  ///< positions of the thigh joint, the knee joint and the ankle joint
  Quat hip_rotation, knee_rotation;  ///< global rotations of the thigh joint and the knee joint
};

/// The solved leg: new global rotations of the thigh and knee joints, and where the ankle ends up
/// (the target itself when it is within reach, else the nearest point the leg reaches towards it).
struct LegSolution {
  Quat hip_rotation, knee_rotation;
  Eigen::Vector3d ankle;
};

/// Solves `leg` for its ankle at `target`. `bend_axis` (unit, world) is the axis a straight leg
/// bends about, the sign so that a positive rotation straightens it (the body's right for a knee
/// that bends forward); it is used only when the leg is straight or folded so far that its own
/// plane is undefined. Does not allocate.
LegSolution solve_two_bone_ik(const LegPose& leg, const Eigen::Vector3d& target, const Eigen::Vector3d& bend_axis) noexcept;

/// The largest share of the two bones' length the solver reaches (1 - 1e-4).
inline constexpr double kMaxLegReach = 1.0 - 1e-4;

}  // namespace decouple
