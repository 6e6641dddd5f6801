#pragma once
// The decoupling math of design.md step 8, per joint, on local rotations (core/quaternion.h
// conventions). This ordering is the project's definition, the same everywhere:
//
//   E  = O * B^-1                              (so O = E * B)
//   A  = clamp((tanh(angle(E)) * g)^b, 0, 1)   (activity; angle in radians; g = 2, b = 4)
//   E* = E^A                                   (slerp from identity by A)
//   B' = E*^-1 * O                             (so E* * B' = O exactly)
//
// O is the original rotation, B the network's (body mechanics) prediction.

#include "core/quaternion.h"
#include "decoupling/body_parts.h"
#include "motion/clip.h"

#include <string>
#include <vector>

namespace decouple {

/// Joints split together by split_joints (a CMU skeleton's 29 in one block).
constexpr int kSplitBlock = 32;

struct ActivityFilter {
  double gain = 2.0;      ///< g
  double exponent = 4.0;  ///< b
  /// A for an expressive residual of `angle` radians (in [0, pi]).
  double activity(double angle) const;
  /// The same for kSplitBlock angles at once.
  Eigen::Array<double, kSplitBlock, 1> activities(const Eigen::Array<double, kSplitBlock, 1>& angle) const;
};

/// One joint's layers.
struct JointLayers {
  Quat expression;  ///< E*
  Quat mechanics;   ///< B'
  double activity = 0.0;
};

/// Splits O given B for one joint: `original` O and `predicted` B are local rotations (unit
/// quaternions, core/quaternion.h conventions). It runs a whole block for one joint, so loops over
/// joints call split_joints instead.
JointLayers split_joint(const Quat& original, const Quat& predicted, const ActivityFilter& filter);

/// split_joint for `count` joints: out[i] from original[i] and predicted[i]. Faster per joint (the
/// angle, activity and partial rotation of a block of joints are computed together) and equal to
/// split_joint on each, which is this with count 1. Does not allocate.
/// `actor_inverse` ([count], may be null) removes an actor's constant (runtime/actor.h) before the
/// activity filter: the residual is C_i^-1 * O * B^-1 with actor_inverse[i] = C_i^-1, so a pose
/// that differs from B by the actor's constant alone has no expression; B' = E*^-1 O takes the
/// constant, and E* * B' = O still holds.
void split_joints(const Quat* original, const Quat* predicted, int count, const ActivityFilter& filter, JointLayers* out,
                  const Quat* actor_inverse = nullptr) noexcept;

/// The raw residual E = O * B^-1 of one joint, of `original` O and `predicted` B normalised (a
/// network's B is not unit): what an actor's constant and a take's posture are means of.
Quat raw_residual(const Quat& original, const Quat& predicted);

/// Both layers of a whole clip on its skeleton.
struct ClipLayers {
  Clip mechanics;                  ///< B': every joint B' except the root and hips, which keep O (their global transform)
  Clip expression;                 ///< E* on the rest pose: identity where there is no expression; root and hips of O
  Clip network;                    ///< the raw prediction B (root and hips of O), for inspection
  std::vector<float> activity;     ///< [frames * joints] A per joint (0 for root and hips)
  std::vector<int> global_joints;  ///< root and hips: copied from O in every layer
};

/// Builds the layers of `original` from the per-frame predictions `predicted` ([frames * joints]
/// local rotations; entries for the root and hips are ignored). `global_joints` lists the joints
/// copied from O unchanged (the root and the hips). `actor` ([joints] the actor's constant C_j,
/// [frames * joints] one per frame (a calibration that follows the motion), or empty for none) is
/// removed from the residual as split_joints says. Each of `posture_joints`
/// (joint indices) takes as its constant, in place of `actor`'s, the running mean of its own raw
/// residual over the frames so far, this one included (RunningRotationMean): a posture the take
/// holds (the fingers', SplitSettings::finger_posture). Frame by frame, so a stream
/// (LiveDecoupler::set_posture_joints) computes the same layers.
ClipLayers split_clip(const Clip& original, const std::vector<Quat>& predicted, const std::vector<int>& global_joints,
                      const ActivityFilter& filter, const std::vector<Quat>& actor = {}, const std::vector<int>& posture_joints = {});

/// How expressive each joint of a split clip is: the mean and the largest activity A over frames,
/// and the mean angle of E* (radians, 0 for the root and hips; on neutral motion it is what the method would wrongly call
/// expressiveness, so lower is better there).
struct JointActivity {
  std::string joint;
  double mean = 0.0, max = 0.0;
  double mean_angle = 0.0;
};
/// One entry per joint of `layers`, in skeleton order (root and hips have A = 0).
std::vector<JointActivity> activity_summary(const ClipLayers& layers);

/// activity_summary a frame at a time, for a take split as a stream; the same numbers.
class ActivitySummary {
 public:
  ActivitySummary(const Skeleton& skeleton, const std::vector<int>& global_joints);
  /// One frame: `activity` [joints] A per joint, `expression` [joints] E*'s local rotations.
  void add(const float* activity, const Quat* expression);
  std::vector<JointActivity> result() const;

