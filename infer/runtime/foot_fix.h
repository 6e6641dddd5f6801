#pragma once
// Foot clean-up after an edit: while the clip that gives an edit its body mechanics (its
// "source": the input of modulate and split, the mechanics clip of mix, the naive blend of blend)
// has a foot on the ground, the edit's foot is where the source's is, so the feet stay where the
// mechanics put them and nothing slides that did not slide before.
//
// Per foot and frame a weight w in [0, 1] says how far the edit's foot goes to the source's. It
// follows the larger of
// - the source's footsteps (the feature extractor's detector): 1 while a foot is down, and
// - the floor proximity: 1 while the source's ball of the foot is in the lower half of the
//   `floor_band` above the floor, falling linearly to 0 across its upper half. A foot the detector
//   does not call down but the source has low (a slow roll onto the toes) is held too, and a
//   swinging foot is brought to the source's while it comes down through the band, in the air,
//   so it lands without sliding,
// through a ramp that moves at most 1 / (ease_s in frames) per frame, then smoothstep: the
// correction eases in over `ease_s` and out over `ease_s`, so nothing pops. A whole clip
// (fix_feet) looks ahead and starts each ease in that long before the source asks for it, so the
// foot is held by the time it lands; a stream eases in after.
// The foot's ball (the toe joint) and orientation go to the source's by w; the leg reaches them by
// two-bone IK (motion/two_bone_ik.h: thigh, knee, ankle; knee direction kept). The hips are the
// edit's and are never moved: they are the mechanics' in every edit, so the source's foot is in
// the leg's reach.
//
// Within the band the edit's feet also keep their clearance: its ball of the foot and heel (toe
// and ankle joints) are never lower than the source's, up to `floor_band`, so an expression that
// bends a leg cannot drag a swinging foot along the floor or through it. Above the band the
// expression moves the foot freely. It is causal (each frame needs only that frame and earlier
// ones), so a live stream runs the same code.

#include "features/clip_features.h"
#include "features/feature_settings.h"
#include "motion/clip.h"

#include <algorithm>
#include <array>
#include <string>
#include <vector>

namespace decouple {

struct FootFixOptions {
  double ease_s = 0.1;                   ///< seconds the correction takes to ease in after a contact starts, and out after it ends
  std::array<bool, 2> legs{true, true};  ///< left, right: legs to fix (an edit that left a leg alone leaves it alone)
  /// Height above the floor, in actor heights (0.06 = 10 cm for a 1.7 m actor), within which the
  /// source governs the edit's feet: the floor proximity pin and the clearance (see above). 0 turns
  /// both off (contacts alone). Needs the floor (FootFix::set_floor).
  double floor_band = 0.06;
  /// Whole clips only (fix_feet): start each ease in an ease's worth of frames before the source
  /// asks for it, so a foot is held by the time it lands. A stream cannot see ahead; false gives
  /// what a stream gives.
  bool look_ahead = true;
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
  /// such as a transition between two clips (where the feet are to go, world).
  void push(Quat* rotations, const Eigen::Vector3d* translations, const std::array<FootState, 2>& source_feet,
            const std::array<bool, 2>& contact) noexcept;
  /// How far the source asks to govern each foot in one frame (left, right; in [0, 1]): 1 during
  /// a contact, and the floor proximity (see above); 0 for a leg not being fixed.
  std::array<double, 2> wanted(const std::array<FootState, 2>& source_feet, const std::array<bool, 2>& contact) const noexcept;
  /// The push above with the wanted weights given (wanted(), or a clip's look-ahead of them): the
  /// weight then ramps toward them at the ease's rate.
  void push_toward(Quat* rotations, const Eigen::Vector3d* translations, const std::array<FootState, 2>& source_feet,
                   const std::array<double, 2>& wanted) noexcept;
  /// The feet of a pose on the skeleton (for the push above). Does not allocate.
  std::array<FootState, 2> feet_of(const Quat* rotations, const Eigen::Vector3d* translations) noexcept;
  /// The floor for the swing clearance: its coordinate along `up` and the actor's height, both in
  /// file units (ClipFeatures::floor_height and scale.height, or a live stream's once known).
  /// Until it is set, only contacts govern the feet (no floor proximity, no clearance).
  void set_floor(Axis up, double floor_height, double actor_height);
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
    double ramp = 0.0;                                     // follows the wanted weight, 0 .. 1; the weight is its smoothstep
    double weight = 0.0;
  };
  Skeleton skeleton_;
  std::vector<int> slot_;
  FootFixOptions options_;
  double step_ = 1.0;                                      // ramp change per frame
  Eigen::Vector3d rest_right_ = Eigen::Vector3d::UnitX();  // the body's right in the hips' frame
  int hips_ = 0;
  std::array<Foot, 2> feet_;
  bool floor_known_ = false;
  int up_ = 1;
  double floor_ = 0.0, band_ = 0.0;  // file units
  bool started_ = false;             // a frame of this take was pushed
  std::vector<Eigen::Vector3d> positions_, source_positions_;
  std::vector<Quat> globals_, source_globals_;
};

