#include "runtime/clip_split.h"

#include "core/file_io.h"
#include "core/text.h"
#include "decoupling/body_parts.h"
#include "motion/bvh.h"
#include "runtime/actor.h"
#include "runtime/foot_fix.h"

#include <algorithm>
#include <cstdio>

namespace decouple {

std::string ClipSplit::rig_name(int j) const {
  const int r = mapped.rig_joint(j);
  return r < 0 ? std::string() : input.skeleton.joints[r].name;
}

Status check_actor_size(const ActorConstants& actor, int joints, const std::string& source) {
  if (actor.empty()) return Status::success();
  std::vector<std::size_t> sizes = {actor.offset.size()};  // the calibration's, then each take's
  for (const std::vector<Quat>& take : actor.motion.offset) sizes.push_back(take.size());
  for (const std::size_t held : sizes)
    if (static_cast<int>(held) != joints)
      return error_at(source, "the actor calibration holds " + std::to_string(held) + " joints, the model " + std::to_string(joints));
  return Status::success();
}

namespace {

// The layers of `s` (input, mapping and features in place) from the network's B ([frames *
// joints] on the model's skeleton), then the foot fix: the part of a split that its settings
// change.
Status layer(ClipSplit& s, const std::vector<Quat>& b, const std::vector<int>& global, const SplitSettings& settings,
             const std::string& source) {
  const Clip& clip = s.mapped.clip;
  const std::vector<int> posture = settings.finger_posture_from_take ? finger_joints(clip.skeleton, global) : std::vector<int>{};
  const ActorConstants& actor = settings.actor;
  s.layers = split_clip(
      clip, b, global, settings.filter,
      actor.motion.empty() ? actor.offset : actor_per_frame(actor, s.features.values, s.features.frames, s.features.dimension), posture);
  if (!settings.foot_fix) {
    s.mechanics = s.layers.mechanics;
    return Status::success();
  }
  Result<Clip> fixed = fix_feet(s.layers.mechanics, clip, s.features, s.settings, FootFixOptions{}, source);
  if (!fixed) return fixed.status().error();
  s.mechanics = std::move(fixed).value();
  return Status::success();
}

}  // namespace

Result<ModelInput> model_input(const Decoupler& model, const Clip& input, const MapRequest& request, const std::string& source) {
  Result<ModelClip> mapped = model.on_model(input, request, source);
  if (!mapped) return mapped.status().error();
  Result<ClipFeatures> features = extract_clip_features(mapped.value().clip, model.model().features);
  if (!features) return located(source, features.status().error());
  return ModelInput{std::move(mapped).value(), std::move(features).value()};
}

Result<ClipSplit> split_whole_clip(const Decoupler& model, Clip input, const MapRequest& request, const SplitSettings& settings,
                                   const std::string& source) {
  DECOUPLE_RETURN_IF_ERROR(check_actor_size(settings.actor, model.model().skeleton.size(), source));
  Result<ModelInput> read = model_input(model, input, request, source);
  if (!read) return read.status().error();
  ClipSplit s;
  s.input = std::move(input);
  s.mapped = std::move(read.value().mapped);
  s.features = std::move(read.value().features);
  s.settings = model.model().features;
  const Clip& clip = s.mapped.clip;
  Result<std::vector<Quat>> b = model.predict(clip, s.features, source);
  if (!b) return b.status().error();
  DECOUPLE_RETURN_IF_ERROR(layer(s, b.value(), model.global_joints(clip.skeleton), settings, source));
  return s;
}

Result<ClipSplit> resplit(const ClipSplit& split, const SplitSettings& settings, const std::string& source) {
  DECOUPLE_RETURN_IF_ERROR(check_actor_size(settings.actor, split.mapped.clip.num_joints(), source));
  ClipSplit s;  // what the settings do not change; the layers are made anew
  s.input = split.input;
  s.mapped = split.mapped;
  s.features = split.features;
  s.settings = split.settings;
  DECOUPLE_RETURN_IF_ERROR(layer(s, split.layers.network.rotations, split.layers.global_joints, settings, source));
  return s;
}

Clip additive_layer(const Clip& mechanics, const Clip& original) {
  Clip d = original;
  for (std::size_t i = 0; i < d.rotations.size(); ++i) d.rotations[i] = additive_rotation(mechanics.rotations[i], original.rotations[i]);
  for (std::size_t i = 0; i < d.translations.size(); ++i) d.translations[i] = original.translations[i] - mechanics.translations[i];
  return d;
}

std::string frame_activity_header(const std::vector<std::pair<int, std::string>>& columns) {
  std::string header = "time_s";
  for (const auto& c : columns) header += "," + c.second;
  return header + '\n';
}

void append_frame_activity(std::string& out, double time_s, const float* activity,
                           const std::vector<std::pair<int, std::string>>& columns) {
  append_fixed(out, time_s, 5, false);
  for (const auto& c : columns) {
    out += ',';
    append_fixed(out, activity[c.first], 3, false);
  }
  out += '\n';
}

std::string activity_csv(const std::vector<JointActivity>& activity) {
  std::string csv = "joint,mean_activity,max_activity,mean_expression_deg\n";
  for (const JointActivity& a : activity) {
    if (a.joint.empty()) continue;
    char row[160];
    std::snprintf(row, sizeof row, "%s,%.4f,%.4f,%.3f\n", a.joint.c_str(), a.mean, a.max, a.mean_angle * kDegreesPerRadian);
    csv += row;
  }
  return csv;
}

std::vector<std::pair<std::string, double>> joint_expression_deg(const ClipSplit& s) {
  const std::vector<JointActivity> activity = activity_summary(s.layers);
  const std::vector<int>& global = s.layers.global_joints;
  std::vector<std::pair<std::string, double>> out;
  for (int j = 0; j < static_cast<int>(activity.size()); ++j)
    if (!s.rig_name(j).empty() && std::find(global.begin(), global.end(), j) == global.end())
      out.emplace_back(s.layers.mechanics.skeleton.joints[j].name, activity[j].mean_angle * kDegreesPerRadian);
  return out;
}

double mean_expression_deg(const ClipSplit& s) {
  const std::vector<std::pair<std::string, double>> joints = joint_expression_deg(s);
  double sum = 0.0;
  for (const auto& j : joints) sum += j.second;
  return joints.empty() ? 0.0 : sum / static_cast<double>(joints.size());
}

namespace {

// A per frame of every model joint a rig joint plays, but the root and hips (A = 0 there): the
// table `decouple view` colours E*'s joints by.
std::string frame_activity_table(const ClipSplit& s) {
  const ClipLayers& l = s.layers;
  const int joints = l.mechanics.num_joints();
  std::vector<std::pair<int, std::string>> columns;  // model joint, name on the input's rig
  for (int j = 0; j < joints; ++j)
    if (const std::string name = s.rig_name(j);
        !name.empty() && std::find(l.global_joints.begin(), l.global_joints.end(), j) == l.global_joints.end())
      columns.emplace_back(j, name);
  std::string table = frame_activity_header(columns);
  for (int f = 0; f < l.mechanics.num_frames; ++f)
    append_frame_activity(table, f * s.input.frame_time, &l.activity[static_cast<std::size_t>(f) * joints], columns);
  return table;
}

}  // namespace

Result<std::vector<JointActivity>> write_split_files(const ClipSplit& s, const SplitFiles& files) {
  if (!files.mechanics.empty() || !files.additive.empty()) {
    const Clip mechanics = s.mechanics_on_rig();
    if (!files.mechanics.empty()) DECOUPLE_RETURN_IF_ERROR(write_bvh(mechanics, files.mechanics));
    if (!files.additive.empty()) DECOUPLE_RETURN_IF_ERROR(write_bvh(additive_layer(mechanics, s.input), files.additive));
  }
  if (!files.expression.empty()) DECOUPLE_RETURN_IF_ERROR(write_bvh(s.expression_on_rig(), files.expression));
  if (!files.network.empty()) DECOUPLE_RETURN_IF_ERROR(write_bvh(s.network_on_rig(), files.network));
  if (!files.frame_activity.empty()) DECOUPLE_RETURN_IF_ERROR(write_file_atomically(files.frame_activity, frame_activity_table(s)));
  // On a mapped rig only the rig joints that play a model joint have an activity.
  std::vector<JointActivity> activity = activity_summary(s.layers);
  for (int j = 0; j < static_cast<int>(activity.size()); ++j) activity[j].joint = s.rig_name(j);
  if (!files.activity.empty()) DECOUPLE_RETURN_IF_ERROR(write_file_atomically(files.activity, activity_csv(activity)));
  return activity;
}

}  // namespace decouple
