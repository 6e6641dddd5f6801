#include "runtime/edits.h"

#include "core/text.h"
#include "runtime/foot_fix.h"

#include <cassert>
#include <cmath>

namespace decouple {

namespace {

// The foot clean-up of an edit of `source`'s layers on the model's skeleton: its feet follow the
// source's while they are down. Only legs the edit touched are fixed: a leg whose thigh, knee and
// ankle `edited` leaves alone keeps the input's pose.
Result<Clip> fixed_feet(const ClipSplit& source, const Clip& edit, const std::vector<char>& edited, bool enabled,
                        const std::string& source_name) {
  if (!enabled) return edit;
  const FeatureJoints& names = source.settings.joints;
  FootFixOptions options;
  const Skeleton& s = edit.skeleton;
  for (int side = 0; side < 2; ++side) {
    const int ankle = s.find(side == 0 ? names.left_ankle : names.right_ankle);
    bool touched = false;
    for (int j = ankle, k = 0; j >= 0 && k < 3; j = s.joints[j].parent, ++k) touched = touched || edited[j];
    options.legs[side] = touched;
  }
  return fix_feet(edit, source.mapped.clip, source.features, source.settings, options, source_name);
}

// `edit` (on the model's skeleton) on the input's rig, with the joints `edited` leaves out the input's.
Clip on_rig_keeping(const ClipSplit& split, const Clip& edit, const std::vector<char>& edited) {
  Clip out = split.mapped.on_rig(edit, split.input);
  split.mapped.keep_unedited(out, split.input, edited);
  return out;
}

}  // namespace

Result<JointControl> edit_control(const ClipSplit& s, const std::string& joints, const std::string& gains) {
  return read_joint_control(s.mapped.clip.skeleton, s.layers.global_joints, joints, gains, 1.0, 0.0, 4.0,
                            s.mapped.rig_names(s.input.skeleton));
}

Result<Clip> modulate_split(const ClipSplit& split, const JointControl& control, bool foot_fix, const std::string& source) {
  // A gain of 1 gives the clip back (E* B' = O): such joints count as unedited, so neither the
  // foot fix nor rounding moves them.
  std::vector<char> changed = control.edited;
  for (std::size_t j = 0; j < changed.size(); ++j) changed[j] = changed[j] && control.gain[j] != 1.0;
  Result<Clip> fixed = fixed_feet(split, modulate(split.layers, control), changed, foot_fix, source);
  if (!fixed) return fixed.status().error();
  return on_rig_keeping(split, fixed.value(), changed);
}

Result<std::vector<double>> mix_weights(const std::vector<double>& weights, const std::vector<std::string>& names,
                                        const std::string& what) {
  assert(names.size() == weights.size());
  double total = 0.0;
  for (std::size_t i = 0; i < weights.size(); ++i) {
    if (!(weights[i] >= 0.0 && weights[i] <= 1.0))
      return error_at("mix", names[i] + ": weight " + number_text(weights[i]) + " must be from 0 to 1");
    total += weights[i];
  }
  if (weights.empty()) return error_at("mix", "give " + what + " clips to take the expressiveness from");
  // Weights written to a few decimals (three of 0.3333) sum to 1 within a thousandth; they are
  // then taken in proportion.
  if (std::abs(total - 1.0) > 1e-3) return error_at("mix", "the " + what + " weights sum to " + number_text(total) + ", not 1");
  std::vector<double> out = weights;
  for (double& w : out) w /= total;
  return out;
}

Result<Clip> mix_splits(const ClipSplit& mechanics, const std::vector<std::pair<const ClipSplit*, double>>& expression,
                        const JointControl& control, bool foot_fix, const std::string& source) {
  std::vector<ExpressionSource> layers;
  for (const auto& [split, weight] : expression) {
    if (split->layers.mechanics.num_frames != mechanics.layers.mechanics.num_frames)
      return error_at(source, "every clip of a mix needs the mechanics clip's frames (match_timing, fit_length)");
    // Each source may be split by its own performer's model (Python's Source); the layers combine
    // joint by joint, so those models must share the mechanics model's skeleton.
    if (!split->layers.mechanics.skeleton.same_hierarchy(mechanics.layers.mechanics.skeleton))
      return error_at(source, "an expression clip was split by a model on another skeleton than the mechanics clip's");
    layers.push_back({&split->layers, weight});
  }
  Result<Clip> fixed = fixed_feet(mechanics, mix(mechanics.layers, layers, control), control.edited, foot_fix, source);
  if (!fixed) return fixed.status().error();
  return on_rig_keeping(mechanics, fixed.value(), control.edited);
}

Status check_blend_windows(const BlendWindows& w, double last_frame_s, const std::string& mechanics_name,
                           const std::string& expression_name) {
  const std::pair<double, double> mechanics{w.mechanics_start, w.mechanics_end}, expression{w.expression_start, w.expression_end};
  for (const auto& [name, window] : {std::pair{&mechanics_name, mechanics}, {&expression_name, expression}}) {
    if (w.naive && name == &expression_name) continue;
    if (!(std::isfinite(window.first) && std::isfinite(window.second) && window.first >= 0 && window.second >= window.first))
      return error_at("blend", *name + " must be from T0 to T1 seconds with 0 <= T0 <= T1");
    if (window.first > last_frame_s)
      return error_at("blend", *name + " opens at " + fixed_text(window.first, 3) + " s, after the last frame (" +
                                   fixed_text(last_frame_s, 3) + " s): the blend would never reach clip B");
  }
  return Status::success();
}

Result<Clip> blend_splits(const ClipSplit& a, const ClipSplit& b, const BlendWindows& w, bool foot_fix, const std::string& source) {
  if (a.layers.mechanics.num_frames != b.layers.mechanics.num_frames)
    return error_at(source, "the two clips of a blend need the same frames (match_timing)");
  if (!b.layers.mechanics.skeleton.same_hierarchy(a.layers.mechanics.skeleton))
    return error_at(source, "clip B was split by a model on another skeleton than clip A's");
  const Clip edit = blend(a.layers, b.layers, w.mechanics_start, w.mechanics_end, w.expression_start, w.expression_end, w.naive);
  if (!foot_fix) return a.mapped.on_rig(edit, a.input);
  std::vector<double> weight(edit.num_frames);
  for (int f = 0; f < edit.num_frames; ++f) weight[f] = blend_weight(f * edit.frame_time, w.mechanics_start, w.mechanics_end);
  Result<Clip> fixed = fix_feet(edit, a.mapped.clip, b.mapped.clip, a.features, b.features, weight, a.settings, FootFixOptions{}, source);
  if (!fixed) return fixed.status().error();
  return a.mapped.on_rig(fixed.value(), a.input);
}

}  // namespace decouple
