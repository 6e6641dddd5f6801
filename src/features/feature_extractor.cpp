#include "features/feature_extractor.h"

#include "motion/kinematics.h"
#include "motion/rest_pose.h"

#include <cmath>
#include <cstdio>
#include <sstream>

namespace decouple {

bool ContactFilter::update(bool raw) {
  if (!started_) {
    started_ = true;
    state_ = raw;
    pending_ = 0;
    return state_;
  }
  if (raw == state_) {
    pending_ = 0;
  } else if (++pending_ >= min_frames_) {
    state_ = raw;
    pending_ = 0;
  }
  return state_;
}

Eigen::Vector3d head_top(const Skeleton& skeleton, int head) {
  const Joint& joint = skeleton.joints[head];
  if (joint.end_site) return *joint.end_site;
  // glTF has no End Sites and Blender's exporters drop the BVH's; without this the same clip
  // read from a .glb measures 6 % shorter (CMU 02_01: 144.8 units against 154.0), and every
  // feature normalised by the height moves with it. Only the head is continued: a toe continued
  // along its bone would dip below the floor.
  if (joint.parent >= 0 && skeleton.children(head).empty()) return joint.offset;
  return Eigen::Vector3d::Zero();
}

Result<ActorScale> rest_actor_scale(const Skeleton& skeleton, const FeatureSettings& settings) {
  const RestPoseFacts rest = rest_pose_facts(skeleton, settings.up);
  if (!rest.upright)
    return error_at("features",
                    "the skeleton's rest pose (all rotations zero) does not stand upright along the up "
                    "axis, so it cannot give the actor's height");
  ActorScale scale{rest.height, rest.hips_height};
  if (const int head = skeleton.find(settings.joints.head); head >= 0) {
    const int up = static_cast<int>(settings.up);
    const std::vector<Eigen::Vector3d> p = rest_positions(skeleton);
    const double lowest = p[rest.hips_joint][up] - rest.hips_height;
    scale.height = std::max(scale.height, (p[head] + head_top(skeleton, head))[up] - lowest);
  }
  return scale;
}

Result<FeatureExtractor> FeatureExtractor::create(const FeatureSettings& settings, const Skeleton& skeleton, double frame_time,
                                                  double floor_height, const ActorScale& scale) {
  DECOUPLE_RETURN_IF_ERROR(settings.validate());
  if (!(frame_time > 0.0)) return error_at("features", "frame time must be positive");
  FeatureExtractor x;
  x.settings_ = settings;
  x.skeleton_ = skeleton;
  x.dt_ = frame_time;
  x.floor_ = floor_height;
  x.dimension_ = settings.dimension();
  auto joint = [&](const std::string& name, const char* key, int& out) -> Status {
    out = skeleton.find(name);
    if (out < 0) return error_at("features", "joint '" + name + "' (features.joints." + key + ") is not in the skeleton");
    return Status::success();
  };
  const FeatureJoints& j = settings.joints;
  DECOUPLE_RETURN_IF_ERROR(joint(j.hips, "hips", x.hips_));
  if (settings.thigh_orientation) {
    DECOUPLE_RETURN_IF_ERROR(joint(j.left_thigh, "left_thigh", x.thigh_[0]));
    DECOUPLE_RETURN_IF_ERROR(joint(j.right_thigh, "right_thigh", x.thigh_[1]));
  }
  if (settings.footsteps || settings.air_time) {
    DECOUPLE_RETURN_IF_ERROR(joint(j.left_ankle, "left_ankle", x.ankle_[0]));
    DECOUPLE_RETURN_IF_ERROR(joint(j.right_ankle, "right_ankle", x.ankle_[1]));
    DECOUPLE_RETURN_IF_ERROR(joint(j.left_toe, "left_toe", x.toe_[0]));
    DECOUPLE_RETURN_IF_ERROR(joint(j.right_toe, "right_toe", x.toe_[1]));
  }
  if (!(scale.height > 0.0) || !(scale.hips_height > 0.0))
    return error_at("features", "the actor's height and hips height must be positive");
  x.height_ = scale.height;
  x.rest_hips_height_ = scale.hips_height;
  x.window_ = std::max(1, static_cast<int>(std::lround(settings.velocity_window_s / frame_time)));
  const int min_frames = std::max(2, static_cast<int>(std::ceil(settings.contact_min_duration_s / frame_time - 1e-9)));
  x.filters_[0] = ContactFilter(min_frames);
  x.filters_[1] = ContactFilter(min_frames);
  x.slot_ = skeleton.translation_slots();
  x.floor_contact_ = FloorContact(skeleton, settings);
  x.positions_.resize(skeleton.size());
  x.globals_.resize(skeleton.size());
  x.hips_history_.resize(x.window_ + 1);
  return x;
}

void FeatureExtractor::reset() {
  frames_ = 0;
  filters_[0].reset();
  filters_[1].reset();
  air_[0] = air_[1] = 0.0;
}

Quat FeatureExtractor::heading_of(const Quat& hips_global) const {
  // Hips pointing straight up or down have no heading; core's heading_of keeps the rest heading
  // rather than a meaningless one (this happens only in handstands and falls).
  return decouple::heading_of(hips_global, settings_.up, settings_.forward);
}

FloorContact::FloorContact(const Skeleton& skeleton, const FeatureSettings& settings)
    : left_toe_(skeleton.find(settings.joints.left_toe)),
      right_toe_(skeleton.find(settings.joints.right_toe)),
      joints_(skeleton.size()),
      up_(static_cast<int>(settings.up)) {}

double FloorContact::height(const Eigen::Vector3d* positions) const {
  if (left_toe_ >= 0 && right_toe_ >= 0) return std::min(positions[left_toe_][up_], positions[right_toe_][up_]);
  double low = positions[0][up_];
  for (int j = 1; j < joints_; ++j) low = std::min(low, positions[j][up_]);
  return low;
}

std::vector<int> FloorContact::joints(const Skeleton& skeleton) const {
  std::vector<char> wanted(skeleton.size(), left_toe_ >= 0 && right_toe_ >= 0 ? 0 : 1);
  for (int toe : {left_toe_, right_toe_})
    for (int j = toe; j >= 0 && !wanted[j]; j = skeleton.joints[j].parent) wanted[j] = 1;
  std::vector<int> out;
  for (int j = 0; j < skeleton.size(); ++j)
    if (wanted[j]) out.push_back(j);
  return out;
}

double FeatureExtractor::contact_height(const Quat* rotations, const Eigen::Vector3d* translations) noexcept {
  forward_kinematics_local(skeleton_, slot_, rotations, translations, positions_.data(), globals_.data());
  return floor_contact_.height(positions_.data());
}

void FeatureExtractor::push(const Quat* rotations, const Eigen::Vector3d* translations, float* out) noexcept {
  forward_kinematics_local(skeleton_, slot_, rotations, translations, positions_.data(), globals_.data());
  const int up = static_cast<int>(settings_.up);
  const Quat heading_inv = settings_.heading_frame ? heading_of(globals_[hips_]).conjugate() : Quat::Identity();
  const Eigen::Vector3d hips = positions_[hips_];
  const int ring = window_ + 1;
  const Eigen::Vector3d& previous = hips_history_[(frames_ + ring - 1) % ring];
  int k = 0;

  if (settings_.hips_velocity) {
    const Eigen::Vector3d v = frames_ == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d((hips - previous) / dt_);
    const Eigen::Vector3d h = heading_inv * v / height_;
    for (int a = 0; a < 3; ++a) out[k++] = static_cast<float>(h[a]);
  }
  if (settings_.hips_velocity_average) {
    // Mean velocity over the window = displacement over it; shorter at the start of a clip.
    const long span = std::min<long>(frames_, window_);
    const Eigen::Vector3d& oldest = hips_history_[(frames_ + ring - span) % ring];
    const Eigen::Vector3d v = span == 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d((hips - oldest) / (span * dt_));
    const Eigen::Vector3d h = heading_inv * v / height_;
    for (int a = 0; a < 3; ++a) out[k++] = static_cast<float>(h[a]);
  }
  hips_history_[frames_ % ring] = hips;

  {
    // Contacts are tracked even when neither footsteps nor air time is a feature: edits pin the
    // feet during them (runtime/foot_fix.h).
    for (int foot = 0; foot < 2; ++foot) {
      const Eigen::Vector3d& ankle = positions_[ankle_[foot]];
      const Eigen::Vector3d& toe = positions_[toe_[foot]];
      const double ankle_speed = frames_ == 0 ? 0.0 : (ankle - prev_ankle_[foot]).norm() / dt_;
      const double toe_speed = frames_ == 0 ? 0.0 : (toe - prev_toe_[foot]).norm() / dt_;
      // A foot already down is judged against relaxed thresholds (hysteresis).
      const double scale = filters_[foot].state() && frames_ > 0 ? settings_.contact_hysteresis : 1.0;
      const double speed_limit = scale * settings_.contact_speed * height_;
      const bool toe_down = toe[up] - floor_ < scale * settings_.toe_height * height_ && toe_speed < speed_limit;
      const bool heel_down = ankle[up] - floor_ < scale * settings_.ankle_height * height_ && ankle_speed < speed_limit;
      raw_[foot] = toe_down || heel_down;
      const bool down = filters_[foot].update(raw_[foot]);
      air_[foot] = down || frames_ == 0 ? 0.0 : std::min(settings_.air_time_cap_s, air_[foot] + dt_);
      prev_ankle_[foot] = ankle;
      prev_toe_[foot] = toe;
    }
    if (settings_.footsteps)
      for (int foot = 0; foot < 2; ++foot) out[k++] = filters_[foot].state() ? 1.0f : 0.0f;
    if (settings_.air_time)
      for (int foot = 0; foot < 2; ++foot) out[k++] = static_cast<float>(air_[foot]);
  }
  if (settings_.hips_height) out[k++] = static_cast<float>((hips[up] - floor_) / rest_hips_height_);
  if (settings_.thigh_orientation) {
    for (int side = 0; side < 2; ++side) {
      const Quat q = canonical(heading_inv * globals_[thigh_[side]]);
      out[k++] = static_cast<float>(q.w());
      out[k++] = static_cast<float>(q.x());
      out[k++] = static_cast<float>(q.y());
      out[k++] = static_cast<float>(q.z());
    }
  }
  ++frames_;
}

}  // namespace decouple
