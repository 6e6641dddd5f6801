#include "decoupling/body_parts.h"

#include "core/text.h"
#include "motion/joint_map.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace decouple {
namespace {

enum Part { kLegs, kLeftLeg, kRightLeg, kSpine, kHead, kArms, kLeftArm, kRightArm, kHands, kPartCount };

// How specific an entry is: lower wins. A joint name beats any part, `hands` beats an arm, one
// side beats both, and `*` comes last.
constexpr int kJointNameRank = 0;
constexpr int kStarRank = 4;
int part_rank(int part) {
  switch (part) {
    case kHands:
      return 1;
    case kLegs:
    case kArms:
      return 3;
    default:
      return 2;
  }
}

// The parts a role puts a joint in (a bit per Part); 0 for roles outside every part.
unsigned parts_of_role(const std::string& role) {
  const bool left = role.rfind("left ", 0) == 0, right = role.rfind("right ", 0) == 0;
  const std::string body = left ? role.substr(5) : right ? role.substr(6) : role;
  auto bit = [](int p) { return 1u << p; };
  if (body == "spine") return bit(kSpine);
  if (body == "neck" || body == "head") return bit(kHead);
  if (!left && !right) return 0;  // root, hips
  if (body == "hip joint" || body == "upper leg" || body == "lower leg" || body == "foot" || body == "toe")
    return bit(kLegs) | bit(left ? kLeftLeg : kRightLeg);
  if (body == "shoulder" || body == "upper arm" || body == "lower arm") return bit(kArms) | bit(left ? kLeftArm : kRightArm);
  if (body == "hand") return bit(kArms) | bit(left ? kLeftArm : kRightArm) | bit(kHands);
  return 0;
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> items;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t comma = std::min(text.find(',', start), text.size());
    std::string item = text.substr(start, comma - start);
    item.erase(0, item.find_first_not_of(" \t"));
    item.erase(item.find_last_not_of(" \t") + 1);
    items.push_back(item);
    start = comma + 1;
  }
  return items;
}

}  // namespace

const std::vector<std::string>& body_part_names() {
  static const std::vector<std::string> names = {"legs", "left_leg", "right_leg", "spine", "head",
                                                 "arms", "left_arm", "right_arm", "hands"};
  return names;
}

std::vector<std::vector<int>> body_part_joints(const Skeleton& skeleton, const std::vector<int>& global_joints) {
  std::vector<unsigned> parts(skeleton.size(), 0);
  std::vector<char> global(skeleton.size(), 0);
  for (int j : global_joints) global[j] = 1;
  for (int j = 0; j < skeleton.size(); ++j) {
    if (global[j]) continue;
    const std::string role = joint_role(skeleton.joints[j].name);
    const int parent = skeleton.joints[j].parent;
    // Fingers and end joints have no role: they go with the hand (or whatever holds them).
    parts[j] = role.empty() && parent >= 0 ? parts[parent] : parts_of_role(role);
  }
  std::vector<std::vector<int>> out(kPartCount);
  for (int j = 0; j < skeleton.size(); ++j)
    for (int p = 0; p < kPartCount; ++p)
      if (parts[j] & (1u << p)) out[p].push_back(j);
  return out;
}

std::vector<int> finger_joints(const Skeleton& skeleton, const std::vector<int>& global_joints) {
  const std::vector<int> hands = body_part_joints(skeleton, global_joints)[kHands];
  std::vector<int> out;
  for (const int j : hands)
    if (const int parent = skeleton.joints[j].parent; parent >= 0 && std::find(hands.begin(), hands.end(), parent) != hands.end())
      out.push_back(j);
  return out;
}

JointControl JointControl::all(int joints, const std::vector<int>& global_joints, double gain) {
  JointControl c{std::vector<char>(joints, 1), std::vector<double>(joints, gain)};
  for (int j : global_joints) {
    c.edited[j] = 0;
    c.gain[j] = 1.0;
  }
  return c;
}

