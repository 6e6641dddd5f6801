#pragma once
// Actor calibration: what is constant about one person against the model. A model trained on a
// few people reads anyone else's own way of standing and moving (a head carried forward, arms held
// out, a turned-out foot) as expression, on neutral takes as much as on styled ones. Their neutral
// takes measure it: per model joint the mean of the raw residual E = O * B^-1 over the takes'
// frames (a rotation mean of unit quaternions), C_j. Splits of that person's other takes then
// remove it before the activity filter (split_joints): the residual becomes C_j^-1 * O * B^-1, so a
// neutral take has E* near the identity and a styled take keeps what differs from the person's
// neutral. C_j goes to B', the body mechanics, and E* * B' = O still holds. Eigen only.

#include "runtime/clip_split.h"

#include <cstdint>
#include <string>
#include <vector>

namespace decouple {

/// One take a calibration was measured on.
struct CalibrationTake {
  std::string path;
  int frames = 0;
  double residual_deg = 0.0;  ///< mean angle of C_j^-1 E_j over its frames and the judged joints, degrees
  double activity = 0.0;      ///< mean activity A of the judged joints once C is removed
  /// Model joints whose frames of this take were left out of the offsets: the take's own mean
  /// residual there is more than kMaxPostureDeg: a segment flipped or mislabelled in the capture,
  /// or a take that is not neutral (Bandai's musical walk holds its arms up throughout).
  std::vector<std::string> left_out = {};
  /// Mean activity like `activity`, but about the take's own mean residual per joint (what it
  /// alone calibrates to): how still the take is, whatever other takes the offsets were made
  /// with, which a styled take among neutral ones would otherwise raise for all of them.
  /// Measured when calibrating; not kept in the file (0 when read back).
  double own_activity = 0.0;
  /// How fast the take moves: motion_speed of its mean motion features, actor heights a second;
  /// -1 when not known (a file written before calibrations kept it, or a model without those
  /// features). A split warns when its clip moves unlike every take (unlike_every_take).
  double speed = -1;
  /// In a calibration that follows the motion (ActorCalibration::motion_features): the take's mean
  /// of those features and its own constants [model joints] (C_j where it was left out, the
  /// identity on joints not judged); else empty.
  std::vector<double> motion = {};
  std::vector<Quat> offset = {};
};

/// The features a calibration on several takes follows: the hips' velocity now and over the
/// features' window, per actor height, in the heading frame (a stand, a walk, a run, a dash and a
/// walk backwards sit apart in them on any rig).
const std::vector<std::string>& actor_motion_features();

/// The indices of actor_motion_features() in the feature vector of `settings` (ClipFeatures'
/// columns); empty when the model lacks any of them.
std::vector<int> actor_motion_columns(const FeatureSettings& settings);

/// The mean of actor_motion_features() over frames given one at a time: a take's (take_motion,
/// CalibrationTake::motion), a stream's or a streamed split's, and the speed it gives.
class MotionMean {
 public:
  explicit MotionMean(const FeatureSettings& settings) : columns_(actor_motion_columns(settings)), sum_(columns_.size(), 0.0) {}
  /// One frame's feature vector ([model features], one row of ClipFeatures::values).
  void add(const float* features) noexcept {
    for (std::size_t k = 0; k < columns_.size(); ++k) sum_[k] += features[columns_[k]];
    ++frames_;
  }
  /// The mean so far ([6], the features' units; zeros before any frame); empty when the model
  /// lacks the motion features.
  std::vector<double> mean() const;
  /// motion_speed of mean(), actor heights a second (0 before any frame).
  double speed() const;

