#pragma once
// Foot clean-up after an edit: while the clip that gives an edit its body mechanics (its
// "source": the input of modulate and split, the mechanics clip of mix, the naive blend of blend)
// has a foot on the ground, the edit's foot follows the source's foot, so a planted foot stays
// planted and nothing slides that did not slide before.
//
// Per foot, from the frame its contact starts (the feature extractor's footsteps on the source):
// the target is where the edit's foot is at that frame, then moves as the source's foot moves
// (the ball of the foot, i.e. the toe joint, and the foot's orientation, frame to frame), so the
// pin starts where the foot is and holds it as the source holds its own: a heel lifts about the
// ball of the foot as the source's does. The leg reaches the target by two-bone IK
// (motion/two_bone_ik.h: thigh, knee, ankle; knee direction kept) and the foot takes the target's
// orientation; the weight of the correction eases in over `ease_s` after the contact starts and out
// over `ease_s` after it ends, so nothing pops. The hips are never moved. It is causal (each frame
// needs only that frame and earlier ones), so a live stream runs the same code.

#include "features/feature_settings.h"
#include "motion/clip.h"

#include <array>
#include <string>
#include <vector>

namespace decouple {

struct FootFixOptions {
  double ease_s = 0.1;                   ///< seconds the correction takes to ease in after a contact starts, and out after it ends
  std::array<bool, 2> legs{true, true};  ///< left, right: legs to fix (an edit that left a leg alone leaves it alone)
};

class FootFix {
 public:
  /// For clips on `skeleton` at `frame_time` seconds per frame. The legs are the ankle joints the
  /// feature settings name (features.joints.*_ankle), their parents (knees) and grandparents
  /// (thighs). Error naming `source` when a joint is missing or an ankle has no knee and thigh above it.
  static Result<FootFix> create(const Skeleton& skeleton, const FeatureSettings& settings, double frame_time, const FootFixOptions& options,
                                const std::string& source);

  /// Where a foot of the source is in one frame (world, clip units): the point held on the floor
  /// (the ball of the foot) and the foot's orientation.
  struct FootState {
    Eigen::Vector3d point = Eigen::Vector3d::Zero();
    Quat orientation = Quat::Identity();
  };

  /// One frame. `rotations` [joints] local rotations of the edit, changed in place on the thigh,
  /// knee and ankle of a leg being pinned; `translations` its translations (Clip layout of one
  /// frame). `source_rotations` and `source_translations` are the source's frame, `contact` its
  /// footsteps (left, right). Does not allocate.
  void push(Quat* rotations, const Eigen::Vector3d* translations, const Quat* source_rotations, const Eigen::Vector3d* source_translations,
            const std::array<bool, 2>& contact) noexcept;
  /// The same with the source's feet given (left, right): for a source that is no single pose,
  /// such as a transition between two clips. Only their motion from frame to frame is used.
  void push(Quat* rotations, const Eigen::Vector3d* translations, const std::array<FootState, 2>& source_feet,
            const std::array<bool, 2>& contact) noexcept;
  /// The feet of a pose on the skeleton (for the push above). Does not allocate.
  std::array<FootState, 2> feet_of(const Quat* rotations, const Eigen::Vector3d* translations) noexcept;
  /// The correction's weight on foot 0 (left) or 1 (right) after the last push, in [0, 1].
  double weight(int foot) const { return feet_[foot].weight; }
  /// Forgets the history (the next push starts a take).
  void reset();

 private:
  FootFix() = default;
  struct Foot {
    int thigh = 0, knee = 0, ankle = 0;
    int toe = 0;                                           // the point held: the toe joint, or the ankle
    Eigen::Vector3d toe_offset = Eigen::Vector3d::Zero();  // the toe in the ankle's frame
    bool active = false;                                   // in a contact
    double ramp = 0.0;                                     // 0 .. 1, linear; the weight is its smoothstep
    double weight = 0.0;
    Eigen::Vector3d target = Eigen::Vector3d::Zero();
    Quat orientation = Quat::Identity();
    FootState last_source;
  };
  Skeleton skeleton_;
  std::vector<int> slot_;
  FootFixOptions options_;
  double step_ = 1.0;                                      // ramp change per frame
  Eigen::Vector3d rest_right_ = Eigen::Vector3d::UnitX();  // the body's right in the hips' frame
  int hips_ = 0;
  std::array<Foot, 2> feet_;
  bool started_ = false;
  std::vector<Eigen::Vector3d> positions_, source_positions_;
  std::vector<Quat> globals_, source_globals_;
};

/// The whole-clip clean-up: `edit` with its feet pinned during the contacts of `source` (same
/// skeleton, frames and rate), contacts detected on `source` with `settings` as the model's
/// features detect them (floor and actor size from the source clip). Errors name `source_name`.
Result<Clip> fix_feet(const Clip& edit, const Clip& source, const FeatureSettings& settings, const FootFixOptions& options,
                      const std::string& source_name);

/// The clean-up of a transition from clip `a` to clip `b` (a blend; same skeleton, frames and rate
/// as `edit`), `b_weight` [frames] how far it is from a (0) to b (1) at each frame. The source's
/// feet move as a's do times 1 - w plus as b's do times w, so a foot planted in both stays planted
/// through the transition, where a whole-pose blend of the two slides it; contacts are a's while
/// w < 0.5 and b's after.
Result<Clip> fix_feet(const Clip& edit, const Clip& a, const Clip& b, const std::vector<double>& b_weight, const FeatureSettings& settings,
                      const FootFixOptions& options, const std::string& source_name);

}  // namespace decouple
