#include "motion/two_bone_ik.h"

#include <algorithm>
#include <cmath>

namespace decouple {

LegSolution solve_two_bone_ik(const LegPose& leg, const Eigen::Vector3d& target, const Eigen::Vector3d& bend_axis) noexcept {
  LegSolution out{leg.hip_rotation, leg.knee_rotation, leg.ankle};
  const Eigen::Vector3d thigh = leg.knee - leg.hip, shin = leg.ankle - leg.knee;
  const double a = thigh.norm(), b = shin.norm();
  const Eigen::Vector3d to_target = target - leg.hip;
  const double reach = to_target.norm();
  if (a < 1e-12 || b < 1e-12 || reach < 1e-12 || !std::isfinite(reach)) return out;  // no leg, or a target on the hip
  // The knee's interior angle now and the one that puts the ankle at the target's distance. The
  // lower cap keeps the leg from folding flat, where its plane would be lost.
  const double d = std::clamp(reach, std::abs(a - b) + 1e-4 * (a + b), kMaxLegReach * (a + b));
  const Eigen::Vector3d to_hip = -thigh;
  Eigen::Vector3d axis = to_hip.cross(shin);
  const double bent_now = std::atan2(axis.norm(), to_hip.dot(shin));
  const double bent_wanted = std::acos(std::clamp((a * a + b * b - d * d) / (2.0 * a * b), -1.0, 1.0));
  if (axis.norm() < 1e-6 * a * b) {
    // Straight (or folded): the leg's plane is the one the body bends its knee in.
    const Eigen::Vector3d s = shin / b;
    axis = bend_axis - bend_axis.dot(s) * s;
    if (axis.norm() < 1e-9) axis = s.unitOrthogonal();
  }
  axis.normalize();
  // A rotation about (hip - knee) x (ankle - knee) opens the knee: by the change of angle.
  const Quat bend(Eigen::AngleAxisd(bent_wanted - bent_now, axis));
  const Eigen::Vector3d ankle = leg.knee + bend * shin;
  const Quat swing = Quat::FromTwoVectors(ankle - leg.hip, to_target);
  out.hip_rotation = (swing * leg.hip_rotation).normalized();
  out.knee_rotation = (swing * bend * leg.knee_rotation).normalized();
  out.ankle = leg.hip + swing * (ankle - leg.hip);
  return out;
}

}  // namespace decouple
