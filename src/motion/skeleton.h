#pragma once
// Skeleton: the joint hierarchy of a clip, as a BVH HIERARCHY section describes it.
//
// Units are the file's (centimetres for the CMU and Bandai clips). Joints are stored parents
// before children (the order of a BVH file); index 0 is the root.

#include "core/quaternion.h"
#include "core/result.h"

#include <Eigen/Core>

#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace decouple {

/// One BVH channel. Position channels are local translations, rotation channels degrees in files.
enum class Channel : std::uint8_t { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

/// "Xposition" ... "Zrotation".
std::string_view channel_name(Channel c);
/// Parses a BVH channel name (case-sensitive, as BVH writes them); nullopt when unknown.
std::optional<Channel> parse_channel(std::string_view name);

struct Joint {
  std::string name;
  int parent = -1;                                   ///< index of the parent joint; -1 for the root
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  ///< rest translation from the parent (file units)
  std::vector<Channel> channels;                     ///< in file order
  std::optional<Eigen::Vector3d> end_site;           ///< "End Site" offset, when the joint ends a chain

  /// True when the joint has 3 position channels: they *replace* `offset` frame by frame
  /// (how the Bandai clips and three.js read them; adding them would double every bone).
  bool has_position_channels() const;
  /// Number of rotation channels (0 or 3 in a valid skeleton).
  int rotation_channel_count() const;
  /// The order of the rotation channels; only meaningful when rotation_channel_count() == 3.
  EulerOrder rotation_order() const;
};

/// A joint hierarchy. A plain value type: build it, then call validate() before using it.
struct Skeleton {
  std::vector<Joint> joints;

  int size() const { return static_cast<int>(joints.size()); }
  /// Index of the joint called `name`, or -1.
  int find(std::string_view name) const;
  /// Values per MOTION line (sum of all joints' channel counts).
  int channel_count() const;
  /// Indices of the children of joint `j`, in order.
  std::vector<int> children(int j) const;
  /// Number of joints with an End Site.
  int end_site_count() const;
  /// Per joint, its index among the joints with position channels (their translations are stored
  /// in that order, the Clip layout), or -1 for a joint whose position is its OFFSET.
  std::vector<int> translation_slots() const;
  /// Number of joints with position channels.
  int translated_joint_count() const;

  /// Checks the invariants every other piece relies on: at least one joint, exactly one root at
  /// index 0, every parent index earlier than its child (so no cycles), unique non-empty names,
  /// finite offsets, and per joint 0 or 3 distinct position channels and 0 or 3 distinct rotation
  /// channels. The message is the "what" part only (it names the offending joint); callers that
  /// know the file or line add them in front.
  Status validate() const;

  /// True when both have the same joint names, parents and channel layouts (offsets may differ:
  /// the same hierarchy on another actor).
  bool same_hierarchy(const Skeleton& other) const;
  /// Human-readable list of what differs in hierarchy (names, parents, channels), one item per
  /// joint, at most `max_items` items; empty when same_hierarchy().
  std::string hierarchy_differences(const Skeleton& other, int max_items = 8) const;
};

}  // namespace decouple
