#include "runtime/edits.h"

#include "runtime/foot_fix.h"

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

Result<Clip> mix_splits(const ClipSplit& mechanics, const std::vector<std::pair<const ClipSplit*, double>>& expression,
                        const JointControl& control, bool foot_fix, const std::string& source) {
  std::vector<ExpressionSource> layers;
  for (const auto& [split, weight] : expression) {
    if (split->layers.mechanics.num_frames != mechanics.layers.mechanics.num_frames)
      return error_at(source, "every clip of a mix needs the mechanics clip's frames (match_timing, fit_length)");
    layers.push_back({&split->layers, weight});
  }
  Result<Clip> fixed = fixed_feet(mechanics, mix(mechanics.layers, layers, control), control.edited, foot_fix, source);
  if (!fixed) return fixed.status().error();
  return on_rig_keeping(mechanics, fixed.value(), control.edited);
}

Result<Clip> blend_splits(const ClipSplit& a, const ClipSplit& b, double mechanics_start, double mechanics_end, double expression_start,
                          double expression_end, bool naive, bool foot_fix, const std::string& source) {
  if (a.layers.mechanics.num_frames != b.layers.mechanics.num_frames)
    return error_at(source, "the two clips of a blend need the same frames (match_timing)");
  const Clip edit = blend(a.layers, b.layers, mechanics_start, mechanics_end, expression_start, expression_end, naive);
  if (!foot_fix) return a.mapped.on_rig(edit, a.input);
  std::vector<double> weight(edit.num_frames);
  for (int f = 0; f < edit.num_frames; ++f) weight[f] = blend_weight(f * edit.frame_time, mechanics_start, mechanics_end);
  Result<Clip> fixed = fix_feet(edit, a.mapped.clip, b.mapped.clip, a.features, b.features, weight, a.settings, FootFixOptions{}, source);
  if (!fixed) return fixed.status().error();
  return a.mapped.on_rig(fixed.value(), a.input);
}

}  // namespace decouple
