#include "runtime/live_decoupler.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace decouple {

Result<LiveDecoupler> LiveDecoupler::create(const Decoupler& model, const Skeleton& skeleton, double frame_time,
                                            std::optional<double> floor_height, const ActivityFilter& filter, const std::string& source) {
  DECOUPLE_RETURN_IF_ERROR(model.check_skeleton(skeleton, source));
  if (floor_height && !std::isfinite(*floor_height)) return error_at(source, "the floor height must be a finite number");
  const ModelData& m = model.model();
  Result<ActorScale> scale = rest_actor_scale(skeleton, m.features);
  if (!scale) return located(source, scale.status().error());
  Result<FeatureExtractor> x = FeatureExtractor::create(m.features, skeleton, frame_time, floor_height.value_or(0.0), scale.value());
  if (!x) return located(source, x.status().error());

  LiveDecoupler live(model, std::move(x).value());
  live.workspace_ = model.network().make_workspace();
  live.filter_ = filter;
  live.joints_ = skeleton.size();
  live.fixed_floor_ = live.floor_known_ = floor_height.has_value();
  for (const std::string& name : m.pose_joints) live.pose_joints_.push_back(skeleton.find(name));
  const std::size_t n = live.pose_joints_.size();
  live.features_.resize(live.extractor_.dimension());
  live.pose_.resize(model.network().output_dim());
  live.originals_.resize(n);
  live.predictions_.resize(n);
  live.joint_layers_.resize(n);
  return live;
}

void LiveDecoupler::set_actor(const ActorConstants& actor) {
  actor_inverse_.clear();
  actor_ = actor.motion.empty() ? ActorConstants{} : actor;
  actor_frame_.assign(actor_.empty() ? 0 : joints_, Quat::Identity());
  actor_weights_.assign(actor_.motion.offset.size(), 0.0);
  if (actor.empty() && posture_.empty()) return;
  actor_inverse_.assign(pose_joints_.size(), Quat::Identity());
  if (actor.empty()) return;
  assert(static_cast<int>(actor.offset.size()) == joints_);
  for (std::size_t k = 0; k < pose_joints_.size(); ++k) actor_inverse_[k] = actor.offset[pose_joints_[k]].conjugate();
}

void LiveDecoupler::set_posture_joints(const std::vector<int>& joints) {
  posture_.clear();
  for (int k = 0; k < static_cast<int>(pose_joints_.size()); ++k)
    if (std::find(joints.begin(), joints.end(), pose_joints_[k]) != joints.end()) posture_.push_back(k);
  posture_means_.assign(posture_.size(), RunningRotationMean());
  if (!posture_.empty() && actor_inverse_.empty()) actor_inverse_.assign(pose_joints_.size(), Quat::Identity());
}

void LiveDecoupler::features(const Quat* rotations, const Eigen::Vector3d* translations, float* out) noexcept {
  if (!floor_known_) {
    extractor_.set_floor_height(extractor_.contact_height(rotations, translations));
    floor_known_ = true;
  }
  extractor_.push(rotations, translations, out);
  ++frames_;
}

void LiveDecoupler::push(const Quat* rotations, const Eigen::Vector3d* translations, Quat* mechanics, Quat* expression) noexcept {
  features(rotations, translations, features_.data());
  model_.network().run(features_.data(), pose_.data(), workspace_);
  layers(rotations, pose_.data(), mechanics, expression, features_.data());
}

void LiveDecoupler::layers(const Quat* rotations, const float* pose, Quat* mechanics, Quat* expression,
                           const float* frame_features) noexcept {
  const int n = static_cast<int>(pose_joints_.size());
  // Without the frame's features, the actor's overall constant.
  const bool follows = !actor_.empty() && frame_features;
  if (follows) actor_at(actor_, frame_features, actor_weights_.data(), actor_frame_.data());
  for (int k = 0; k < n; ++k) {
    originals_[k] = rotations[pose_joints_[k]];
    const float* q = &pose[4 * static_cast<std::size_t>(k)];
    predictions_[k] = quat_normalize(Quat(q[0], q[1], q[2], q[3]));  // the network's output is not unit
    if (!actor_.empty()) actor_inverse_[k] = (follows ? actor_frame_[pose_joints_[k]] : actor_.offset[pose_joints_[k]]).conjugate();
  }
  for (std::size_t p = 0; p < posture_.size(); ++p)
    actor_inverse_[posture_[p]] = posture_means_[p].push(raw_residual(originals_[posture_[p]], predictions_[posture_[p]])).conjugate();
  split_joints(originals_.data(), predictions_.data(), n, filter_, joint_layers_.data(),
               actor_inverse_.empty() ? nullptr : actor_inverse_.data());
  // The pose layout is every joint but the root and the hips, which stay O in both layers.
  if (mechanics) std::copy_n(rotations, joints_, mechanics);
  if (expression) std::copy_n(rotations, joints_, expression);
  for (int k = 0; k < n; ++k) {
    if (mechanics) mechanics[pose_joints_[k]] = joint_layers_[k].mechanics;
    if (expression) expression[pose_joints_[k]] = joint_layers_[k].expression;
  }
}

void LiveDecoupler::network_pose(const Quat* rotations, Quat* out) const noexcept {
  std::copy_n(rotations, joints_, out);
  for (std::size_t k = 0; k < pose_joints_.size(); ++k) out[pose_joints_[k]] = quat_normalize(predictions_[k]);
}

void LiveDecoupler::activity(float* out) const noexcept {
  std::fill_n(out, joints_, 0.0f);
  for (std::size_t k = 0; k < pose_joints_.size(); ++k) out[pose_joints_[k]] = static_cast<float>(joint_layers_[k].activity);
}

void LiveDecoupler::reset() {
  extractor_.reset();
  for (RunningRotationMean& m : posture_means_) m.reset();
  floor_known_ = fixed_floor_;
  frames_ = 0;
}

}  // namespace decouple
