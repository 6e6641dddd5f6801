#include "features/feature_settings.h"

namespace decouple {

void FeatureJoints::visit(SettingsVisitor& v) {
  v.text("hips", hips, "hips joint: its velocity, height and heading");
  v.text("head", head, "head joint: used only to measure actors whose rest pose is not upright");
  v.text("left_thigh", left_thigh, "joint whose rotation orients the left thigh");
  v.text("right_thigh", right_thigh, "joint whose rotation orients the right thigh");
  v.text("left_ankle", left_ankle, "left heel-side contact point");
  v.text("right_ankle", right_ankle, "right heel-side contact point");
  v.text("left_toe", left_toe, "left ball-of-foot contact point");
  v.text("right_toe", right_toe, "right ball-of-foot contact point");
}

void FeatureSettings::visit(SettingsVisitor& v) {
  v.flag("hips_velocity", hips_velocity, "hips velocity at the latest instant (backward difference) / actor height");
  v.flag("hips_velocity_average", hips_velocity_average, "hips velocity averaged over the last `velocity_window_s` / actor height");
  v.flag("footsteps", footsteps,
         "per foot 1 when on the ground (Lee et al. 2002: height and speed under thresholds, then a continuity filter)");
  v.flag("air_time", air_time, "per foot, seconds since it last touched the ground, capped");
  v.flag("hips_height", hips_height, "hips height above the floor / the hips height of the rest (T-)pose");
  v.flag("thigh_orientation", thigh_orientation, "both thighs' global rotations (w x y z, canonical hemisphere)");
  v.flag("heading_frame", heading_frame,
         "velocities and thighs in the heading frame (the hips' yaw about the up axis removed); false keeps world axes, as the paper");
  v.number("velocity_window_s", velocity_window_s, Range::above(0, 10), "s", "averaging window (20 frames at 60 Hz, 10 at 30 Hz)");
  v.number("toe_height", toe_height, Range::open(0, 0.5), "actor heights", "ball-of-foot height threshold above the floor");
  v.number("ankle_height", ankle_height, Range::open(0, 0.5), "actor heights", "ankle (heel side) height threshold above the floor");
  v.number("contact_speed", contact_speed, Range::open(0, 10), "actor heights/s", "speed threshold for either contact point");
  v.number("contact_hysteresis", contact_hysteresis, Range::closed(1, 10), "",
           "a foot that is down stays down until a threshold times this is exceeded; 1 turns it off");
  v.number("contact_min_duration_s", contact_min_duration_s, Range::closed(0, 1), "s",
           "a new contact or flight state must last this long (at least 2 frames) before the filter takes it: one-frame flickers "
           "vanish, at one frame of latency");
  v.number("air_time_cap_s", air_time_cap_s, Range::above(0, 60), "s", "air time saturates here");
  v.choice("up_axis", up, "the clips' up axis");
  v.choice("forward_axis", forward, "the rest pose's facing direction");
  v.section("joints", joints, "the joints the features read (defaults: the CMU names)");
}

std::vector<std::string> FeatureSettings::names() const {
  std::vector<std::string> n;
  if (hips_velocity)
    for (int a = 0; a < 3; ++a) n.push_back(std::string("hips_velocity.") + enum_name(static_cast<Axis>(a)));
  if (hips_velocity_average)
    for (int a = 0; a < 3; ++a) n.push_back(std::string("hips_velocity_average.") + enum_name(static_cast<Axis>(a)));
  if (footsteps) {
    n.push_back("contact.left");
    n.push_back("contact.right");
  }
  if (air_time) {
    n.push_back("air_time.left");
    n.push_back("air_time.right");
  }
  if (hips_height) n.push_back("hips_height");
  if (thigh_orientation)
    for (const char* side : {"left", "right"})
      for (const char* c : {"w", "x", "y", "z"}) n.push_back(std::string("thigh_") + side + "." + c);
  return n;
}

Status FeatureSettings::validate() const {
  if (names().empty()) return error_at("features", "every feature is switched off");
  if (Status ranges = validate_settings(*this, "features"); !ranges.ok()) return error_at("features", ranges.message());
  if (up == forward) return error_at("features", "features.forward_axis: must differ from the up axis");
  return Status::success();
}

std::string FeatureSettings::fingerprint() const { return "features/v2\n" + settings_yaml(*this); }

}  // namespace decouple
