#include "runtime/live_session.h"

#include "decoupling/body_parts.h"

#include <algorithm>
#include <cmath>

namespace decouple {

bool live_needs_mapping(const Decoupler& model, const Skeleton& rig, const MapRequest& request) {
  return !request.joints.empty() || !model.check_skeleton(rig, "rig").ok();
}

Result<RigMapping> live_mapping(const Decoupler& model, const Clip& first, const MapRequest& request, const std::string& source) {
  Result<ModelClip> mapped = model.on_model(first, request, source);
  if (!mapped) return mapped.status().error();
  if (!mapped.value().mapping) return error_at(source, "the clip is on the model's skeleton: there is no mapping to make");
  return std::move(*mapped.value().mapping);
}

Result<LiveSession> LiveSession::create(const Decoupler& model, const Skeleton& rig, double frame_time, std::optional<RigMapping> mapping,
                                        const LiveSessionOptions& options, Sink sink, const std::string& source) {
  if (options.group < 1 || options.group > Network::kMaxFrames)
    return error_at(source, "a live session runs the network on 1 to " + std::to_string(Network::kMaxFrames) + " frames at once");
  if (options.latency_frames < 0) return error_at(source, "a live session cannot hold back a negative number of frames");
  if (!mapping) DECOUPLE_RETURN_IF_ERROR(model.check_body(rig, source));
  const Skeleton& on_model = mapping ? mapping->skeleton() : rig;
  Result<LiveDecoupler> live = LiveDecoupler::create(model, on_model, frame_time, options.floor, options.filter, source);
  if (!live) return live.status().error();
  DECOUPLE_RETURN_IF_ERROR(check_actor_size(options.actor, on_model.size(), source));
  if (options.finger_posture_from_take) live.value().set_posture_joints(finger_joints(on_model, model.global_joints(on_model)));
  live.value().set_actor(options.actor);
  LiveSession s(model, std::move(live).value());
  s.options_ = options;
  s.sink_ = std::move(sink);
  s.up_ = model.model().features.up;
  s.delay_ = options.latency_frames;
  if (options.foot_fix && options.layers.mechanics) {
    FootFixOptions fix_options;  // the whole-clip fix's ease and band; the look-ahead is what the latency allows
    Result<FootFix> fix = FootFix::create(on_model, model.model().features, frame_time, fix_options, source);
    if (!fix) return fix.status().error();
    s.fix_.emplace(std::move(fix).value());
    s.ahead_ = std::min(s.delay_, look_ahead_frames(fix_options, frame_time));
  }
  const Network& network = model.network();
  s.network_workspace_ = network.make_workspace();
  // Frames pushed but not yet out: a group waiting for the network, and the latency.
  s.held_.resize(static_cast<std::size_t>(s.delay_ + options.group));
  const int rig_translated = std::max(1, rig.translated_joint_count()), model_translated = std::max(1, on_model.translated_joint_count());
  for (Held& h : s.held_) {
    h.rig_rotations.resize(rig.size());
    h.rig_translations.resize(rig_translated);
    for (auto* v : {&h.model_rotations, &h.mechanics, &h.expression, &h.network}) v->resize(on_model.size());
    h.model_translations.resize(model_translated);
    h.features.resize(network.input_dim());
    h.pose.resize(network.output_dim());
    h.activity.resize(on_model.size());
  }
  s.feature_rows_.resize(options.group);
  s.pose_rows_.resize(options.group);
  s.identity_.assign(rig.size(), Quat::Identity());
  for (auto* v : {&s.out_mechanics_, &s.out_expression_, &s.out_network_}) v->resize(rig.size());
  s.out_translations_.resize(rig_translated);
  // Last: `on_model` is the mapping's skeleton until here.
  s.mapping_ = std::move(mapping);
  if (s.mapping_) s.workspace_ = s.mapping_->make_workspace();
  return s;
}

void LiveSession::push(const Quat* rotations, const Eigen::Vector3d* translations) {
  Held& h = at(pushed_);
  std::copy_n(rotations, h.rig_rotations.size(), h.rig_rotations.begin());
  std::copy_n(translations, h.rig_translations.size(), h.rig_translations.begin());
  if (mapping_) {
    mapping_->to_model_frame(rotations, translations, h.model_rotations.data(), h.model_translations.data(), workspace_);
  } else {
    std::copy_n(rotations, h.model_rotations.size(), h.model_rotations.begin());
    std::copy_n(translations, h.model_translations.size(), h.model_translations.begin());
  }
  // The features carry the stream's state (velocities, contacts), so they go frame by frame.
  live_.features(h.model_rotations.data(), h.model_translations.data(), h.features.data());
  h.contact = {live_.contact(0), live_.contact(1)};
  ++pushed_;
  if (pushed_ - processed_ == options_.group) run_pending();
}

void LiveSession::finish() {
  run_pending();
  for (long g = released_; g < processed_; ++g) release(g, processed_ - 1);
  live_.reset();
  if (fix_) fix_->reset();
  pushed_ = processed_ = released_ = 0;
}

// The network on the frames pushed since the last run, each frame's layers, then every frame whose
// latency has passed out through the sink.
void LiveSession::run_pending() {
  const int n = static_cast<int>(pushed_ - processed_);
  if (n == 0) return;
  for (int k = 0; k < n; ++k) {
    Held& h = at(processed_ + k);
    feature_rows_[k] = h.features.data();
    pose_rows_[k] = h.pose.data();
  }
  model_.network().run_frames(n, feature_rows_.data(), pose_rows_.data(), network_workspace_);
  if (fix_) fix_->set_floor(up_, live_.floor_height(), live_.actor_height());  // known from the first frame on
  for (int k = 0; k < n; ++k, ++processed_) {
    Held& h = at(processed_);
    live_.layers(h.model_rotations.data(), h.pose.data(), h.mechanics.data(), h.expression.data(), h.features.data());
    if (options_.layers.network) live_.network_pose(h.model_rotations.data(), h.network.data());
    live_.activity(h.activity.data());
    if (fix_) {
      h.feet = fix_->feet_of(h.model_rotations.data(), h.model_translations.data());
      h.wanted = fix_->wanted(h.feet, h.contact);
    }
    if (processed_ >= delay_) release(processed_ - delay_, processed_);
  }
}

// Frame `g`, whose frames up to `last` have their layers: its feet fixed, its layers onto the rig,
// out through the sink.
void LiveSession::release(long g, long last) {
  Held& h = at(g);
  if (fix_) {
    const std::array<double, 2> wanted = wanted_ahead(g, last, ahead_, [&](long k) { return at(k).wanted; });
    fix_->push_toward(h.mechanics.data(), h.model_translations.data(), h.feet, wanted);
  }
  LiveFrame out;
  out.index = g;
  out.input = h.rig_rotations.data();
  out.activity = h.activity.data();
  out.expression_model = h.expression.data();
  out.features = h.features.data();
  const LiveLayers& wanted = options_.layers;
  if (!mapping_) {
    out.translations = h.rig_translations.data();
    if (wanted.mechanics) out.mechanics = h.mechanics.data();
    if (wanted.expression) out.expression = h.expression.data();
    if (wanted.network) out.network = h.network.data();
  } else {
    // Rig joints the model lacks: the input's rotation in B' and B, the identity in E*. Every
    // layer has the input's root, so the translations of one are those of all.
    auto back = [&](const std::vector<Quat>& layer, const Quat* rig_only, std::vector<Quat>& to) {
      mapping_->to_rig_frame(layer.data(), h.model_translations.data(), rig_only, h.rig_translations.data(), to.data(),
                             out_translations_.data(), workspace_);
      return to.data();
    };
    if (wanted.mechanics) out.mechanics = back(h.mechanics, h.rig_rotations.data(), out_mechanics_);
    if (wanted.expression) out.expression = back(h.expression, identity_.data(), out_expression_);
    if (wanted.network) out.network = back(h.network, h.rig_rotations.data(), out_network_);
    out.translations = out_translations_.data();
  }
  ++released_;
  if (sink_) sink_(out);
}

}  // namespace decouple
