#include "motion/mirror.h"

#include "core/text.h"
#include "motion/joint_map.h"

#include <cctype>
#include <utility>

namespace decouple {
namespace {

// `name` (without its prefix) with its side swapped, or "" when it names no side.
std::string side_swapped(const std::string& name) {
  static const std::vector<std::pair<std::string, std::string>> words = {{"Left", "Right"}, {"left", "right"}, {"LEFT", "RIGHT"},
                                                                         {"Right", "Left"}, {"right", "left"}, {"RIGHT", "LEFT"}};
  for (const auto& [from, to] : words)
    if (const std::size_t at = name.find(from); at != std::string::npos) return name.substr(0, at) + to + name.substr(at + from.size());
  for (const auto& [from, to] :
       std::vector<std::pair<std::string, std::string>>{{"_L", "_R"}, {"_R", "_L"}, {".L", ".R"}, {".R", ".L"}, {"_l", "_r"}, {"_r", "_l"}})
    if (name.size() > from.size() && name.compare(name.size() - from.size(), from.size(), from) == 0)
      return name.substr(0, name.size() - from.size()) + to;
  for (const auto& [from, to] : std::vector<std::pair<std::string, std::string>>{{"l_", "r_"}, {"r_", "l_"}})
    if (name.rfind(from, 0) == 0) return to + name.substr(from.size());
  if (name.size() >= 2 && (name[0] == 'L' || name[0] == 'R') && std::isupper(static_cast<unsigned char>(name[1])))
    return std::string(1, name[0] == 'L' ? 'R' : 'L') + name.substr(1);
  return "";
}

}  // namespace

Result<std::vector<int>> mirror_partners(const Skeleton& skeleton, const std::string& source) {
  const int n = skeleton.size();
  std::vector<int> partner(n, -1);
  for (int j = 0; j < n; ++j) {
    const std::string& full = skeleton.joints[j].name;
    const std::string bare = unprefixed_name(full);
    const std::string swapped = side_swapped(bare);
    if (swapped.empty()) {
      partner[j] = j;
      continue;
    }
    const int other = skeleton.find(full.substr(0, full.size() - bare.size()) + swapped);
    // A name that only looks sided (an "L" that is not a side) with no partner is its own.
    const std::string role = joint_role(full);
    const bool sided_role = role.rfind("left", 0) == 0 || role.rfind("right", 0) == 0;
    if (other < 0 && !role.empty() && !sided_role) {
      partner[j] = j;
      continue;
    }
    if (other < 0) return error_at(source, "cannot mirror: joint " + quoted(full) + " has no partner " + quoted(swapped));
    partner[j] = other;
  }
  for (int j = 0; j < n; ++j)
    if (partner[partner[j]] != j)
      return error_at(source, "cannot mirror: " + quoted(skeleton.joints[partner[j]].name) + " is the partner of two joints");
  return partner;
}

Result<Clip> mirrored(const Clip& clip, const std::string& source) {
  Result<std::vector<int>> found = mirror_partners(clip.skeleton, source);
  if (!found) return found.status().error();
  const std::vector<int>& partner = found.value();
  const Skeleton& s = clip.skeleton;
  // The left-right axis: from each right joint to its left partner at rest (zero rotations).
  std::vector<Eigen::Vector3d> rest(s.size(), Eigen::Vector3d::Zero());
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  for (int j = 0; j < s.size(); ++j) {
    rest[j] = s.joints[j].parent < 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(rest[s.joints[j].parent] + s.joints[j].offset);
    if (partner[j] != j && joint_role(s.joints[j].name).rfind("left", 0) == 0) axis += rest[j];
    if (partner[j] != j && joint_role(s.joints[j].name).rfind("right", 0) == 0) axis -= rest[j];
  }
  if (axis.norm() < 1e-9)
    return error_at(source, "cannot mirror: no left and right joints apart at rest to find the body's side axis from");
  const Eigen::Vector3d n = axis.normalized();
  const Eigen::Matrix3d m = Eigen::Matrix3d::Identity() - 2.0 * n * n.transpose();
  Clip out = clip;
  const int joints = s.size();
  for (int f = 0; f < clip.num_frames; ++f)
    for (int j = 0; j < joints; ++j) {
      const Quat& q = clip.rotations[static_cast<std::size_t>(f) * joints + partner[j]];
      const Eigen::Vector3d v = -(m * q.vec());
      out.rotations[static_cast<std::size_t>(f) * joints + j] = Quat(q.w(), v.x(), v.y(), v.z());
      if (s.joints[j].has_position_channels() && s.joints[partner[j]].has_position_channels())
        out.set_local_translation(f, j, m * clip.local_translation(f, partner[j]));
    }
  return out;
}

}  // namespace decouple
