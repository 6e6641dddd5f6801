#pragma once
// Clip: a skeleton and its motion, frame by frame.
//
// Storage is frame-major: the rotation of joint j at frame f is rotations[f * joints + j]. Local
// rotations are unit quaternions (convention in core/quaternion.h). Joints with position channels
// (always the root in CMU clips; every joint in the Bandai clips) have a local translation per
// frame that replaces their OFFSET; all other joints use their OFFSET in every frame.

#include "motion/skeleton.h"

#include <vector>

namespace decouple {

/// Frame times a clip may have, in seconds: 100 kHz to one frame a minute. Anything outside is a
/// damaged or mistyped file (a frame time of 1000 s, or 1e308, would make resampling allocate
/// gigabytes or print an infinite duration).
inline constexpr double kMinFrameTime = 1e-5;
inline constexpr double kMaxFrameTime = 60.0;

/// The most frames x joints a clip made by the tools (resampled, looped) may hold: 2^26, about
/// 2 GiB of rotations, above two hours at 120 Hz on a 60-joint rig. Checked before allocating.
inline constexpr double kMaxJointFrames = 67108864.0;

struct Clip {
  Skeleton skeleton;
  double frame_time = 1.0 / 120.0;  ///< seconds between frames (> 0)
  int num_frames = 0;
  /// [num_frames * joints] local joint rotations.
  std::vector<Quat> rotations;
  /// [joints]: for a joint with position channels, its column in a frame's translation block;
  /// -1 otherwise. Derived from the skeleton by Clip::make.
  std::vector<int> translation_slot;
  int num_translated = 0;  ///< joints with position channels
  /// [num_frames * num_translated] local translations (file units).
  std::vector<Eigen::Vector3d> translations;

  /// A clip of `frames` frames on `skeleton`: identity rotations and translations equal to the
  /// offsets (the rest pose in every frame). The skeleton should be valid.
  static Clip make(Skeleton skeleton, int frames, double frame_time);

  int num_joints() const { return skeleton.size(); }
  double frame_rate() const { return 1.0 / frame_time; }
  double duration() const { return num_frames * frame_time; }

  const Quat& rotation(int frame, int joint) const { return rotations[static_cast<std::size_t>(frame) * num_joints() + joint]; }
  Quat& rotation(int frame, int joint) { return rotations[static_cast<std::size_t>(frame) * num_joints() + joint]; }
  /// Local translation of `joint` at `frame`: its position channels, or its OFFSET.
  Eigen::Vector3d local_translation(int frame, int joint) const {
    const int slot = translation_slot[joint];
    return slot < 0 ? skeleton.joints[joint].offset : translations[static_cast<std::size_t>(frame) * num_translated + slot];
  }
  /// Sets the translation of a joint that has position channels (asserts that it has).
  void set_local_translation(int frame, int joint, const Eigen::Vector3d& t);
  /// The root's translation at `frame` (its position channels, or its OFFSET).
  Eigen::Vector3d root_position(int frame) const { return local_translation(frame, 0); }
};

}  // namespace decouple
