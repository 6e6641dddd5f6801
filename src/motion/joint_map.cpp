#include "motion/joint_map.h"

#include <algorithm>
#include <cctype>
#include <map>

namespace decouple {
namespace {

// The words of a joint name: split at separators and at lower-to-upper case changes, lower case,
// after any namespace prefix ("mixamorig7:LeftArm" -> left, arm).
std::vector<std::string> words_of(const std::string& full_name) {
  const std::string name = unprefixed_name(full_name);
  std::vector<std::string> words;
  std::string word;
  auto flush = [&] {
    if (!word.empty()) words.push_back(word);
    word.clear();
  };
  for (std::size_t i = 0; i < name.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(name[i]);
    if (!std::isalnum(c)) {
      flush();
      continue;
    }
    // "LHipJoint": a capital after a capital that starts a word ("LH") splits only before a
    // capital followed by a lower-case letter.
    const bool upper = std::isupper(c) != 0;
    const bool after_lower = i > 0 && std::islower(static_cast<unsigned char>(name[i - 1]));
    const bool acronym_end = i > 0 && std::isupper(static_cast<unsigned char>(name[i - 1])) && i + 1 < name.size() &&
                             std::islower(static_cast<unsigned char>(name[i + 1]));
    const bool digit_after_alpha = std::isdigit(c) && i > 0 && std::isalpha(static_cast<unsigned char>(name[i - 1]));
    if ((upper && (after_lower || acronym_end)) || digit_after_alpha) flush();
    word += static_cast<char>(std::tolower(c));
  }
  flush();
  return words;
}

// Per model joint, the rig joint with its name: the same name, else the only rig joint whose name
// without its prefix is it (two "x:Hips" and "y:Hips" leave the hips to the roles). Names mean
// roles only within one naming: MocapBank's "LeftShoulder" is an upper arm, CMU's a clavicle, and
// Bandai's "Spine1" sits where CMU's "Spine" does. So names win over roles only on a rig that
// names every model joint that has a role (CMU's naming, maybe prefixed); elsewhere they match
// only the joints without a role (fingers, thumbs). Writes `rig_joint` [model joints] and returns
// per rig joint whether it was taken.
std::vector<char> exact_name_matches(const Skeleton& model, const Skeleton& rig, const std::vector<std::string>& model_roles,
                                     std::vector<int>& rig_joint) {
  std::map<std::string, std::vector<int>> by_name;
  for (int r = 0; r < rig.size(); ++r) by_name[unprefixed_name(rig.joints[r].name)].push_back(r);
  std::vector<int> named(model.size(), -1);
  bool all_roles_named = true;
  for (int j = 0; j < model.size(); ++j) {
    named[j] = rig.find(model.joints[j].name);
    if (const auto it = by_name.find(model.joints[j].name); named[j] < 0 && it != by_name.end() && it->second.size() == 1)
      named[j] = it->second.front();
    all_roles_named = all_roles_named && (model_roles[j].empty() || named[j] >= 0);
  }
  std::vector<char> taken(rig.size(), 0);
  for (int j = 0; j < model.size(); ++j) {
    const int r = named[j];
    if (r < 0 || taken[r] || (!all_roles_named && !model_roles[j].empty())) continue;
    rig_joint[j] = r;
    taken[r] = 1;
  }
  return taken;
}

// The role of the words left once the side is taken out.
std::string body_role(const std::string& part) {
  static const std::map<std::string, std::string> roles = {{"hips", "hips"},          {"pelvis", "hips"},       {"hip", "hips"},
                                                           {"root", "root"},          {"upleg", "upper leg"},   {"upperleg", "upper leg"},
                                                           {"thigh", "upper leg"},    {"femur", "upper leg"},   {"leg", "lower leg"},
                                                           {"lowerleg", "lower leg"}, {"knee", "lower leg"},    {"shin", "lower leg"},
                                                           {"calf", "lower leg"},     {"tibia", "lower leg"},   {"foot", "foot"},
                                                           {"ankle", "foot"},         {"toebase", "toe"},       {"toe", "toe"},
                                                           {"toes", "toe"},           {"ball", "toe"},          {"shoulder", "shoulder"},
                                                           {"clavicle", "shoulder"},  {"collar", "shoulder"},   {"arm", "upper arm"},
                                                           {"upperarm", "upper arm"}, {"humerus", "upper arm"}, {"forearm", "lower arm"},
                                                           {"lowerarm", "lower arm"}, {"elbow", "lower arm"},   {"radius", "lower arm"},
                                                           {"hand", "hand"},          {"wrist", "hand"},        {"hipjoint", "hip joint"},
                                                           {"spine", "spine"},        {"chest", "spine"},       {"lowerback", "spine"},
                                                           {"upperback", "spine"},    {"abdomen", "spine"},     {"torso", "spine"},
                                                           {"thorax", "spine"},       {"neck", "neck"},         {"head", "head"}};
  const auto it = roles.find(part);
  return it == roles.end() ? "" : it->second;
}

// Each pair's rig joint must lie below the rig joint of the model joint's nearest played ancestor
// (and above none of its ancestors'): the mapping turns each joint in its parent's frame.
Status check_pairs_keep_hierarchy(const Skeleton& model, const Skeleton& rig, const std::vector<JointPair>& pairs,
                                  const std::vector<int>& rig_joint, const std::string& source) {
  auto below = [&](int r, int ancestor) {
    for (int a = rig.joints[r].parent; a >= 0; a = rig.joints[a].parent)
      if (a == ancestor) return true;
    return false;
  };
  for (const JointPair& p : pairs) {
    const int j = model.find(p.model), r = rig_joint[j];
    if (r < 0) continue;
    int a = model.joints[j].parent;
    while (a >= 0 && rig_joint[a] < 0) a = model.joints[a].parent;
    if (a < 0 || below(r, rig_joint[a])) continue;
    return error_at(p.where.empty() ? source : p.where, "the joint map gives " + quoted(p.rig) + " for " + quoted(p.model) +
                                                            ", but it is not below " + quoted(rig.joints[rig_joint[a]].name) +
                                                            ", which plays its parent " + quoted(model.joints[a].name) +
                                                            " (a joint map keeps the hierarchy)");
  }
  return Status::success();
}

}  // namespace

std::string unprefixed_name(const std::string& name) {
  const auto cut = name.find_last_of(":|");
  return cut == std::string::npos ? name : name.substr(cut + 1);
}

std::string joint_role(const std::string& name) {
  std::vector<std::string> words = words_of(name);
  std::string side;
  std::vector<std::string> rest;
  for (const std::string& w : words) {
    if (side.empty() && (w == "left" || w == "l")) {
      side = "left ";
    } else if (side.empty() && (w == "right" || w == "r")) {
      side = "right ";
    } else if (std::isdigit(static_cast<unsigned char>(w[0]))) {
      continue;  // Spine1, Neck1: the chain order tells them apart
    } else {
      rest.push_back(w);
    }
  }
  std::string part;
  for (const std::string& w : rest) part += w;
  // Hands' fingers and end joints are not matched by role.
  for (const std::string& w : rest)
    if (w == "thumb" || w == "index" || w == "middle" || w == "ring" || w == "pinky" || w == "finger" || w == "fingers" || w == "end" ||
        w == "top")
      return "";
  const std::string role = body_role(part);
  if (role.empty()) return "";
  const bool sided = role != "hips" && role != "root" && role != "spine" && role != "neck" && role != "head";
  if (sided != !side.empty()) return role == "hips" && !side.empty() ? side + "upper leg" : "";  // MocapBank's LeftHip
  return side + role;
}

Result<JointMap> map_joints(const Skeleton& model, const Skeleton& rig, const std::string& source, const std::vector<JointPair>& pairs) {
  // Roles of the rig's joints; a rig with a collar joint calls its upper arm "shoulder"
  // (MocapBank: LeftCollar > LeftShoulder > LeftElbow).
  std::vector<std::string> rig_roles(rig.size());
  for (int j = 0; j < rig.size(); ++j) rig_roles[j] = joint_role(rig.joints[j].name);
  for (int j = 0; j < rig.size(); ++j) {
    const int parent = rig.joints[j].parent;
    const bool has_collar_parent = parent >= 0 && rig_roles[parent] == rig_roles[j] && rig_roles[j].find("shoulder") != std::string::npos;
    if (has_collar_parent) rig_roles[j].replace(rig_roles[j].find("shoulder"), 8, "upper arm");
  }
  JointMap map;
  map.rig_joint.assign(model.size(), -1);
  std::vector<std::string> model_roles(model.size());
  for (int j = 0; j < model.size(); ++j) model_roles[j] = joint_role(model.joints[j].name);
  // Names first (exact_name_matches says when); roles match the joints left over.
  const std::vector<char> named = exact_name_matches(model, rig, model_roles, map.rig_joint);
  std::vector<char> used(rig.size(), 0);
  // Chains (spine, neck): model joints of a role in order from the hips, matched to the rig's
  // joints of that role in order, evenly when the counts differ.
  std::map<std::string, std::vector<int>> model_by_role, rig_by_role;
  for (int j = 0; j < model.size(); ++j)
    if (!model_roles[j].empty() && map.rig_joint[j] < 0) model_by_role[model_roles[j]].push_back(j);
  for (int j = 0; j < rig.size(); ++j)
    if (!rig_roles[j].empty() && !named[j]) rig_by_role[rig_roles[j]].push_back(j);
  for (const auto& [role, model_joints] : model_by_role) {
    const auto found = rig_by_role.find(role);
    if (found == rig_by_role.end()) continue;
    const std::vector<int>& rig_joints = found->second;
    const std::size_t m = model_joints.size(), r = rig_joints.size();
    if (m <= r) {
      for (std::size_t k = 0; k < m; ++k) map.rig_joint[model_joints[k]] = rig_joints[m == 1 ? 0 : k * (r - 1) / (m - 1)];
    } else {
      for (std::size_t k = 0; k < r; ++k) map.rig_joint[model_joints[r == 1 ? 0 : k * (m - 1) / (r - 1)]] = rig_joints[k];
    }
  }
  std::vector<int> given(rig.size(), -1);  // per rig joint: the pair that gave it
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const JointPair& p = pairs[k];
    const std::string& where = p.where.empty() ? source : p.where;
    const int j = model.find(p.model), r = p.rig.empty() ? -1 : rig.find(p.rig);
    if (j < 0) return error_at(where, "the joint map names " + quoted(p.model) + ", which is not a joint of the model");
    if (!p.rig.empty() && r < 0)
      return error_at(where, "the joint map names " + quoted(p.rig) + ", which is not a joint of the clip's rig");
    if (r >= 0 && given[r] >= 0 && pairs[given[r]].model != p.model)
      return error_at(where, "the joint map gives " + quoted(p.rig) + " for both " + quoted(pairs[given[r]].model) + " and " +
                                 quoted(p.model) + "; a rig joint plays one model joint");
    if (r >= 0) given[r] = static_cast<int>(k);
    for (int& other : map.rig_joint)
      if (r >= 0 && other == r) other = -1;  // a rig joint plays one model joint
    map.rig_joint[j] = r;
  }
  DECOUPLE_RETURN_IF_ERROR(check_pairs_keep_hierarchy(model, rig, pairs, map.rig_joint, source));
  for (int j = 0; j < model.size(); ++j) {
    if (map.rig_joint[j] >= 0) {
      used[map.rig_joint[j]] = 1;
    } else {
      map.model_only.push_back(model.joints[j].name);
    }
  }
  for (int j = 0; j < rig.size(); ++j)
    if (!used[j]) map.rig_only.push_back(rig.joints[j].name);
  // The body mechanics needs the hips and both legs.
  std::string missing;
  for (const char* role : {"hips", "left upper leg", "left lower leg", "left foot", "right upper leg", "right lower leg", "right foot"}) {
    bool played = false;
    for (int j = 0; j < model.size(); ++j) played = played || (model_roles[j] == role && map.rig_joint[j] >= 0);
    if (!played) missing += (missing.empty() ? "" : ", ") + std::string(role);
  }
  if (!missing.empty()) {
    std::string found;
    for (const auto& [role, joints] : rig_by_role) found += (found.empty() ? "" : ", ") + role + " (" + rig.joints[joints[0]].name + ")";
    return error_at(
        source,
        "cannot map this rig onto the model: no joint found for " + missing + "; found " + (found.empty() ? "no known joint" : found) +
            ". Joint names are read by role (Hips or pelvis, LeftUpLeg or thigh_l, LeftLeg or knee_l, LeftFoot or ankle_l, ...); "
            "name the rest in a joint map, --joint-map map.yaml with 'joints: {LeftUpLeg: my_thigh_l, ...}' (model joint: rig joint)");
  }
  return map;
}

}  // namespace decouple
