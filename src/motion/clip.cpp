#include "motion/clip.h"

#include <cassert>

namespace decouple {

Clip Clip::make(Skeleton skeleton, int frames, double frame_time) {
  Clip clip;
  clip.skeleton = std::move(skeleton);
  clip.frame_time = frame_time;
  clip.num_frames = frames;
  const int joints = clip.skeleton.size();
  clip.rotations.assign(static_cast<std::size_t>(frames) * joints, Quat::Identity());
  clip.translation_slot = clip.skeleton.translation_slots();
  clip.num_translated = clip.skeleton.translated_joint_count();
  clip.translations.resize(static_cast<std::size_t>(frames) * clip.num_translated);
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < joints; ++j)
      if (clip.translation_slot[j] >= 0) clip.set_local_translation(f, j, clip.skeleton.joints[j].offset);
  return clip;
}

void Clip::set_local_translation(int frame, int joint, const Eigen::Vector3d& t) {
  const int slot = translation_slot[joint];
  assert(slot >= 0 && "joint has no position channels");
  translations[static_cast<std::size_t>(frame) * num_translated + slot] = t;
}

}  // namespace decouple