Result<JointControl> read_joint_control(const Skeleton& skeleton, const std::vector<int>& global_joints, const std::string& joints,
                                        const std::string& gains, double default_gain, double min_gain, double max_gain,
                                        const std::vector<std::pair<std::string, int>>& aliases, const std::string& option_joints,
                                        const std::string& option_gains) {
  const int n = skeleton.size();
  const std::vector<std::vector<int>> parts = body_part_joints(skeleton, global_joints);
  std::vector<char> global(n, 0);
  for (int j : global_joints) global[j] = 1;
  auto known_names = [&] {
    std::string list;
    for (const std::string& p : body_part_names()) list += (list.empty() ? "" : ", ") + p;
    return "parts: " + list + "; or a joint name of the skeleton";
  };
  // The joints a name stands for and how specific it is; an error for an unknown name.
  struct Named {
    std::vector<int> joints;
    int rank = kJointNameRank;
  };
  auto resolve = [&](const std::string& name, const std::string& option) -> Result<Named> {
    const auto& names = body_part_names();
    if (const auto it = std::find(names.begin(), names.end(), name); it != names.end()) {
      const int p = static_cast<int>(it - names.begin());
      if (parts[p].empty())
        return error_at(option, "the part " + quoted(name) + " has no joint on this skeleton (no joint name reads as one of its roles)");
      return Named{parts[p], part_rank(p)};
    }
    int j = skeleton.find(name);
    for (const auto& [alias, joint] : aliases)
      if (j < 0 && alias == name) j = joint;
    if (j < 0) return error_at(option, "unknown part or joint " + quoted(name) + " (" + known_names() + ")");
    if (global[j])
      return error_at(option, quoted(name) + " carries the clip's global motion (root and hips), which has no expression to edit");
    return Named{{j}, kJointNameRank};
  };

  JointControl control{std::vector<char>(n, 0), std::vector<double>(n, 1.0)};
  if (joints.empty()) {
    control = JointControl::all(n, global_joints, 1.0);
  } else {
    for (const std::string& item : split_list(joints)) {
      if (item.empty())
        return error_at(option_joints, "empty entry in " + quoted(joints) + " (a comma-separated list of parts and joints)");
      Result<Named> named = resolve(item, option_joints);
      if (!named) return named.status().error();
      for (int j : named.value().joints) control.edited[j] = 1;
    }
  }

  // Gains: the most specific entry holding a joint wins; two entries of one rank cannot both hold
  // a joint (parts of one rank do not overlap), so only a repeated name is ambiguous.
  std::vector<int> rank(n, kStarRank + 1);
  std::vector<double> gain(n, default_gain);
  auto parse_gain = [&](const std::string& text, const std::string& entry) -> Result<double> {
    char* end = nullptr;
    const double g = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || !std::isfinite(g) || g < min_gain || g > max_gain)
      return error_at(option_gains, "must be a number from " + number_text(min_gain) + " to " + number_text(max_gain) + ", got " +
                                        quoted(text) + (entry == text ? "" : " in " + quoted(entry)));
    return g;
  };
  if (!gains.empty() && gains.find('=') == std::string::npos) {
    Result<double> g = parse_gain(gains, gains);
    if (!g) return g.status().error();
    std::fill(gain.begin(), gain.end(), g.value());
  } else if (!gains.empty()) {
    std::vector<std::string> seen;
    for (const std::string& entry : split_list(gains)) {
      const std::size_t eq = entry.find('=');
      if (eq == std::string::npos)
        return error_at(option_gains, "expected a number or NAME=GAIN entries (e.g. arms=1.5,head=0.5,*=1), got " + quoted(entry));
      std::string name = entry.substr(0, eq), value = entry.substr(eq + 1);
      name.erase(name.find_last_not_of(" \t") + 1);
      value.erase(0, value.find_first_not_of(" \t"));
      if (std::find(seen.begin(), seen.end(), name) != seen.end()) return error_at(option_gains, quoted(name) + " is given twice");
      seen.push_back(name);
      Result<double> g = parse_gain(value, entry);
      if (!g) return g.status().error();
      Named named;
      if (name == "*") {
        named.rank = kStarRank;
        for (int j = 0; j < n; ++j) named.joints.push_back(j);
      } else {
        Result<Named> r = resolve(name, option_gains);
        if (!r) return r.status().error();
        named = std::move(r).value();
        // A gain for joints the edit leaves out would do nothing, without a word.
        if (std::none_of(named.joints.begin(), named.joints.end(), [&](int j) { return control.edited[j] != 0; }))
          return error_at(option_gains, quoted(name) + " is not among the joints edited (" + option_joints + " " + quoted(joints) +
                                            "): its gain would change nothing");
      }
      for (int j : named.joints)
        if (named.rank < rank[j]) {
          rank[j] = named.rank;
          gain[j] = g.value();
        }
    }
  }
  for (int j = 0; j < n; ++j) control.gain[j] = control.edited[j] ? gain[j] : 1.0;
  return control;
}

}  // namespace decouple
