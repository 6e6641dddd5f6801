#include "metrics/foot_metrics.h"

#include "features/clip_features.h"
#include "motion/joint_map.h"
#include "motion/kinematics.h"
#include "motion/rest_pose.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace decouple {

Result<double> clip_units_per_metre(const Clip& clip, const FeatureSettings& features, const std::string& source, double floor_height) {
  const double floor = std::isnan(floor_height) ? estimate_floor_height(clip, features) : floor_height;
  Result<ActorScale> scale = estimate_actor_scale(clip, features, floor);
  if (!scale) return located(source, scale.status()).error();
  return units_per_metre_of(scale.value().height);
}

FeatureJoints joints_by_role(const Skeleton& skeleton, const FeatureJoints& joints) {
  FeatureJoints out = joints;
  auto play = [&](std::string& name, const char* role) {
    if (skeleton.find(name) >= 0) return;
    for (const Joint& j : skeleton.joints)
      if (joint_role(j.name) == role) {
        name = j.name;
        return;
      }
  };
  play(out.hips, "hips");
  play(out.head, "head");
  play(out.left_thigh, "left upper leg");
  play(out.right_thigh, "right upper leg");
  play(out.left_ankle, "left foot");
  play(out.right_ankle, "right foot");
  play(out.left_toe, "left toe");
  play(out.right_toe, "right toe");
  // A rig without toes (MocapBank's) stands on its ankles: the foot's one contact point.
  if (skeleton.find(out.left_toe) < 0) out.left_toe = out.left_ankle;
  if (skeleton.find(out.right_toe) < 0) out.right_toe = out.right_ankle;
  return out;
}

Result<FootSkate> foot_skate(const Clip& clip, const FeatureSettings& features, const SkateSettings& settings, const std::string& source) {
  if (clip.num_frames < 2)
    return error_at(source, "the foot-skate ratio needs at least 2 frames, the clip has " + std::to_string(clip.num_frames));
  FeatureSettings fs = features;
  fs.joints = joints_by_role(clip.skeleton, features.joints);
  FootSkate out;
  const Skeleton& s = clip.skeleton;
  const std::string* toes[2] = {&fs.joints.left_toe, &fs.joints.right_toe};
  const std::string* ankles[2] = {&fs.joints.left_ankle, &fs.joints.right_ankle};
  for (int side = 0; side < 2; ++side) {
    out.contact_joint[side] = s.find(*toes[side]) >= 0 ? s.find(*toes[side]) : s.find(*ankles[side]);
    if (out.contact_joint[side] < 0)
      return error_at(source, "no " + std::string(side == 0 ? "left" : "right") + " foot found to measure (neither " + quoted(*toes[side]) +
                                  " nor " + quoted(*ankles[side]) + ", nor a joint whose name reads as one)");
  }
  out.floor_height = std::isnan(settings.floor_height) ? estimate_floor_height(clip, fs) : settings.floor_height;
  if (settings.units_per_metre > 0) {
    out.units_per_metre = settings.units_per_metre;
  } else {
    Result<double> units = clip_units_per_metre(clip, fs, source, out.floor_height);
    if (!units) return units.status().error();
    out.units_per_metre = units.value();
  }
  const int up = static_cast<int>(fs.up);
  const double near_floor = settings.contact_height_m * out.units_per_metre;
  const double too_fast = settings.speed_m_s * out.units_per_metre;  // file units per second
  const GlobalPoses g = forward_kinematics(clip);
  const int pairs = clip.num_frames - 1;
  const int half = std::max(0, settings.average_frames / 2);
  for (int side = 0; side < 2; ++side) {
    std::vector<FootSample>& samples = out.samples[side];
    samples.resize(pairs);
    const int j = out.contact_joint[side];
    std::vector<Eigen::Vector3d> velocity(pairs);
    for (int p = 0; p < pairs; ++p) {
      velocity[p] = (g.position(p + 1, j) - g.position(p, j)) / clip.frame_time;
      velocity[p][up] = 0.0;
    }
    for (int p = 0; p < pairs; ++p) {
      // The averaged speed is that of the mean velocity: jitter back and forth cancels out.
      const int lo = std::max(0, p - half), hi = std::min(pairs - 1, p + half);
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (int k = lo; k <= hi; ++k) mean += velocity[k];
      mean /= hi - lo + 1;
      const double height = std::max(g.position(p, j)[up], g.position(p + 1, j)[up]) - out.floor_height;
      const bool low = height < near_floor;
      samples[p].skates = low && velocity[p].norm() > too_fast && mean.norm() > too_fast;
      samples[p].height_m = static_cast<float>(height / out.units_per_metre);
      samples[p].speed_m_s = static_cast<float>(velocity[p].norm() / out.units_per_metre);
      samples[p].mean_speed_m_s = static_cast<float>(mean.norm() / out.units_per_metre);
    }
  }
  long either = 0, foot[2] = {0, 0};
  for (int p = 0; p < pairs; ++p) {
    const bool l = out.samples[0][p].skates, r = out.samples[1][p].skates;
    either += l || r;
    foot[0] += l;
    foot[1] += r;
  }
  out.frame_pairs = pairs;
  out.ratio = static_cast<double>(either) / pairs;
  out.foot = {static_cast<double>(foot[0]) / pairs, static_cast<double>(foot[1]) / pairs};
  return out;
}

Result<ContactF1> contact_f1(const Clip& reference, const Clip& other, const FeatureSettings& features, const std::string& source) {
  if (reference.num_frames < 1 || other.num_frames < 1) return error_at(source, "contact agreement needs clips with frames");
  FeatureSettings fr = features, fo = features;
  fr.joints = joints_by_role(reference.skeleton, features.joints);
  fo.joints = joints_by_role(other.skeleton, features.joints);
  Result<ClipFeatures> a = extract_clip_features(reference, fr);
  if (!a) return located(source, a.status()).error();
  Result<ClipFeatures> b = extract_clip_features(other, fo);
  if (!b) return located(source, b.status()).error();
  ContactF1 out;
  out.frames = std::min(reference.num_frames, other.num_frames);
  for (std::size_t i = 0; i < static_cast<std::size_t>(out.frames) * 2; ++i) {
    const bool r = a.value().contact[i] != 0, o = b.value().contact[i] != 0;
    out.reference_contacts += r;
    out.other_contacts += o;
    out.both += r && o;
  }
  out.precision = out.other_contacts ? static_cast<double>(out.both) / out.other_contacts : (out.reference_contacts ? 0.0 : 1.0);
  out.recall = out.reference_contacts ? static_cast<double>(out.both) / out.reference_contacts : (out.other_contacts ? 0.0 : 1.0);
  out.f1 = out.precision + out.recall > 0 ? 2 * out.precision * out.recall / (out.precision + out.recall) : 0.0;
  return out;
}

}  // namespace decouple
