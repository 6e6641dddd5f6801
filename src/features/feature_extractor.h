#pragma once
// The streaming dynamics-feature extractor: one frame in, one feature vector out, causally (a
// frame's features depend only on it and earlier frames). The whole-clip driver
// (clip_features.h) feeds clips through this same class, so offline and live features agree to
// the bit.

#include "features/feature_settings.h"
#include "motion/skeleton.h"

#include <array>
#include <vector>

namespace decouple {

/// Per-foot contact state with a continuity filter: the raw Lee et al. test must hold (or fail)
/// for `min_frames` consecutive frames before the state changes.
class ContactFilter {
 public:
  explicit ContactFilter(int min_frames = 2) : min_frames_(min_frames) {}
  /// Feeds one raw decision; returns the filtered state. The first call adopts the raw state.
  bool update(bool raw);
  bool state() const { return state_; }
  void reset() { started_ = false; }

 private:
  int min_frames_;
  bool started_ = false, state_ = false;
  int pending_ = 0;  // consecutive frames disagreeing with state_
};

/// The actor's size that features are normalised by (file units).
struct ActorScale {
  double height = 0.0;       ///< standing height
  double hips_height = 0.0;  ///< hips above the floor when standing (T-pose)
};

/// Where the top of the head is from the joint `head` in its rest frame (file units): its End
/// Site, or, when the chain ends at the head without one (glTF, FBX), its own bone continued.
Eigen::Vector3d head_top(const Skeleton& skeleton, int head);

/// The actor's scale from the rest pose, when it stands upright along the up axis (CMU: yes);
/// the height reaches at least the top of the head (head_top of features.joints.head);
/// an error otherwise (Bandai's zero pose lies along X): see estimate_actor_scale for clips.
Result<ActorScale> rest_actor_scale(const Skeleton& skeleton, const FeatureSettings& settings);

/// What stands on the floor in a pose: the lower of the two toe joints the settings name, or the
/// lowest joint when the skeleton lacks them. The per-frame measure behind both the offline floor
/// estimate and a live stream's first-frame floor; the joints are looked up once, here.
class FloorContact {
 public:
  FloorContact() = default;
  FloorContact(const Skeleton& skeleton, const FeatureSettings& settings);
  /// Its height along the up axis (file units); `positions` [joints] global, from forward kinematics.
  double height(const Eigen::Vector3d* positions) const;
  /// The joints whose positions height() reads, with their ancestors (every joint without both
  /// toes): what a pass that only wants the floor must decode. Ascending.
  std::vector<int> joints(const Skeleton& skeleton) const;

 private:
  int left_toe_ = -1, right_toe_ = -1, joints_ = 0, up_ = 1;
};

class FeatureExtractor {
 public:
  /// Checks that the skeleton has the joints the settings name. `frame_time` in seconds;
  /// `floor_height` is the floor's coordinate along the up axis and `scale` the actor's size, in
  /// file units (for a whole clip: estimate_floor_height and estimate_actor_scale).
  static Result<FeatureExtractor> create(const FeatureSettings& settings, const Skeleton& skeleton, double frame_time, double floor_height,
                                         const ActorScale& scale);

  int dimension() const { return dimension_; }
  const FeatureSettings& settings() const { return settings_; }
  double actor_height() const { return height_; }

  /// Consumes the next frame: `rotations` [joints] local rotations, `translations` [joints with
  /// position channels] in slot order (Clip layout). Writes dimension() values to `out`. Does not
  /// allocate.
  void push(const Quat* rotations, const Eigen::Vector3d* translations, float* out) noexcept;
  /// Filtered contact of foot 0 (left) or 1 (right) after the last push.
  bool contact(int foot) const { return filters_[foot].state(); }
  /// Raw (unfiltered) contact test of the last push.
  bool raw_contact(int foot) const { return raw_[foot]; }
  /// Forgets all history (the next push is a first frame).
  void reset();

  /// The floor's coordinate along the up axis (file units), fixed at create or moved here: a live
  /// stream learns its floor from its first frame, before pushing it.
  double floor_height() const { return floor_; }
  void set_floor_height(double floor_height) { floor_ = floor_height; }
  /// FloorContact height of one pose (same layout as push): the floor a live stream assumes from
  /// its first frame when none is given. Does not allocate.
  double contact_height(const Quat* rotations, const Eigen::Vector3d* translations) noexcept;

 private:
  FeatureExtractor() = default;
  // The rotation about the up axis that the hips face along (heading), from their global rotation.
  Quat heading_of(const Quat& hips_global) const;

  FeatureSettings settings_;
  Skeleton skeleton_;
  std::vector<int> slot_;
  int dimension_ = 0;
  double dt_ = 0.0, floor_ = 0.0, height_ = 1.0, rest_hips_height_ = 1.0;
  int hips_ = 0, thigh_[2] = {0, 0}, ankle_[2] = {0, 0}, toe_[2] = {0, 0};
  int window_ = 1;  // frames in the averaging window
  FloorContact floor_contact_;

  // State
  long frames_ = 0;
  std::vector<Eigen::Vector3d> hips_history_;  // ring buffer of window_ + 1 hips positions
  Eigen::Vector3d prev_ankle_[2], prev_toe_[2];
  ContactFilter filters_[2];
  bool raw_[2] = {false, false};
  double air_[2] = {0.0, 0.0};
  // Scratch for forward kinematics (sized at creation).
  std::vector<Eigen::Vector3d> positions_;
  std::vector<Quat> globals_;
};

}  // namespace decouple