/// How many frames ahead a fix looks (FootFixOptions::look_ahead): an ease's worth, 0 without.
int look_ahead_frames(const FootFixOptions& options, double frame_time);

/// The look-ahead rule, the one place it is written: the weights frame `g` asks of the fix are the
/// largest each foot's weight `wanted_at(k)` (a std::array<double, 2>) takes over frames g to
/// min(g + ahead, last), the frames known. A whole clip knows them all; a stream that holds frames
/// back (runtime/live_session.h) knows as many as it holds.
template <class WantedAt>
std::array<double, 2> wanted_ahead(long g, long last, long ahead, const WantedAt& wanted_at) {
  std::array<double, 2> wanted = wanted_at(g);
  for (long k = g + 1; k <= g + ahead && k <= last; ++k) {
    const std::array<double, 2> later = wanted_at(k);
    for (int side = 0; side < 2; ++side) wanted[side] = std::max(wanted[side], later[side]);
  }
  return wanted;
}

/// The whole-clip clean-up: `edit` with its feet held to those of `source` (same skeleton, frames
/// and rate) as FootFix does, with the look-ahead a whole clip allows (options.look_ahead).
/// Contacts are detected on `source` with `settings` as the model's features detect them, and the
/// floor and actor size come from the source clip. Errors name `source_name`.
Result<Clip> fix_feet(const Clip& edit, const Clip& source, const FeatureSettings& settings, const FootFixOptions& options,
                      const std::string& source_name);

/// The same with the source's features given (extract_clip_features of `source` with `settings`,
/// as a split has them already): its contacts, floor and actor height are read from them.
Result<Clip> fix_feet(const Clip& edit, const Clip& source, const ClipFeatures& source_features, const FeatureSettings& settings,
                      const FootFixOptions& options, const std::string& source_name);

/// The clean-up of a transition from clip `a` to clip `b` (a blend; same skeleton, frames and rate
/// as `edit`), `b_weight` [frames] how far it is from a (0) to b (1) at each frame. The source's
/// foot is where a's and b's are, weighted, while the fix leaves it free; once held, it moves as
/// a's does times 1 - w plus as b's does times w (its height staying the weighted one), so a foot
/// planted in both stays planted through the transition, where a whole-pose blend of the two
/// slides it. Contacts are a's while w < 0.5 and b's after.
Result<Clip> fix_feet(const Clip& edit, const Clip& a, const Clip& b, const std::vector<double>& b_weight, const FeatureSettings& settings,
                      const FootFixOptions& options, const std::string& source_name);
/// The same with both clips' features given (`a_features` and `b_features`, which may be one
/// object when `a` and `b` are).
Result<Clip> fix_feet(const Clip& edit, const Clip& a, const Clip& b, const ClipFeatures& a_features, const ClipFeatures& b_features,
                      const std::vector<double>& b_weight, const FeatureSettings& settings, const FootFixOptions& options,
                      const std::string& source_name);

}  // namespace decouple
