#include "features/clip_features.h"

#include "motion/kinematics.h"
#include "motion/rest_pose.h"

#include <algorithm>
#include <cstdio>
#include <sstream>

namespace decouple {

double estimate_floor_height(const Clip& clip, const FeatureSettings& settings) {
  std::vector<double> lows(clip.num_frames);
  std::vector<Eigen::Vector3d> p(clip.num_joints());
  std::vector<Quat> q(clip.num_joints());
  const FloorContact contact(clip.skeleton, settings);
  for (int f = 0; f < clip.num_frames; ++f) {
    forward_kinematics_frame(clip, f, p.data(), q.data());
    lows[f] = contact.height(p.data());
  }
  return floor_from_contact_heights(lows);
}

double floor_from_contact_heights(std::vector<double>& lows) {
  if (lows.empty()) return 0.0;
  const std::size_t k = lows.size() / 20;  // 5th percentile
  std::nth_element(lows.begin(), lows.begin() + k, lows.end());
  return lows[k];
}

Result<ActorScale> estimate_actor_scale(const Clip& clip, const FeatureSettings& settings, double floor_height) {
  Result<ActorScale> rest = rest_actor_scale(clip.skeleton, settings);
  if (rest) return rest;
  const int up = static_cast<int>(settings.up);
  const int head = clip.skeleton.find(settings.joints.head), hips = clip.skeleton.find(settings.joints.hips);
  if (head < 0 || hips < 0)
    return Error{rest.message() + ", and the clip has no '" + settings.joints.head + "' (features.joints.head) to measure"};
  const Eigen::Vector3d top = head_top(clip.skeleton, head);
  std::vector<double> heights(clip.num_frames), hips_heights(clip.num_frames);
  std::vector<Eigen::Vector3d> p(clip.num_joints());
  std::vector<Quat> q(clip.num_joints());
  for (int f = 0; f < clip.num_frames; ++f) {
    forward_kinematics_frame(clip, f, p.data(), q.data());
    heights[f] = (p[head] + q[head] * top)[up] - floor_height;
    hips_heights[f] = p[hips][up] - floor_height;
  }
  auto high = [](std::vector<double>& v) {
    const std::size_t k = v.size() * 19 / 20;  // 95th percentile
    std::nth_element(v.begin(), v.begin() + k, v.end());
    return v[k];
  };
  ActorScale scale{high(heights), high(hips_heights)};
  if (!(scale.height > 0.0) || !(scale.hips_height > 0.0))
    return error_at("features", "could not measure the actor on the clip (head or hips below the floor)");
  return scale;
}

Result<ClipFeatures> extract_clip_features(const Clip& clip, const FeatureSettings& settings) {
  const double floor = estimate_floor_height(clip, settings);
  Result<ActorScale> scale = estimate_actor_scale(clip, settings, floor);
  if (!scale) return Error{scale.message()};
  Result<FeatureExtractor> made = FeatureExtractor::create(settings, clip.skeleton, clip.frame_time, floor, scale.value());
  if (!made) return Error{made.message()};
  FeatureExtractor& x = made.value();
  ClipFeatures out;
  out.frames = clip.num_frames;
  out.dimension = x.dimension();
  out.floor_height = floor;
  out.scale = scale.value();
  out.values.resize(static_cast<std::size_t>(out.frames) * out.dimension);
  out.raw_contact.resize(static_cast<std::size_t>(out.frames) * 2);
  out.contact.resize(static_cast<std::size_t>(out.frames) * 2);
  const int joints = clip.num_joints();
  for (int f = 0; f < clip.num_frames; ++f) {
    const std::size_t fi = static_cast<std::size_t>(f);
    x.push(&clip.rotations[fi * joints], clip.translations.data() + fi * clip.num_translated, &out.values[fi * out.dimension]);
    out.raw_contact[2 * fi] = x.raw_contact(0);
    out.raw_contact[2 * fi + 1] = x.raw_contact(1);
    out.contact[2 * fi] = x.contact(0);
    out.contact[2 * fi + 1] = x.contact(1);
  }
  return out;
}

PoseLayout PoseLayout::for_skeleton(const Skeleton& skeleton) {
  PoseLayout layout;
  const int hips = find_hips_joint(skeleton);
  for (int j = 0; j < skeleton.size(); ++j) {
    // The root and the hips carry the global transform, which the network never predicts.
    if (j == 0 || j == hips) continue;
    layout.joints.push_back(skeleton.joints[j].name);
    layout.indices.push_back(j);
  }
  return layout;
}

std::vector<std::string> PoseLayout::names() const {
  std::vector<std::string> n;
  for (const std::string& j : joints)
    for (const char* c : {".w", ".x", ".y", ".z"}) n.push_back(j + c);
  return n;
}

std::vector<float> pose_vectors(const Clip& clip, const PoseLayout& layout) {
  const int d = layout.dimension();
  std::vector<float> out(static_cast<std::size_t>(clip.num_frames) * d);
  for (int f = 0; f < clip.num_frames; ++f) {
    float* row = &out[static_cast<std::size_t>(f) * d];
    for (int index : layout.indices) {
      const Quat q = canonical(clip.rotation(f, index).normalized());
      *row++ = static_cast<float>(q.w());
      *row++ = static_cast<float>(q.x());
      *row++ = static_cast<float>(q.y());
      *row++ = static_cast<float>(q.z());
    }
  }
  return out;
}

namespace {
// The column of the left foot's contact feature; the right one follows it.
std::optional<std::size_t> contact_column(const FeatureSettings& settings) {
  const std::vector<std::string> names = settings.names();
  const auto it = std::find(names.begin(), names.end(), "contact.left");
  if (it == names.end()) return std::nullopt;
  return static_cast<std::size_t>(it - names.begin());
}
}  // namespace

std::optional<std::array<double, 2>> contact_fractions(const ClipFeatures& x, const FeatureSettings& settings) {
  const std::optional<std::size_t> contact = contact_column(settings);
  if (!contact) return std::nullopt;
  double down[2] = {0, 0};
  for (int i = 0; i < x.frames; ++i)
    for (int k = 0; k < 2; ++k) down[k] += x.values[static_cast<std::size_t>(i) * x.dimension + *contact + k];
  return std::array<double, 2>{down[0] / x.frames, down[1] / x.frames};
}

Result<ContactAgreement> score_contacts(const ClipFeatures& x, const FeatureSettings& settings, const std::string& csv,
                                        const std::string& source) {
  const std::optional<std::size_t> contact = contact_column(settings);
  if (!contact) return error_at(source, "the footsteps feature is switched off: no contacts to score");
  std::istringstream in(csv);
  std::string line;
  std::getline(in, line);
  ContactAgreement a;
  for (int i = 0; i < x.frames && std::getline(in, line); ++i) {
    int frame = 0, truth[2] = {0, 0};
    if (std::sscanf(line.c_str(), "%d,%d,%d", &frame, &truth[0], &truth[1]) != 3)
      return error_at(source + ":" + std::to_string(i + 2), "expected frame,left,right");
    for (int k = 0; k < 2; ++k, ++a.total)
      a.agree += (x.values[static_cast<std::size_t>(i) * x.dimension + *contact + k] > 0.5f) == (truth[k] != 0);
  }
  if (a.total == 0) return error_at(source, "no contact rows");
  return a;
}

}  // namespace decouple
