#pragma once
// Whole clips into training arrays: dynamics features (through the streaming extractor, frame by
// frame) and pose vectors.

#include "features/feature_extractor.h"
#include "motion/clip.h"

#include <array>
#include <optional>
#include <string>
#include <vector>

namespace decouple {

/// The floor of a clip along the up axis: the level of the balls of the feet when they are down,
/// taken as the 5th percentile over frames of the lower toe joint (robust to the odd glitch; CMU
/// clips do not all stand on y = 0). File units.
double estimate_floor_height(const Clip& clip, const FeatureSettings& settings);
/// The same from the FloorContact height of every frame, in any order (a take read as a stream
/// keeps these 8 bytes a frame). Reorders `lows`; 0 when it is empty.
double floor_from_contact_heights(std::vector<double>& lows);

/// The actor's scale for a clip: from the rest pose when it stands upright (rest_actor_scale),
/// otherwise measured on the clip above `floor_height`: the 95th percentile over frames of the head
/// joint's height (plus head_top) and of the hips height, i.e. the body standing tall.
/// Error when neither works (no upright rest pose and no head joint).
Result<ActorScale> estimate_actor_scale(const Clip& clip, const FeatureSettings& settings, double floor_height);

struct ClipFeatures {
  int frames = 0;
  int dimension = 0;
  std::vector<float> values;              ///< [frames * dimension], names from settings.names()
  std::vector<std::uint8_t> raw_contact;  ///< [frames * 2] the unfiltered Lee et al. test, left/right
  std::vector<std::uint8_t> contact;      ///< [frames * 2] the filtered footsteps (whether or not the feature is on)
  double floor_height = 0.0;              ///< file units
  ActorScale scale;                       ///< what the features were normalised by
};

/// Features of every frame of `clip`, with the floor estimated from the clip. Errors come from
/// FeatureExtractor::create (missing joints, a rest pose that does not stand upright).
Result<ClipFeatures> extract_clip_features(const Clip& clip, const FeatureSettings& settings);

/// Share of frames each foot is on the ground (the filtered contact features), left then right;
/// nullopt when the footsteps feature is switched off.
std::optional<std::array<double, 2>> contact_fractions(const ClipFeatures& features, const FeatureSettings& settings);

/// Detected contacts against planned ones: foot-frames where they agree, out of all scored.
struct ContactAgreement {
  long agree = 0, total = 0;
};
/// Scores the contact features of `features` against `csv` ("frame,left,right" rows after a
/// header, as `decouple synth` writes contacts/NAME.csv; `source` names it in errors), frame by
/// frame over the shorter of the two. Error on a malformed row, no rows, or footsteps switched off.
Result<ContactAgreement> score_contacts(const ClipFeatures& features, const FeatureSettings& settings, const std::string& csv,
                                        const std::string& source);

/// Which joints make a pose vector and in what order: every joint but the root and the hips
/// (their transform is global position and heading), in skeleton order, 4 values each (w, x, y, z).
struct PoseLayout {
  std::vector<std::string> joints;
  std::vector<int> indices;  ///< into the skeleton the layout was made from

  static PoseLayout for_skeleton(const Skeleton& skeleton);
  int dimension() const { return 4 * static_cast<int>(joints.size()); }
  /// "LeftUpLeg.w", "LeftUpLeg.x", ...
  std::vector<std::string> names() const;
};

/// Pose vectors of every frame: [frames * layout.dimension()] local rotations, each on the
/// canonical hemisphere (w >= 0; see core/quaternion.h canonical), so one rotation always gives one
/// vector. The rule is continuous over time while a joint's rotation stays under 180 degrees from
/// rest, which holds for the CMU skeleton (its rest pose is a T-pose) except in capture glitches;
/// rigs whose rest pose is far from the motion (Bandai's bones along X) cross 180 degrees and so
/// flip sign there.
std::vector<float> pose_vectors(const Clip& clip, const PoseLayout& layout);

}  // namespace decouple
