#pragma once
// Synthetic actors on the CMU skeleton: the same 31 joint names, hierarchy and channel order as the
// CMU clips in ../shared/mocap, with offsets built from body proportions and scaled per actor.
//
// The rest pose matches CMU's (all rotations zero): standing, facing +Z, left side towards +X, arms
// straight out sideways, each leg about 20 degrees out from vertical, feet pointing forward. Units
// are centimetres, Y up, so features and models see the same conventions as on real clips.

#include "motion/skeleton.h"

#include <string>

namespace decouple::synth {

/// An actor's build. Proportions multiply the segment lengths of a standard body (fractions of
/// stature after Winter, "Biomechanics and Motor Control of Human Movement", table 4.1).
struct ActorShape {
  double stature_cm = 170.0;  ///< standing height, sole to head top, with unit proportions
  double leg_scale = 1.0;     ///< thigh, shank
  double arm_scale = 1.0;     ///< upper arm, forearm, hand
  double torso_scale = 1.0;   ///< spine, neck, head
  double width_scale = 1.0;   ///< hip and shoulder width
};

/// The CMU-layout skeleton for `shape`. Always valid.
Skeleton make_cmu_skeleton(const ActorShape& shape);

/// Standing height of a skeleton made by make_cmu_skeleton with straight legs (sole to head top),
/// in cm. Differs from rest_pose_facts().height, which measures the CMU rest pose (legs splayed).
double standing_height(const Skeleton& skeleton);

}  // namespace decouple::synth
