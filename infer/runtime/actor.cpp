#include "runtime/actor.h"

#include "core/bytes.h"
#include "core/text.h"

#include <algorithm>
#include <cmath>

namespace decouple {

std::string rig_signature(const Skeleton& rig) {
  std::uint64_t h = fnv1a("rig", 3);
  for (const Joint& j : rig.joints) {
    h = fnv1a(j.name.data(), j.name.size(), h);
    const std::int32_t parent = j.parent;
    h = fnv1a(&parent, sizeof parent, h);
  }
  return std::to_string(rig.size()) + " joints, " + hex_text(h);
}

namespace {

// The frames of a take that enter the means: every frame, or kCalibrationFramesPerTake of them
// evenly spread.
std::vector<int> sampled_frames(int frames) {
  std::vector<int> out;
  const int step = std::max(1, (frames + kCalibrationFramesPerTake - 1) / kCalibrationFramesPerTake);
  for (int f = 0; f < frames; f += step) out.push_back(f);
  return out;
}

// The raw residual E = O * B^-1 of joint `j` at frame `f` of a split.
Quat raw_residual(const ClipSplit& s, int f, int j) { return s.mapped.clip.rotation(f, j) * s.layers.network.rotation(f, j).conjugate(); }

// The median of `values` (not empty).
double median(std::vector<double> values) {
  std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
  return values[values.size() / 2];
}

// Their mean rotation, with one sign in the file: w >= 0.
Quat positive_mean(const std::vector<Quat>& residuals) {
  Quat m = mean_rotation(residuals.data(), static_cast<int>(residuals.size()));
  if (m.w() < 0) m.coeffs() = -m.coeffs();
  return m;
}

// The sum, in order, of the activities of `angles` (radians): ActivityFilter::activities on
// kSplitBlock of them at a time, lane by lane ActivityFilter::activity's value, at a block's cost.
double activity_sum(const ActivityFilter& filter, const std::vector<double>& angles) {
  double sum = 0.0;
  for (std::size_t at = 0; at < angles.size(); at += kSplitBlock) {
    const std::size_t n = std::min<std::size_t>(kSplitBlock, angles.size() - at);
    Eigen::Array<double, kSplitBlock, 1> block = Eigen::Array<double, kSplitBlock, 1>::Zero();
    for (std::size_t i = 0; i < n; ++i) block[static_cast<Eigen::Index>(i)] = angles[at + i];
    const Eigen::Array<double, kSplitBlock, 1> activity = filter.activities(block);
    for (std::size_t i = 0; i < n; ++i) sum += activity[static_cast<Eigen::Index>(i)];
  }
  return sum;
}

// A calibration on several takes keyed by their motion: each take's mean of the motion features
// over `frames[t]` (the frames its offsets were measured on), its own constants `own[t]` (the
// overall offset where it was left out), and the features' standard deviation over every take's
// frames (at least kMinMotionScale, so takes that barely differ are not told apart by noise).
void add_motion_keys(ActorCalibration& a, const std::vector<const ClipSplit*>& splits, const std::vector<std::vector<int>>& frames,
                     const std::vector<std::vector<Quat>>& own, const FeatureSettings& settings) {
  constexpr double kMinMotionScale = 0.01;  // 1/s per actor height: 1.7 cm/s for a person of 1.7 m
  const std::vector<int> columns = actor_motion_columns(settings);
  if (splits.size() < 2 || columns.empty()) return;
  const std::size_t k = columns.size();
  std::vector<double> sum(k, 0.0), squares(k, 0.0);
  long count = 0;
  for (std::size_t t = 0; t < splits.size(); ++t) {
    const ClipFeatures& features = splits[t]->features;
    MotionMean motion(settings);
    for (const int f : frames[t]) {
      const float* row = features.values.data() + static_cast<std::size_t>(f) * features.dimension;
      motion.add(row);
      for (std::size_t i = 0; i < k; ++i) {
        sum[i] += row[columns[i]];
        squares[i] += static_cast<double>(row[columns[i]]) * row[columns[i]];
      }
    }
    count += static_cast<long>(frames[t].size());
    CalibrationTake& take = a.takes[t];
    take.motion = motion.mean();
    take.offset = own[t];
    for (const std::string& name : take.left_out) {
      const auto j = static_cast<std::size_t>(std::find(a.joints.begin(), a.joints.end(), name) - a.joints.begin());
      take.offset[j] = a.offset[j];
    }
  }
  a.motion_features = actor_motion_features();
  for (std::size_t i = 0; i < k; ++i) {
    const double mean = sum[i] / static_cast<double>(count);
    a.motion_scale.push_back(std::max(kMinMotionScale, std::sqrt(std::max(0.0, squares[i] / static_cast<double>(count) - mean * mean))));
  }
}

}  // namespace

const std::vector<std::string>& actor_motion_features() {
  static const std::vector<std::string> names = {"hips_velocity.x",         "hips_velocity.y",         "hips_velocity.z",
                                                 "hips_velocity_average.x", "hips_velocity_average.y", "hips_velocity_average.z"};
  return names;
}

std::vector<int> actor_motion_columns(const FeatureSettings& settings) {
  const std::vector<std::string> names = settings.names();
  std::vector<int> out;
  for (const std::string& f : actor_motion_features()) {
    const auto at = std::find(names.begin(), names.end(), f);
    if (at == names.end()) return {};
    out.push_back(static_cast<int>(at - names.begin()));
  }
  return out;
}

std::vector<double> MotionMean::mean() const {
  std::vector<double> out = sum_;
  for (double& m : out) m /= static_cast<double>(std::max(1L, frames_));
  return out;
}

double MotionMean::speed() const { return motion_speed(mean()); }

Quat take_mean_residual(const ClipSplit& take, int joint) {
  std::vector<Quat> residuals;
  for (const int f : sampled_frames(take.input.num_frames)) residuals.push_back(raw_residual(take, f, joint));
  return residuals.empty() ? Quat::Identity() : positive_mean(residuals);
}

std::vector<double> take_motion(const ClipSplit& split, const Decoupler& model) {
  MotionMean motion(model.model().features);
  for (int f = 0; f < split.features.frames; ++f)
    motion.add(split.features.values.data() + static_cast<std::size_t>(f) * split.features.dimension);
  return motion.mean();
}

std::vector<std::string> motion_warnings(const ActorConstants& actor, const std::vector<double>& adaptation_speeds, double speed,
                                         const std::string& clip) {
  std::string calibrated = unlike_every_take(actor, speed, clip), adapted = unlike_every_adaptation_take(adaptation_speeds, speed, clip);
  // A calibration made on the takes the model was adapted to (Blender's Adapt the model makes both)
  // would say the same again: the model's line alone. Speeds agree to the file's float16 and the
  // YAML's four decimals.
  const std::vector<double>& takes = actor.take_speeds;
  const bool same_takes = takes.size() == adaptation_speeds.size() && std::equal(takes.begin(), takes.end(), adaptation_speeds.begin(),
                                                                                 [](double a, double b) { return std::abs(a - b) < 0.01; });
  std::vector<std::string> out;
  if (!calibrated.empty() && !(same_takes && !adapted.empty())) out.push_back(std::move(calibrated));
  if (!adapted.empty()) out.push_back(std::move(adapted));
  return out;
}

double motion_speed(const std::vector<double>& motion) {
  if (motion.size() != actor_motion_features().size()) return 0.0;
  return Eigen::Vector3d(motion[3], motion[4], motion[5]).norm();
}

ActorConstants actor_constants(const ActorCalibration& actor, const Decoupler& model) {
  ActorConstants out{actor.offset, {}, {}};
  for (const CalibrationTake& t : actor.takes) out.take_speeds.push_back(t.speed);
  if (std::any_of(actor.takes.begin(), actor.takes.end(), [](const CalibrationTake& t) { return t.speed < 0; })) out.take_speeds.clear();
  const std::vector<int> columns = actor_motion_columns(model.model().features);
  if (actor.motion_features != actor_motion_features() || columns.empty()) return out;
  out.motion.columns = columns;
  out.motion.scale = actor.motion_scale;
  for (const CalibrationTake& t : actor.takes) {
    out.motion.centre.push_back(t.motion);
    out.motion.offset.push_back(t.offset);
  }
  return out;
}

Result<ActorCalibration> calibrate_actor(const Decoupler& model, const std::vector<const ClipSplit*>& splits,
                                         const std::vector<std::string>& paths, const ActivityFilter& filter) {
  if (splits.empty() || splits.size() != paths.size()) return error_at("calibrate", "give one or more neutral takes of the person");
  const Skeleton& skeleton = model.model().skeleton;
  const int joints = skeleton.size();
  ActorCalibration a;
  a.model_checksum = model.checksum();
  a.rig = rig_signature(splits.front()->input.skeleton);
  for (const Joint& j : skeleton.joints) a.joints.push_back(j.name);
  for (std::size_t t = 1; t < splits.size(); ++t)
    if (rig_signature(splits[t]->input.skeleton) != a.rig)
      return error_at(paths[t], "is on another rig than " + paths.front() + " (" + rig_signature(splits[t]->input.skeleton) + " against " +
                                    a.rig + "): calibrate each rig on its own takes");
  // Judged: joints the network predicts that a rig joint plays (the others hold no residual).
  a.judged.assign(joints, 0);
  const std::vector<int> global = model.global_joints(skeleton);
  for (int j = 0; j < joints; ++j)
    a.judged[j] = std::find(global.begin(), global.end(), j) == global.end() && splits.front()->mapped.rig_joint(j) >= 0;
  a.offset.assign(joints, Quat::Identity());
  a.spread_deg.assign(joints, 0.0);
  std::vector<std::vector<int>> frames;
  for (const ClipSplit* s : splits) frames.push_back(sampled_frames(s->input.num_frames));
  for (std::size_t t = 0; t < splits.size(); ++t) a.takes.push_back(CalibrationTake{paths[t], splits[t]->input.num_frames});
  std::vector<Quat> residuals, take_residuals;
  // Each take's own mean residual per joint: what it would be calibrated to alone, which
  // CalibrationTake::own_activity is measured about.
  std::vector<std::vector<Quat>> own(splits.size(), std::vector<Quat>(joints, Quat::Identity()));
  for (int j = 0; j < joints; ++j) {
    if (!a.judged[j]) continue;
    residuals.clear();
    for (std::size_t t = 0; t < splits.size(); ++t) {
      take_residuals.clear();
      for (const int f : frames[t]) take_residuals.push_back(raw_residual(*splits[t], f, j));
      if (!take_residuals.empty()) own[t][j] = positive_mean(take_residuals);  // take_mean_residual, from the residuals at hand
      if (held_off_throughout(own[t][j])) {
        a.takes[t].left_out.push_back(skeleton.joints[j].name);
        continue;
      }
      residuals.insert(residuals.end(), take_residuals.begin(), take_residuals.end());
    }
    if (residuals.empty()) continue;
    a.offset[j] = positive_mean(residuals);
    double spread = 0.0;
    for (const Quat& e : residuals) spread += angle_between(e, a.offset[j]);
    a.spread_deg[j] = spread / static_cast<double>(residuals.size()) * kDegreesPerRadian;
  }
  std::vector<double> angles, own_angles;  // of one take, frame by frame and joint by joint
  for (std::size_t t = 0; t < splits.size(); ++t) {
    CalibrationTake& take = a.takes[t];
    angles.clear();
    own_angles.clear();
    for (const int f : frames[t])
      for (int j = 0; j < joints; ++j) {
        if (!a.judged[j]) continue;
        const Quat e = raw_residual(*splits[t], f, j);
        angles.push_back(quat_angle(a.offset[j].conjugate() * e));
        own_angles.push_back(quat_angle(own[t][j].conjugate() * e));
        take.residual_deg += angles.back() * kDegreesPerRadian;
      }
    const double n = static_cast<double>(std::max<std::size_t>(1, angles.size()));
    take.residual_deg /= n;
    take.activity = activity_sum(filter, angles) / n;
    take.own_activity = activity_sum(filter, own_angles) / n;
  }
  // A take's speed as a split of a clip measures it (every frame, take_motion), so that the warning
  // compares like with like: a split of the calibration take itself moves at its own speed.
  for (std::size_t t = 0; t < splits.size(); ++t) {
    const std::vector<double> motion = take_motion(*splits[t], model);
    if (!motion.empty()) a.takes[t].speed = motion_speed(motion);
  }
  add_motion_keys(a, splits, frames, own, model.model().features);
  return a;
}

Result<ActorCalibration> calibrate_actor(const Decoupler& model, const std::vector<ClipSplit>& splits,
                                         const std::vector<std::string>& paths, const ActivityFilter& filter) {
  std::vector<const ClipSplit*> held;
  for (const ClipSplit& s : splits) held.push_back(&s);
  return calibrate_actor(model, held, paths, filter);
}

Result<ActorCalibration> calibrate_clips(const Decoupler& model, const std::vector<Clip>& clips, const std::vector<std::string>& names,
                                         const MapRequest& request, const ActivityFilter& filter) {
  if (clips.size() != names.size()) return error_at("calibrate", "give one name per take");
  std::vector<ClipSplit> splits;
  for (std::size_t t = 0; t < clips.size(); ++t) {
    Result<ClipSplit> s = split_whole_clip(model, clips[t], request, SplitSettings{filter, false, {}}, names[t]);
    if (!s) return s.status().error();
    splits.push_back(std::move(s).value());
  }
  return calibrate_actor(model, splits, names, filter);
}

Status check_actor(const ActorCalibration& actor, const Decoupler& model, const Skeleton& rig, const std::string& actor_source,
                   const std::string& clip_source) {
  if (actor.model_checksum != model.checksum())
    return error_at(actor_source, "was made with another model file (checksum " + hex_text(actor.model_checksum) + ", this model's " +
                                      hex_text(model.checksum()) + "): calibrate again with this model");
  if (actor.rig != rig_signature(rig))
    return error_at(actor_source, "was made for another rig (" + actor.rig + ") than " + clip_source + "'s (" + rig_signature(rig) +
                                      "): calibrate on takes of this rig");
  return check_actor_size(actor_constants(actor, model), model.model().skeleton.size(), actor_source);
}

std::vector<int> unlike_takes(const ActorCalibration& actor) {
  std::vector<int> out;
  const int n = static_cast<int>(actor.takes.size());
  if (n < 2) return out;
  // A calibration that follows the motion gives each take its own constants, so a run among walks
  // is judged about those (own_activity), not about the walks' constant.
  const bool own = !actor.motion_features.empty();
  for (int t = 0; t < n; ++t) {
    std::vector<double> residual, activity;
    for (int u = 0; u < n; ++u)
      if (u != t) {
        residual.push_back(actor.takes[u].residual_deg);
        activity.push_back(own ? actor.takes[u].own_activity : actor.takes[u].activity);
      }
    const double r = median(residual), a = median(activity);
    const CalibrationTake& take = actor.takes[t];
    const double act = own ? take.own_activity : take.activity;
    if ((!own && take.residual_deg > 1.5 * r && take.residual_deg > r + 1.0) || (act > 1.5 * a && act > a + 0.05)) out.push_back(t);
  }
  return out;
}

std::vector<NotNeutralTake> not_neutral_takes(const ActorCalibration& actor) {
  const std::vector<int> unlike = unlike_takes(actor);
  std::vector<NotNeutralTake> out;
  for (int t = 0; t < static_cast<int>(actor.takes.size()); ++t) {
    const NotNeutralTake n{t, std::find(unlike.begin(), unlike.end(), t) != unlike.end(),
                           actor.takes[t].own_activity > kMaxNeutralActivity};
    if (n.unlike_others || n.too_active) out.push_back(n);
  }
  return out;
}

}  // namespace decouple