 private:
  std::vector<int> columns_;
  std::vector<double> sum_;
  long frames_ = 0;
};

/// How fast a take moves from its mean of actor_motion_features() ([6]; take_motion,
/// CalibrationTake::motion): the length of the mean hips_velocity_average (the last three), actor
/// heights a second; 0 for an empty vector.
double motion_speed(const std::vector<double>& motion);

/// Where a split's motion sits: the mean of actor_motion_features() over all its frames ([6]:
/// the hips' velocity now and over the features' window, actor heights a second, heading frame),
/// what a calibration on several takes keys each take by. Empty when `model` lacks them.
std::vector<double> take_motion(const ClipSplit& split, const Decoupler& model);

/// The warnings, one line each naming `clip`, for a clip that moved at `speed` (motion_speed,
/// actor heights a second) unlike every take of its calibration `actor` (unlike_every_take) and
/// unlike every take of a person's model (unlike_every_adaptation_take; `adaptation_speeds`:
/// Decoupler::adaptation_speeds of the model that split it); one line, the model's, when the
/// calibration was made on the same takes. What every split, stream and live session says at its end.
std::vector<std::string> motion_warnings(const ActorConstants& actor, const std::vector<double>& adaptation_speeds, double speed,
                                         const std::string& clip);

/// The largest mean residual of one joint over a take that a calibration takes as posture,
/// degrees. Of 109 neutral takes of 15 people (CMU's, HDM05's, Bandai's), every joint's take mean
/// is under 60 degrees but three, at 130-168: a hand twisted half a turn about its bone for a
/// whole take (HDM_bd's first jog) and finger segments of 08_10 and 49_05, which no person holds.
constexpr double kMaxPostureDeg = 90.0;

/// A take's own mean raw residual E = O B^-1 at model joint `joint` (a whole-clip split of it,
/// split_whole_clip), over the frames a calibration samples (kCalibrationFramesPerTake at most),
/// with w >= 0: what a calibration on that take alone would remove there.
Quat take_mean_residual(const ClipSplit& take, int joint);

/// Whether a take's own mean residual at a joint (take_mean_residual) is no posture: more than
/// kMaxPostureDeg, a flipped or mislabelled segment. calibrate_actor leaves such a take out of that
/// joint's offset, and adapt_model (runtime/adapt.h) out of that joint's fit.
inline bool held_off_throughout(const Quat& mean_residual) { return quat_angle(mean_residual) * kDegreesPerRadian > kMaxPostureDeg; }

struct ActorCalibration {
  std::uint64_t model_checksum = 0;  ///< Decoupler::checksum of the model it was made with
  std::string rig;                   ///< rig_signature of the takes' rig
  std::vector<std::string> joints;   ///< the model's joints, in skeleton order
  std::vector<Quat> offset;          ///< [model joints] C_j; the identity on joints not judged
  std::vector<double> spread_deg;    ///< [model joints] mean angle of C_j^-1 E_j over the frames, degrees (0 where not judged)
  std::vector<char> judged;          ///< [model joints] 1 where a rig joint plays a joint the network predicts
  std::vector<CalibrationTake> takes;
  /// From two or more takes, when the model computes them: actor_motion_features(), and their
  /// standard deviation over the takes' frames (each take's mean and constants are in `takes`).
  /// A split then removes C_j(f), the takes' constants weighted by how near frame f's motion is to
  /// each take's (runtime/actor_constants.h). Empty: `offset` on every frame.
  std::vector<std::string> motion_features;
  std::vector<double> motion_scale;
};

/// What a split removes of `actor` (made with `model`, joints in the model's order): its offsets,
/// and its takes' keys when it follows the motion.
ActorConstants actor_constants(const ActorCalibration& actor, const Decoupler& model);

/// A rig's identity for a calibration: its joint count and a hash of its joint names and parents,
/// e.g. "31 joints, 9f0c...". Units, offsets and motion do not enter it.
std::string rig_signature(const Skeleton& rig);

/// The calibration of one person from `splits` (split_whole_clip of their neutral takes, without
/// an actor; `paths` names them, one per split). Every take must be on one rig. At most
/// kCalibrationFramesPerTake frames of each take, evenly spread, enter the means, so a long take does
/// not outweigh the others by more than that. `filter` scores each take's activity. A take whose
/// own mean residual at a joint exceeds kMaxPostureDeg is left out of that joint's offset
/// (CalibrationTake::left_out); a joint no take is left for keeps the identity.
Result<ActorCalibration> calibrate_actor(const Decoupler& model, const std::vector<ClipSplit>& splits,
                                         const std::vector<std::string>& paths, const ActivityFilter& filter);
/// The same from splits held elsewhere (none null), so a study can calibrate on many subsets of
/// its splits without copying them.
Result<ActorCalibration> calibrate_actor(const Decoupler& model, const std::vector<const ClipSplit*>& splits,
                                         const std::vector<std::string>& paths, const ActivityFilter& filter);
constexpr int kCalibrationFramesPerTake = 4000;

/// calibrate_actor from the takes themselves (`clips`, on any one rig, mapped as `request` says;
/// `names` names them): each is split without the foot fix, which the raw residual does not need.
Result<ActorCalibration> calibrate_clips(const Decoupler& model, const std::vector<Clip>& clips, const std::vector<std::string>& names,
                                         const MapRequest& request, const ActivityFilter& filter);

/// Success when `actor` was made with `model` and for `rig`; else one line naming `actor_source`
/// and what differs (`clip_source` the clip it was to serve).
Status check_actor(const ActorCalibration& actor, const Decoupler& model, const Skeleton& rig, const std::string& actor_source,
                   const std::string& clip_source);

/// The takes of a calibration that do not look neutral: a take whose residual or activity is far
/// above the other takes' (more than 1.5 times their median and at least 1 degree or 0.05 above
/// it); in a calibration that follows the motion, whose activity about its own constants
/// (own_activity) is. Indices into actor.takes; empty with one take (nothing to compare with).
std::vector<int> unlike_takes(const ActorCalibration& actor);

/// The mean activity about a take's own offsets (CalibrationTake::own_activity) above which it
/// does not look neutral on its own, with nothing to compare it with. Of 109 neutral takes of 15 people (CMU's, HDM05's,
/// Bandai's) 105 stay under 0.07 (median 0.019); the four above, 0.13-0.18, are leaps (49_04,
/// 49_05), squats (13_30) and Bandai's dash. Of 46 expressive takes (CMU's, Bandai's) 30 are above.
constexpr double kMaxNeutralActivity = 0.1;

/// A take of a calibration that does not look neutral, and why: far above the other takes
/// (unlike_takes), or too active on its own (own_activity above kMaxNeutralActivity), or both.
struct NotNeutralTake {
  int take = 0;  ///< index into actor.takes
  bool unlike_others = false, too_active = false;
};
/// Every take that does not look neutral, in take order: what `calibrate` warns about and Python's
/// not_neutral lists.
std::vector<NotNeutralTake> not_neutral_takes(const ActorCalibration& actor);

}  // namespace decouple
