#include "motion/rest_pose.h"

#include "motion/kinematics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace decouple {

int find_hips_joint(const Skeleton& skeleton) {
  if (int j = skeleton.find("Hips"); j >= 0) return j;
  for (int j = 0; j < skeleton.size(); ++j)
    if (skeleton.children(j).size() >= 2) return j;
  return 0;
}

std::vector<Eigen::Vector3d> rest_positions(const Skeleton& skeleton) {
  std::vector<Eigen::Vector3d> p(skeleton.size());
  for (int j = 0; j < skeleton.size(); ++j) {
    const Joint& joint = skeleton.joints[j];
    p[j] = (joint.parent < 0 ? Eigen::Vector3d::Zero() : p[joint.parent]) + joint.offset;
  }
  return p;
}

RestPoseFacts rest_pose_facts(const Skeleton& skeleton, Axis up) {
  const int a = static_cast<int>(up);
  const std::vector<Eigen::Vector3d> position = rest_positions(skeleton);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  auto include = [&](const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  };
  for (int j = 0; j < skeleton.size(); ++j) {
    const Joint& joint = skeleton.joints[j];
    include(position[j]);
    if (joint.end_site) include(position[j] + *joint.end_site);
  }
  RestPoseFacts facts;
  facts.hips_joint = find_hips_joint(skeleton);
  facts.height = hi[a] - lo[a];
  facts.hips_height = position[facts.hips_joint][a] - lo[a];
  const double width = std::max(hi[(a + 1) % 3] - lo[(a + 1) % 3], hi[(a + 2) % 3] - lo[(a + 2) % 3]);
  facts.upright = facts.height > 0.5 * width && facts.hips_height > 0.2 * facts.height && facts.hips_height < 0.8 * facts.height;
  return facts;
}

double units_per_metre_of(double height) {
  double best = std::numeric_limits<double>::infinity(), per_metre = 100.0;
  for (double mm : kLengthUnitsMm) {
    const double miss = std::abs(std::log(height * mm / 1700.0));
    if (miss < best) {
      best = miss;
      per_metre = 1000.0 / mm;
    }
  }
  return per_metre;
}

Result<Clip> with_rest_at_frame(const Clip& clip, int frame, const std::string& source) {
  if (frame < 0 || frame >= clip.num_frames)
    return error_at(source, "--rest-frame " + std::to_string(frame) + ": the clip has frames 0 to " + std::to_string(clip.num_frames - 1));
  const int n = clip.num_joints();
  std::vector<Eigen::Vector3d> p(n);
  std::vector<Quat> rest(n), g(n);
  forward_kinematics_frame(clip, frame, p.data(), rest.data());
  auto parent_rest = [&](int j) { return clip.skeleton.joints[j].parent < 0 ? Quat::Identity() : rest[clip.skeleton.joints[j].parent]; };
  Clip out = clip;
  for (int j = 0; j < n; ++j) {
    Joint& joint = out.skeleton.joints[j];
    joint.offset = parent_rest(j) * joint.offset;
    if (joint.end_site) *joint.end_site = rest[j] * *joint.end_site;
  }
  for (int f = 0; f < clip.num_frames; ++f) {
    forward_kinematics_frame(clip, f, p.data(), g.data());
    for (int j = 0; j < n; ++j) {
      g[j] = (g[j] * rest[j].conjugate()).normalized();
      const int parent = clip.skeleton.joints[j].parent;
      out.rotation(f, j) = parent < 0 ? g[j] : (g[parent].conjugate() * g[j]).normalized();
      // A translation channel is in the parent's frame, which the new rest has turned.
      if (clip.translation_slot[j] >= 0 && parent >= 0) out.set_local_translation(f, j, rest[parent] * clip.local_translation(f, j));
    }
  }
  return out;
}

}  // namespace decouple
