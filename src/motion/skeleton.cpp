#include "motion/skeleton.h"

#include <algorithm>
#include <cmath>
#include <unordered_set>

namespace decouple {
namespace {

constexpr std::string_view kChannelNames[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};

bool is_rotation(Channel c) { return c >= Channel::Xrotation; }

// Checks one kind of channel (positions or rotations) of a joint: 0 or 3 distinct axes.
bool distinct_triple_or_none(const std::vector<Channel>& channels, bool rotations) {
  bool seen[3] = {false, false, false};
  int count = 0;
  for (Channel c : channels) {
    if (is_rotation(c) != rotations) continue;
    const int axis = static_cast<int>(c) % 3;
    if (seen[axis]) return false;
    seen[axis] = true;
    ++count;
  }
  return count == 0 || count == 3;
}

std::string channel_list(const std::vector<Channel>& channels) {
  std::string s;
  for (Channel c : channels) {
    if (!s.empty()) s += ' ';
    s += channel_name(c);
  }
  return s.empty() ? "no channels" : s;
}

}  // namespace

std::string_view channel_name(Channel c) { return kChannelNames[static_cast<int>(c)]; }

std::optional<Channel> parse_channel(std::string_view name) {
  for (int i = 0; i < 6; ++i)
    if (name == kChannelNames[i]) return static_cast<Channel>(i);
  return std::nullopt;
}

std::vector<int> Skeleton::translation_slots() const {
  std::vector<int> slots(joints.size(), -1);
  int n = 0;
  for (int j = 0; j < size(); ++j)
    if (joints[j].has_position_channels()) slots[j] = n++;
  return slots;
}

int Skeleton::translated_joint_count() const {
  return static_cast<int>(std::count_if(joints.begin(), joints.end(), [](const Joint& j) { return j.has_position_channels(); }));
}

bool Joint::has_position_channels() const {
  for (Channel c : channels)
    if (!is_rotation(c)) return true;
  return false;
}

int Joint::rotation_channel_count() const {
  int n = 0;
  for (Channel c : channels) n += is_rotation(c) ? 1 : 0;
  return n;
}

EulerOrder Joint::rotation_order() const {
  EulerOrder order;
  int n = 0;
  for (Channel c : channels) {
    if (is_rotation(c) && n < 3) order.axes[n++] = static_cast<Axis>(static_cast<int>(c) - 3);
  }
  return order;
}

int Skeleton::find(std::string_view name) const {
  for (int j = 0; j < size(); ++j)
    if (joints[j].name == name) return j;
  return -1;
}

int Skeleton::channel_count() const {
  int n = 0;
  for (const Joint& j : joints) n += static_cast<int>(j.channels.size());
  return n;
}

std::vector<int> Skeleton::children(int j) const {
  std::vector<int> out;
  for (int c = j + 1; c < size(); ++c)
    if (joints[c].parent == j) out.push_back(c);
  return out;
}

int Skeleton::end_site_count() const {
  int n = 0;
  for (const Joint& j : joints) n += j.end_site ? 1 : 0;
  return n;
}

Status Skeleton::validate() const {
  if (joints.empty()) return Error{"skeleton has no joints"};
  if (joints[0].parent != -1) return Error{"joint " + quoted(joints[0].name) + " (index 0) must be the root"};
  std::unordered_set<std::string_view> names;
  for (int j = 0; j < size(); ++j) {
    const Joint& joint = joints[j];
    const std::string label = "joint " + quoted(joint.name);
    if (joint.name.empty()) return Error{"joint " + std::to_string(j) + " has an empty name"};
    if (!names.insert(joint.name).second) return Error{"duplicate joint name " + quoted(joint.name)};
    if (j > 0 && joint.parent == -1) return Error{label + " is a second root (only one ROOT allowed)"};
    // Parents before children makes the hierarchy a tree without cycles by construction.
    if (j > 0 && (joint.parent < 0 || joint.parent >= j))
      return Error{label + " has parent index " + std::to_string(joint.parent) + ", which is not an earlier joint (cycle or bad order)"};
    if (!joint.offset.allFinite()) return Error{label + " has a non-finite OFFSET"};
    if (joint.end_site && !joint.end_site->allFinite()) return Error{label + " has a non-finite End Site OFFSET"};
    if (!distinct_triple_or_none(joint.channels, /*rotations=*/false))
      return Error{label + " has an unsupported position channel set (" + channel_list(joint.channels) +
                   "); need none or X, Y and Z once each"};
    if (!distinct_triple_or_none(joint.channels, /*rotations=*/true))
      return Error{label + " has an unsupported rotation channel set (" + channel_list(joint.channels) +
                   "); need none or X, Y and Z once each"};
  }
  return Status::success();
}

bool Skeleton::same_hierarchy(const Skeleton& other) const {
  if (size() != other.size()) return false;
  for (int j = 0; j < size(); ++j) {
    const Joint &a = joints[j], &b = other.joints[j];
    if (a.name != b.name || a.parent != b.parent || a.channels != b.channels) return false;
  }
  return true;
}

std::string Skeleton::hierarchy_differences(const Skeleton& other, int max_items) const {
  std::string out;
  int items = 0;
  auto add = [&](const std::string& item) {
    if (items < max_items) out += (out.empty() ? "" : "; ") + item;
    ++items;
  };
  const int n = std::max(size(), other.size());
  for (int j = 0; j < n; ++j) {
    if (j >= size()) {
      add("extra joint " + quoted(other.joints[j].name));
      continue;
    }
    if (j >= other.size()) {
      add("missing joint " + quoted(joints[j].name));
      continue;
    }
    const Joint &a = joints[j], &b = other.joints[j];
    if (a.name != b.name) {
      add("joint " + std::to_string(j) + " is " + quoted(a.name) + " vs " + quoted(b.name));
    } else if (a.parent != b.parent) {
      auto parent = [](const Skeleton& s, int p) { return p < 0 ? std::string("(root)") : s.joints[p].name; };
      add(quoted(a.name) + " has parent " + quoted(parent(*this, a.parent)) + " vs " + quoted(parent(other, b.parent)));
    } else if (a.channels != b.channels) {
      add(quoted(a.name) + " channels '" + channel_list(a.channels) + "' vs '" + channel_list(b.channels) + "'");
    }
  }
  if (items > max_items) out += "; and " + std::to_string(items - max_items) + " more";
  return out;
}

}  // namespace decouple