 private:
  std::vector<std::string> names_;
  std::vector<char> global_;
  std::vector<double> sum_, top_, angle_;
  int frames_ = 0;
};

/// The additive layer's rotation of one joint, D = M^-1 O, what engines compose on top of a base
/// (result = base * D): `mechanics` M composed with it gives the original O.
inline Quat additive_rotation(const Quat& mechanics, const Quat& original) { return (mechanics.conjugate() * original).normalized(); }

/// E*^k * B' per joint: expressiveness scaled by `gain` (0.5 halves it, 1.5 exaggerates, 1 gives
/// back the original). Root and hips from `mechanics`.
Clip modulate(const ClipLayers& layers, double gain);
/// The same per joint: E*^k * B' with k = control.gain[j] on the joints `control` edits, and
/// E* * B' (the original, to rounding) on the others.
Clip modulate(const ClipLayers& layers, const JointControl& control);

/// E*_b * B'_a: the expression of one clip on the body mechanics of another, frame by frame (both
/// already the same length and rate, same skeleton). Root and hips from `mechanics`.
Clip mix(const ClipLayers& mechanics, const ClipLayers& expression);

/// One clip's expression in a mix, and its weight (the weights of a mix sum to 1).
struct ExpressionSource {
  const ClipLayers* layers = nullptr;
  double weight = 1.0;
};
/// Mix from several expression sources, per joint: E^k * B'_a where E is the weighted mean
/// rotation of the sources' E*_i (quat_mean: with weights 1, 0 it is the first source's E*, and
/// equal sources give that E*) and k = control.gain[j]. Joints `control` leaves out keep the
/// mechanics clip's own pose, E*_a * B'_a. Every clip the same length, rate and skeleton.
Clip mix(const ClipLayers& mechanics, const std::vector<ExpressionSource>& expression, const JointControl& control);

/// Asynchronous blend from clip A to clip B (same skeleton, length and rate): body mechanics
/// crosses over [mechanics_start, mechanics_end] seconds and expressiveness over
/// [expression_start, expression_end] (eased). Per joint O = E*(we) * E*(wm)^-1 * slerp(O_a, O_b, wm),
/// with E*(w) = slerp(E*_a, E*_b, w): equal windows give the naive whole-pose blend exactly, and
/// between the windows the clip is E*_a * B'_b (or E*_b * B'_a). Root and hips follow the mechanics
/// window. With `naive`, every joint takes slerp(O_a, O_b, wm).
/// The eased 0 -> 1 weight of a blend window at time `t` seconds: 0 before `start`, 1 after `end`
/// (smoothstep between; a step at `end` when the window is empty).
double blend_weight(double t, double start, double end);

Clip blend(const ClipLayers& a, const ClipLayers& b, double mechanics_start, double mechanics_end, double expression_start,
           double expression_end, bool naive);

}  // namespace decouple
