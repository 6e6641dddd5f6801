#pragma once
// What a split removes of an actor (a calibration, runtime/actor.h): one constant C_j per model
// joint, or, from a calibration on several takes, each take's own constants blended frame by
// frame by how near the frame's motion is to each take's. A person's constant carries within a
// kind of motion and not across kinds (experiments/generalisation: a walk calibrated on a walk
// 1.64 -> 0.75 degrees, on a run 1.13 -> 4.35), so a calibration on a walk and a run should
// remove the walk's constant from walking frames and the run's from running ones. The motion is
// the hips' velocity features (now and over the features' window, per actor height), which tell
// a stand, a walk, a run and a dash apart on any rig. Eigen only.

#include "core/quaternion.h"

#include <string>
#include <vector>

namespace decouple {

/// Each take's constants and where its motion sits, for a calibration on several takes.
struct ActorMotion {
  std::vector<int> columns;                 ///< [K] indices into the model's feature vector of the motion features
  std::vector<double> scale;                ///< [K] each one's standard deviation over the takes' frames (features' units)
  std::vector<std::vector<double>> centre;  ///< [takes][K] each take's mean of them
  std::vector<std::vector<Quat>> offset;    ///< [takes][model joints] each take's own constants (the overall C_j where a take was left out)
  bool empty() const { return offset.empty(); }
};

/// What a split removes of an actor.
struct ActorConstants {
  std::vector<Quat> offset;  ///< [model joints] C_j over all the takes; empty for no actor
  ActorMotion motion;        ///< empty: C_j on every frame; else C_j(f) follows the motion (actor_at)
  /// [takes] how fast each calibration take moved (CalibrationTake::speed, actor heights a
  /// second), to warn about a clip unlike them all; empty when not known.
  std::vector<double> take_speeds;
  bool empty() const { return offset.empty(); }
};

/// The width of the Gaussian that weighs the takes, in standard deviations of the motion features.
/// Fixed before it was measured (experiments/generalisation/feature_offsets.py), not tuned.
constexpr double kActorMotionWidth = 1.0;

/// C_j(f) of one frame into `out` [model joints]: per joint the takes' constants averaged (the
/// normalised sum of their quaternions, signs matched to C_j) with weights exp(-d_t^2 / 2) over
/// the takes, d_t the distance of the frame's motion features from take t's mean in their
/// standard deviations (kActorMotionWidth). Without motion keys, C_j itself. `features` is the
/// frame's feature vector as the model computes it (ClipFeatures::values, LiveDecoupler::features);
/// `weights` is scratch of at least one entry per take. Does not allocate.
void actor_at(const ActorConstants& actor, const float* features, double* weights, Quat* out) noexcept;

/// A clip moves unlike a calibration take when its speed and the take's differ by both this
/// factor and kUnlikeSpeedMargin. On the shipped recipe's subject folds (seed 1), the 13 of 100
/// held-out neutral clips calibrated on such a take lost by it (4.16 to 5.04 degrees, 9 worse),
/// the 87 others gained (2.58 to 1.53, 4 worse; experiments/generalisation/results.md).
constexpr double kUnlikeSpeedRatio = 2.0;
constexpr double kUnlikeSpeedMargin = 0.25;  ///< actor heights a second: 0.43 m/s for a person of 1.7 m

/// The warning, naming `clip`, for a clip that moves at `speed` (motion_speed, actor heights a
/// second) when it moves unlike every take `actor` was calibrated on (kUnlikeSpeedRatio): a
/// person's constant carries within a kind of motion, not across kinds. "" when it moves like one
/// of them, for no actor, or when the takes' speeds are not known.
std::string unlike_every_take(const ActorConstants& actor, double speed, const std::string& clip);

/// The same warning for a person's model (runtime/adapt.h) whose adaptation takes moved at
/// `take_speeds` (Decoupler::adaptation_speeds): on the shipped recipe's subject folds (seed 1) the
/// 13 of 100 held-out neutral clips adapted to such a take split worse than with the model itself
/// (4.16 to 5.23 degrees), the 87 others better (2.58 to 0.96). "" when it moves like one of them or
/// no speeds are given.
std::string unlike_every_adaptation_take(const std::vector<double>& take_speeds, double speed, const std::string& clip);

/// actor_at for every frame: [frames * joints] from `features` [frames * dimension] (ClipFeatures).
std::vector<Quat> actor_per_frame(const ActorConstants& actor, const std::vector<float>& features, int frames, int dimension);

}  // namespace decouple
