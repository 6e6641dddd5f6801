#pragma once
// Settings of the dynamics features (design.md step 3): the `features:` section of a config. Each
// setting is declared once, in visit() (core/settings.h): key, range, unit, doc; the default is the
// member's initial value below.

#include "core/quaternion.h"
#include "core/result.h"
#include "core/settings.h"

#include <string>
#include <vector>

namespace decouple {

/// Which joints of the skeleton the features read. Defaults are the CMU names.
struct FeatureJoints {
  std::string hips = "Hips";
  std::string head = "Head";  ///< only used to measure the actor on skeletons whose rest pose is not upright
  std::string left_thigh = "LeftUpLeg", right_thigh = "RightUpLeg";  ///< joints whose rotation orients the thigh
  std::string left_ankle = "LeftFoot", right_ankle = "RightFoot";    ///< heel-side contact point
  std::string left_toe = "LeftToeBase", right_toe = "RightToeBase";  ///< ball-of-foot contact point

  /// The settings table (`features.joints.*`).
  void visit(SettingsVisitor& v);
};

struct FeatureSettings {
  // ---- switches: each feature can be left out --------------------------------------------------
  bool hips_velocity = true;          ///< 3 values: hips velocity now / actor height (1/s)
  bool hips_velocity_average = true;  ///< 3 values: over the last velocity_window_s / actor height (1/s)
  bool footsteps = true;              ///< 2 values: 1 when the left / right foot is on the ground
  bool air_time = true;               ///< 2 values: seconds since the foot last touched the ground
  bool hips_height = true;            ///< 1 value: hips height above the floor / rest-pose hips height
  bool thigh_orientation = true;      ///< 8 values: both thighs' global rotations, w x y z each
  /// Express velocities and thigh orientations in the heading frame (the hips' yaw about the up
  /// axis removed), so a walk north and a walk east give the same features. false keeps world axes.
  bool heading_frame = true;

  // ---- parameters ------------------------------------------------------------------------------
  double velocity_window_s = 1.0 / 3.0;  ///< averaging window (20 frames at 60 Hz, 10 at 30 Hz)
  /// Lee et al. 2002 contact test: a contact point is down when its height above the floor and
  /// its speed are both under thresholds, given as fractions of the actor's height.
  double toe_height = 0.025;    ///< ball of the foot: height threshold / actor height
  double ankle_height = 0.065;  ///< ankle (heel side): height threshold / actor height
  double contact_speed = 0.35;  ///< speed threshold in actor heights per second
  /// Hysteresis: a foot that is down stays down until its height or speed exceeds the thresholds
  /// times this factor (>= 1). 1 turns it off (the default: on the synthetic corpus it delays
  /// lift-off detection more than it removes flicker).
  double contact_hysteresis = 1.0;
  /// A contact or flight state must persist this long before the filter switches to it, which
  /// removes one-frame flickers. At least 2 frames; adds that many frames minus one of latency.
  double contact_min_duration_s = 0.03;
  double air_time_cap_s = 1.0;  ///< air time saturates here (seconds)
  Axis up = Axis::Y;            ///< up axis of the clips
  Axis forward = Axis::Z;       ///< facing direction of the rest pose
  FeatureJoints joints;

  /// Names of the feature vector's components, in order ("hips_velocity.x", ...).
  std::vector<std::string> names() const;
  /// Number of components (19 with every switch on).
  int dimension() const { return static_cast<int>(names().size()); }
  /// The settings table: every key of `features:`, in the order files list them.
  void visit(SettingsVisitor& v);
  /// Checks ranges and that the settings make sense together; the message names the setting as
  /// its YAML key: "features: error: features.toe_height: must be in (0, 0.5) actor heights, found 0.5".
  Status validate() const;
  /// A canonical text of every setting (for cache keys): the section as YAML.
  std::string fingerprint() const;
};

}  // namespace decouple
