#pragma once
// How well a clip's feet stay planted, and whether two clips step at the same times: the contact
// measures of the motion-generation and style-transfer literature, on any humanoid rig.
//
// Foot-skate ratio (after the motion-diffusion papers): for each pair of consecutive frames, a
// foot skates when its contact point (the ball of the foot: the toe joint, else the ankle) is
// within `contact_height_m` of the floor in both frames and its horizontal speed is above
// `speed_m_s`, both the raw speed over the pair and the speed of the mean velocity over
// `average_frames` pairs centred on it (so capture jitter, which goes back and forth, is no skate). The ratio is the share of frame
// pairs in which either foot skates. The floor is the clip's own (features/clip_features.h:
// estimate_floor_height) and the thresholds are converted to the clip's units and frame rate.
//
// Contact agreement: the feature extractor's footsteps of two clips frame by frame, one taken as
// the reference; precision, recall and F1 of the other's contacts.

#include "core/result.h"
#include "features/feature_settings.h"
#include "motion/clip.h"
#include "motion/rest_pose.h"

#include <array>
#include <limits>
#include <vector>

namespace decouple {

struct SkateSettings {
  double contact_height_m = 0.05;  ///< a foot this close to the floor (metres) may skate
  double speed_m_s = 0.5;          ///< horizontal speed above which a foot near the floor skates (metres per second)
  int average_frames = 5;          ///< frame pairs in the averaged speed (odd; 1 = the raw speed only)
  double units_per_metre = 0.0;    ///< the clip's length unit; 0 = from the actor's height (units_per_metre_of)
  /// The floor along the up axis (file units); NaN = the clip's own (estimate_floor_height). An
  /// edit is measured on its source's floor: lifting or sinking feet must not move the floor.
  double floor_height = std::numeric_limits<double>::quiet_NaN();
};

/// One foot over one frame pair, as the skate test saw it.
struct FootSample {
  float height_m = 0.0f;        ///< the higher of the two frames' heights above the floor (metres)
  float speed_m_s = 0.0f;       ///< horizontal speed over the pair (metres per second)
  float mean_speed_m_s = 0.0f;  ///< speed of the mean velocity over `average_frames` pairs
  bool skates = false;
};

struct FootSkate {
  double ratio = 0.0;                ///< frame pairs in which either foot skates / frame pairs
  std::array<double, 2> foot{0, 0};  ///< the same per foot (left, right)
  long frame_pairs = 0;
  double units_per_metre = 0.0;                    ///< as used
  double floor_height = 0.0;                       ///< clip units, along the up axis
  std::array<int, 2> contact_joint{-1, -1};        ///< the joint measured per foot
  std::array<std::vector<FootSample>, 2> samples;  ///< [foot][frame pair]: where each skate is, and why
};

/// The length units per metre of `clip`: units_per_metre_of its actor's height, measured above
/// `floor_height` (file units; NaN = the clip's own floor). Errors name `source`.
Result<double> clip_units_per_metre(const Clip& clip, const FeatureSettings& features, const std::string& source,
                                    double floor_height = std::numeric_limits<double>::quiet_NaN());

/// `joints` with every name the skeleton lacks replaced by the joint that plays its role on this
/// rig (motion/joint_map.h: LeftToeBase by mixamorig:LeftToeBase, LeftToe or toe_l, ...); names
/// no joint plays stay as they are.
/// A rig without toe joints gets its ankles as toes, so its feet are measured where it has them.
FeatureJoints joints_by_role(const Skeleton& skeleton, const FeatureJoints& joints = {});

/// The foot-skate ratio of `clip` (at least 2 frames). `features` gives the joints (read by role
/// where the clip names them otherwise) and the up axis. Error naming `source` for a clip too short
/// or without feet.
Result<FootSkate> foot_skate(const Clip& clip, const FeatureSettings& features, const SkateSettings& settings, const std::string& source);

struct ContactF1 {
  double precision = 0.0, recall = 0.0, f1 = 0.0;             ///< of `other`'s contacts against the reference's (1 when neither has any)
  long reference_contacts = 0, other_contacts = 0, both = 0;  ///< foot-frames
  long frames = 0;                                            ///< compared (the shorter clip's)
};

/// Footsteps of `other` against `reference` (same frame rate: callers resample), frame by frame
/// over the shorter clip, each clip's contacts from the features' detector with its own floor and
/// size. Errors name `source`.
Result<ContactF1> contact_f1(const Clip& reference, const Clip& other, const FeatureSettings& features, const std::string& source);

}  // namespace decouple
