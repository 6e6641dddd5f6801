#include "motion/asf_amc.h"

#include "core/file_io.h"
#include "motion/bvh.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>

namespace decouple {
namespace {

// Caps checked before anything is allocated from what a file says.
constexpr int kMaxBones = 1024;
constexpr int kMaxAmcFrames = 1 << 22;

// CMU's bone names as the BVH conversions in ../shared/mocap call them (SOURCES.md).
const std::map<std::string, std::string>& cmu_names() {
  static const std::map<std::string, std::string> names = {{"root", "Hips"},
                                                           {"lhipjoint", "LHipJoint"},
                                                           {"lfemur", "LeftUpLeg"},
                                                           {"ltibia", "LeftLeg"},
                                                           {"lfoot", "LeftFoot"},
                                                           {"ltoes", "LeftToeBase"},
                                                           {"rhipjoint", "RHipJoint"},
                                                           {"rfemur", "RightUpLeg"},
                                                           {"rtibia", "RightLeg"},
                                                           {"rfoot", "RightFoot"},
                                                           {"rtoes", "RightToeBase"},
                                                           {"lowerback", "LowerBack"},
                                                           {"upperback", "Spine"},
                                                           {"thorax", "Spine1"},
                                                           {"lowerneck", "Neck"},
                                                           {"upperneck", "Neck1"},
                                                           {"head", "Head"},
                                                           {"lclavicle", "LeftShoulder"},
                                                           {"lhumerus", "LeftArm"},
                                                           {"lradius", "LeftForeArm"},
                                                           {"lwrist", "LeftHand"},
                                                           {"lhand", "LeftFingerBase"},
                                                           {"lfingers", "LeftHandIndex1"},
                                                           {"lthumb", "LThumb"},
                                                           {"rclavicle", "RightShoulder"},
                                                           {"rhumerus", "RightArm"},
                                                           {"rradius", "RightForeArm"},
                                                           {"rwrist", "RightHand"},
                                                           {"rhand", "RightFingerBase"},
                                                           {"rfingers", "RightHandIndex1"},
                                                           {"rthumb", "RThumb"}};
  return names;
}

// The lines of a text with their numbers, blank lines and '#' comments left out.
struct Line {
  int number;
  std::vector<std::string> words;
};

// A text's lines one at a time (Line reused, so reading allocates only as a line needs).
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) {}
  /// The next line with words into `line`; false at the end.
  bool next(Line& line) {
    while (!done_) {
      // Lines end in LF, CRLF or a lone CR (old Mac files: one line otherwise, with no hint why).
      const std::size_t end = std::min(text_.find_first_of("\r\n", at_), text_.size());
      ++number_;
      std::string_view text = text_.substr(at_, end - at_);
      if (const auto hash = text.find('#'); hash != std::string_view::npos) text = text.substr(0, hash);
      done_ = end == text_.size();
      at_ = end + (end + 1 < text_.size() && text_[end] == '\r' && text_[end + 1] == '\n' ? 2 : 1);
      line.number = number_;
      line.words.clear();
      std::size_t i = 0;
      while (i < text.size()) {
        while (i < text.size() && std::isspace(static_cast<unsigned char>(text[i]))) ++i;
        std::size_t j = i;
        while (j < text.size() && !std::isspace(static_cast<unsigned char>(text[j]))) ++j;
        if (j > i) line.words.emplace_back(text.substr(i, j - i));
        i = j;
      }
      if (!line.words.empty()) return true;
    }
    return false;
  }

 private:
  std::string_view text_;
  std::size_t at_ = 0;
  int number_ = 0;
  bool done_ = false;
};

std::vector<Line> words_by_line(std::string_view text) {
  std::vector<Line> lines;
  LineReader reader(text);
  for (Line l; reader.next(l);) lines.push_back(l);
  return lines;
}

// The rotation of angles about x, y and z (radians, in that order in `xyz`) applied in `order`.
Quat euler_rotation(const Eigen::Vector3d& xyz, const EulerOrder& order) {
  // quat_from_euler takes the angles in the order of its axes.
  Eigen::Vector3d ordered;
  for (int k = 0; k < 3; ++k) ordered[k] = xyz[static_cast<int>(order.axes[k])];
  return quat_from_euler(ordered, order);
}

class AsfParser {
 public:
  AsfParser(std::string_view text, const std::string& source) : lines_(words_by_line(text)), source_(source) {}

  Result<AsfSkeleton> parse() {
    for (line_ = 0; line_ < lines_.size();) {
      const std::string& keyword = word(0);
      if (keyword == ":units") {
        DECOUPLE_RETURN_IF_ERROR(units());
      } else if (keyword == ":root") {
        DECOUPLE_RETURN_IF_ERROR(root());
      } else if (keyword == ":bonedata") {
        DECOUPLE_RETURN_IF_ERROR(bonedata());
      } else if (keyword == ":hierarchy") {
        DECOUPLE_RETURN_IF_ERROR(hierarchy());
      } else {
        ++line_;  // :version, :name, :documentation and its text
      }
    }
    if (!saw_hierarchy_) return error_at(source_, "no :hierarchy section");
    return build();
  }

 private:
  struct Bone {
    std::string name;
    Eigen::Vector3d direction = Eigen::Vector3d::Zero();
    double length = 0.0;
    Quat axis = Quat::Identity();
    std::vector<int> dofs;  // 0..2 = rx ry rz, in the order listed
    std::vector<std::string> children;
    int line = 0;
  };

  const std::string& word(std::size_t i) const {
    static const std::string kNone;
    return i < lines_[line_].words.size() ? lines_[line_].words[i] : kNone;
  }
  std::size_t words() const { return lines_[line_].words.size(); }
  bool section_start() const { return word(0)[0] == ':'; }
  Error error(const std::string& what) const {
    if (lines_.empty()) return error_at(source_, what);
    return error_at(source_ + ":" + std::to_string(line_ < lines_.size() ? lines_[line_].number : lines_.back().number), what);
  }

  Status number(std::size_t i, double& out) const {
    if (!parse_bvh_number(word(i), out) || !std::isfinite(out)) return error("expected a number, found " + quoted(word(i)));
    return Status::success();
  }

  // "XYZ" style: the order three angles are applied in.
  Status order(std::size_t i, EulerOrder& out) const {
    const std::string& o = word(i);
    if (o.size() != 3) return error("expected an axis order such as XYZ, found " + quoted(o));
    for (int k = 0; k < 3; ++k) {
      const char c = static_cast<char>(std::toupper(static_cast<unsigned char>(o[k])));
      if (c < 'X' || c > 'Z') return error("expected an axis order such as XYZ, found " + quoted(o));
      // The first letter acts first, so it is the rightmost factor: R = R3 * R2 * R1.
      out.axes[2 - k] = static_cast<Axis>(c - 'X');
    }
    if (!out.valid()) return error("the axis order " + quoted(o) + " repeats an axis");
    return Status::success();
  }

  // Three angles and their order from words i..i+3, as a rotation.
  Status rotation(std::size_t i, Quat& out) const {
    Eigen::Vector3d angles;
    for (int k = 0; k < 3; ++k) DECOUPLE_RETURN_IF_ERROR(number(i + k, angles[k]));
    EulerOrder o;
    DECOUPLE_RETURN_IF_ERROR(order(i + 3, o));
    out = euler_rotation(angles * result_.angle_to_radians, o);
    return Status::success();
  }

  Status units() {
    for (++line_; line_ < lines_.size() && !section_start(); ++line_) {
      double v = 0;
      if (word(0) == "length") {
        DECOUPLE_RETURN_IF_ERROR(number(1, v));
        // CMU writes 0.45; a unit a million times off either way is a broken file, and 1e-300
        // would turn every bone into infinity.
        if (!(v >= 1e-6 && v <= 1e6)) return error("length unit must be from 1e-6 to 1e6, found " + quoted(word(1)));
        result_.length_to_cm = 2.54 / v;
      } else if (word(0) == "angle") {
        if (word(1) != "deg" && word(1) != "rad") return error("angle unit must be deg or rad, found " + quoted(word(1)));
        result_.angle_to_radians = word(1) == "deg" ? kRadiansPerDegree : 1.0;
      }
    }
    return Status::success();
  }

  Status root() {
    for (++line_; line_ < lines_.size() && !section_start(); ++line_) {
      if (word(0) == "order") {
        result_.root_order.clear();
        for (std::size_t i = 1; i < words(); ++i) {
          static const std::map<std::string, int> kinds = {{"TX", 0}, {"TY", 1}, {"TZ", 2}, {"RX", 3}, {"RY", 4}, {"RZ", 5}};
          std::string w = word(i);
          std::transform(w.begin(), w.end(), w.begin(), [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
          const auto kind = kinds.find(w);
          if (kind == kinds.end()) return error("root order: expected TX TY TZ RX RY RZ, found " + quoted(word(i)));
          if (std::count(result_.root_order.begin(), result_.root_order.end(), kind->second))
            return error("root order names " + quoted(word(i)) + " twice");
          result_.root_order.push_back(kind->second);
        }
      } else if (word(0) == "axis") {
        DECOUPLE_RETURN_IF_ERROR(order(1, root_axis_order_));
      } else if (word(0) == "position") {
        for (int k = 0; k < 3; ++k) DECOUPLE_RETURN_IF_ERROR(number(1 + k, root_position_[k]));
      } else if (word(0) == "orientation") {
        for (int k = 0; k < 3; ++k) DECOUPLE_RETURN_IF_ERROR(number(1 + k, root_orientation_[k]));
      }
    }
    return Status::success();
  }

  Status bone_line(Bone& b) {
    const std::string& key = word(0);
    if (key == "id") return Status::success();
    if (key == "name") {
      if (words() != 2) return error("expected one bone name");
      b.name = word(1);
      return Status::success();
    }
    if (key == "direction") {
      for (int k = 0; k < 3; ++k) DECOUPLE_RETURN_IF_ERROR(number(1 + k, b.direction[k]));
      return Status::success();
    }
    if (key == "length") {
      DECOUPLE_RETURN_IF_ERROR(number(1, b.length));
      if (b.length < 0) return error("bone length must not be negative");
      return Status::success();
    }
    if (key == "axis") return rotation(1, b.axis);
    if (key == "dof") {
      for (std::size_t i = 1; i < words(); ++i) {
        static const std::map<std::string, int> axes = {{"rx", 0}, {"ry", 1}, {"rz", 2}};
        std::string dof = word(i);  // any case, as the root's order is read
        std::transform(dof.begin(), dof.end(), dof.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
        const auto a = axes.find(dof);
        if (a == axes.end())
          return error("dof " + quoted(word(i)) + " is not one this reader takes (rx, ry, rz; bones do not stretch or translate)");
        if (std::count(b.dofs.begin(), b.dofs.end(), a->second)) return error("dof " + quoted(word(i)) + " is given twice");
        b.dofs.push_back(a->second);
      }
      return Status::success();
    }
    if (key == "limits") return limits(b);
    if (key == "bodymass" || key == "cofmass") return Status::success();
    return error("unknown bone field " + quoted(key));
  }

  // One (lo hi) pair per dof, over as many lines as there are dofs.
  Status limits(const Bone& b) {
    std::string all;
    for (std::size_t i = 1; i < words(); ++i) all += word(i) + " ";
    for (std::size_t pairs = 1; pairs < b.dofs.size() && line_ + 1 < lines_.size() && lines_[line_ + 1].words[0][0] == '('; ++pairs) {
      ++line_;
      for (std::size_t i = 0; i < words(); ++i) all += word(i) + " ";
    }
    std::replace(all.begin(), all.end(), '(', ' ');
    std::replace(all.begin(), all.end(), ')', ' ');
    std::istringstream in(all);
    std::size_t values = 0;
    for (std::string v; in >> v; ++values) {
      double x = 0;
      const bool infinite = v == "-inf" || v == "inf";
      if (!infinite && (!parse_bvh_number(v, x) || !std::isfinite(x))) return error("limits: expected numbers, found " + quoted(v));
    }
    if (values != 2 * b.dofs.size())
      return error("limits give " + std::to_string(values) + " values, expected 2 for each of the " + std::to_string(b.dofs.size()) +
                   " dofs");
    return Status::success();
  }

  Status bonedata() {
    for (++line_; line_ < lines_.size() && !section_start();) {
      if (word(0) != "begin") return error("expected 'begin' of a bone, found " + quoted(word(0)));
      if (static_cast<int>(bones_.size()) >= kMaxBones) return error("more than " + std::to_string(kMaxBones) + " bones");
      Bone b;
      b.line = lines_[line_].number;
      for (++line_; line_ < lines_.size() && word(0) != "end"; ++line_) {
        if (section_start()) return error("bone without 'end'");
        DECOUPLE_RETURN_IF_ERROR(bone_line(b));
      }
      if (line_ >= lines_.size()) return error_at(source_, "the last bone has no 'end'");
      if (b.name.empty()) return error("bone without a name");
      if (b.name == "root" || index_.count(b.name)) return error("bone " + quoted(b.name) + " is defined twice");
      const double norm = b.direction.norm();
      if (b.length > 0 && !(norm > 1e-9)) return error("bone " + quoted(b.name) + " has no direction");
      if (norm > 0) b.direction /= norm;
      index_[b.name] = bones_.size();
      bones_.push_back(std::move(b));
      ++line_;
    }
    return Status::success();
  }

  Status hierarchy() {
    saw_hierarchy_ = true;
    ++line_;
    if (line_ < lines_.size() && word(0) == "begin") ++line_;
    for (; line_ < lines_.size() && word(0) != "end"; ++line_) {
      const std::string& parent = word(0);
      if (parent != "root" && !index_.count(parent)) return error("hierarchy names the unknown bone " + quoted(parent));
      for (std::size_t i = 1; i < words(); ++i) {
        if (!index_.count(word(i))) return error("hierarchy names the unknown bone " + quoted(word(i)));
        if (parents_.count(word(i))) return error("bone " + quoted(word(i)) + " has two parents");
        parents_[word(i)] = parent;
        children_[parent].push_back(word(i));
      }
    }
    if (line_ < lines_.size()) ++line_;
    return Status::success();
  }

  // Joints in depth-first order from the root; joint of bone b at the end of its parent bone.
  Result<AsfSkeleton> build() {
    if (result_.root_order.empty()) result_.root_order = {0, 1, 2, 3, 4, 5};
    const double cm = result_.length_to_cm;
    Joint root;
    root.name = "Hips";
    root.offset = root_position_ * cm;
    root.channels = {Channel::Xposition, Channel::Yposition, Channel::Zposition,
                     Channel::Zrotation, Channel::Yrotation, Channel::Xrotation};
    result_.skeleton.joints.push_back(root);
    // The orientation's angles are read before :units may have said rad, so they turn into a
    // rotation only now.
    result_.axis.push_back(euler_rotation(root_orientation_ * result_.angle_to_radians, root_axis_order_));
    result_.dof_axes.push_back({});
    result_.bone_names.push_back("root");
    // Depth-first, children in the order the hierarchy lists them.
    std::vector<std::pair<std::string, int>> stack;  // bone, parent joint
    const auto& top = children_["root"];
    for (auto it = top.rbegin(); it != top.rend(); ++it) stack.emplace_back(*it, 0);
    while (!stack.empty()) {
      const auto [name, parent] = stack.back();
      stack.pop_back();
      const Bone& b = bones_[index_[name]];
      Joint j;
      const auto cmu = cmu_names().find(name);
      j.name = cmu == cmu_names().end() ? name : cmu->second;
      j.parent = parent;
      const std::string& parent_bone = result_.bone_names[parent];
      if (parent_bone != "root") {
        const Bone& p = bones_[index_[parent_bone]];
        j.offset = p.direction * p.length * cm;
      }
      j.channels = {Channel::Zrotation, Channel::Yrotation, Channel::Xrotation};
      const auto kids = children_.find(name);
      if (kids == children_.end() || kids->second.empty()) j.end_site = b.direction * b.length * cm;
      const int index = result_.skeleton.size();
      result_.skeleton.joints.push_back(j);
      result_.axis.push_back(b.axis);
      result_.dof_axes.push_back(b.dofs);
      result_.bone_names.push_back(name);
      if (kids != children_.end())
        for (auto it = kids->second.rbegin(); it != kids->second.rend(); ++it) stack.emplace_back(*it, index);
    }
    for (const Bone& b : bones_)
      if (!parents_.count(b.name))
        return error_at(source_ + ":" + std::to_string(b.line), "bone " + quoted(b.name) + " is not in the hierarchy");
    // Every bone has a parent; one the walk from the root never reached sits on a loop of parents
    // (a hierarchy line "ltoes lfemur" with "lhipjoint lfemur" gone).
    for (const Bone& b : bones_) {
      if (std::find(result_.bone_names.begin(), result_.bone_names.end(), b.name) != result_.bone_names.end()) continue;
      std::vector<std::string> path{b.name};
      std::string at = parents_[b.name];
      while (parents_.count(at) && std::find(path.begin(), path.end(), at) == path.end()) {
        path.push_back(at);
        at = parents_[at];
      }
      std::string loop;
      for (const std::string& name : path) loop += name + " -> ";
      return error_at(source_ + ":" + std::to_string(b.line),
                      "bone " + quoted(b.name) + " cannot be reached from the root: its parents form a loop (" + loop + at + ")");
    }
    if (Status s = result_.skeleton.validate(); !s.ok()) return error_at(source_, s.message());
    return result_;
  }

  std::vector<Line> lines_;
  std::string source_;
  std::size_t line_ = 0;
  AsfSkeleton result_;
  std::vector<Bone> bones_;
  std::map<std::string, std::size_t> index_;
  std::map<std::string, std::string> parents_;
  std::map<std::string, std::vector<std::string>> children_;
  Eigen::Vector3d root_position_ = Eigen::Vector3d::Zero(), root_orientation_ = Eigen::Vector3d::Zero();
  EulerOrder root_axis_order_;  // "XYZ" unless the root's axis line says otherwise (axes {Z, Y, X})
  bool saw_hierarchy_ = false;
};

// A line that starts a frame: its number alone. Counting and reading must agree on this, or the
// reader would write past the frames it allocated.
bool is_frame_line(const Line& l) {
  return l.words.size() == 1 &&
         std::all_of(l.words[0].begin(), l.words[0].end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
}

// The rotation of `dofs` applied in order (the first acts first) by `values` radians.
Quat dof_rotation(const std::vector<int>& dofs, const double* values) {
  Quat q = Quat::Identity();
  for (std::size_t k = 0; k < dofs.size(); ++k) q = quat_from_axis_angle(static_cast<Axis>(dofs[k]), values[k]) * q;
  return q;
}

}  // namespace

Result<AsfSkeleton> parse_asf(std::string_view text, const std::string& source) { return AsfParser(text, source).parse(); }

Result<AsfSkeleton> read_asf(const std::string& path) {
  Result<std::string> text = read_file(path);
  if (!text) return text.status().error();
  return parse_asf(text.value(), path);
}

namespace {

// One AMC bone line's values into frame `frame` of `clip`: the root's translation (file units
// scaled to the skeleton's, after the ASF's position) and rotation, or a bone's rotation.
Status set_bone(Clip& clip, const AsfSkeleton& asf, double rad, int frame, int j, const Line& l, const std::string& where) {
  const std::size_t expected = j == 0 ? asf.root_order.size() : asf.dof_axes[j].size();
  if (l.words.size() - 1 != expected)
    return error_at(where, quoted(l.words[0]) + " has " + std::to_string(l.words.size() - 1) + " values, expected " +
                               std::to_string(expected) + " (its dof line in the ASF)");
  double v[6] = {0, 0, 0, 0, 0, 0};
  for (std::size_t k = 0; k < expected; ++k)
    if (!parse_bvh_number(l.words[k + 1], v[k]) || !std::isfinite(v[k]))
      return error_at(where, "expected a number, found " + quoted(l.words[k + 1]));
  const double cm = asf.length_to_cm;
  if (j != 0) {
    double angles[3];
    for (std::size_t k = 0; k < expected; ++k) angles[k] = v[k] * rad;
    clip.rotation(frame, j) = (asf.axis[j] * dof_rotation(asf.dof_axes[j], angles) * asf.axis[j].conjugate()).normalized();
    return Status::success();
  }
  Eigen::Vector3d t = asf.skeleton.joints[0].offset;
  std::vector<int> rotation_axes;
  std::vector<double> angles;
  for (std::size_t k = 0; k < expected; ++k) {
    const int kind = asf.root_order[k];
    if (kind < 3) {
      t[kind] = v[k] * cm + asf.skeleton.joints[0].offset[kind];
      // 1e308 is a number, but not once it is scaled to centimetres.
      if (!std::isfinite(t[kind])) return error_at(where, "root position " + quoted(l.words[k + 1]) + " overflows once in centimetres");
    } else {
      rotation_axes.push_back(kind - 3);
      angles.push_back(v[k] * rad);
    }
  }
  clip.set_local_translation(frame, 0, t);
  clip.rotation(frame, 0) = (asf.axis[0] * dof_rotation(rotation_axes, angles.data()) * asf.axis[0].conjugate()).normalized();
  return Status::success();
}

}  // namespace

Result<Clip> parse_amc(std::string_view text, const AsfSkeleton& asf, double frame_rate, const std::string& source) {
  if (!(frame_rate >= 1.0 && frame_rate <= 1000.0)) return error_at(source, "frame rate must be 1 to 1000 Hz");
  std::map<std::string, int> joint_of;
  for (int j = 0; j < static_cast<int>(asf.bone_names.size()); ++j) joint_of[asf.bone_names[j]] = j;
  // One pass that checks each frame before the next one is added: a file of bare frame numbers
  // stops at its first frame instead of allocating for all of them, and the clip grows only to
  // the caps.
  const int joints = asf.skeleton.size();
  const long long max_frames = std::min<long long>(kMaxAmcFrames, static_cast<long long>(kMaxJointFrames / std::max(1, joints)));
  Clip clip = Clip::make(asf.skeleton, 0, 1.0 / frame_rate);
  const Clip one = Clip::make(asf.skeleton, 1, 1.0 / frame_rate);  // a frame at rest, to append
  int frame = -1;
  long long first_number = 1;
  std::vector<char> seen(joints);
  double rad = asf.angle_to_radians;  // radians per motion angle unit, until the AMC says otherwise
  // Every bone with dofs (and the root) must be in every frame: a missing one would silently
  // stand at rest.
  auto complete = [&](const std::string& where) -> Status {
    for (int j = 0; j < joints; ++j)
      if (!seen[j] && (j == 0 || !asf.dof_axes[j].empty()))
        return error_at(where, "frame " + std::to_string(first_number + frame) + " has no values for bone " + quoted(asf.bone_names[j]));
    return Status::success();
  };
  LineReader reader(text);
  for (Line l; reader.next(l);) {
    const std::string where = source + ":" + std::to_string(l.number);
    const std::string& first = l.words[0];
    if (first[0] == ':') {  // :FULLY-SPECIFIED; :DEGREES or :RADIANS say the motion's angle unit, whatever the ASF's
      if (first == ":RADIANS") rad = 1.0;
      if (first == ":DEGREES") rad = kRadiansPerDegree;
      continue;
    }
    if (is_frame_line(l)) {
      if (frame >= 0) DECOUPLE_RETURN_IF_ERROR(complete(where));
      // Numbers count up by one from wherever the take starts (CMU's 32_01 starts at 120).
      if (first.size() > 12) return error_at(where, "frame number " + quoted(first) + " has more than 12 digits");
      const long long number = std::stoll(first);
      if (frame < 0) first_number = number;
      if (number != first_number + frame + 1)
        return error_at(where, "frame " + first + " out of order (expected " + std::to_string(first_number + frame + 1) + ")");
      if (frame + 1 >= max_frames)
        return error_at(where, "more than " + std::to_string(max_frames) + " frames, more than this reader takes");
      ++frame;
      clip.rotations.insert(clip.rotations.end(), one.rotations.begin(), one.rotations.end());
      clip.translations.insert(clip.translations.end(), one.translations.begin(), one.translations.end());
      ++clip.num_frames;
      std::fill(seen.begin(), seen.end(), 0);
      continue;
    }
    if (frame < 0 && first == "HIERARCHY") return error_at(where, "this is a BVH file (it starts with HIERARCHY); name it .bvh");
    if (frame < 0)
      return error_at(where, "expected a frame number before " + quoted(first) + " (a frame starts with its number on a line of its own)");
    const auto joint = joint_of.find(first);
    if (joint == joint_of.end()) return error_at(where, "unknown bone " + quoted(first) + " (not in the ASF)");
    const int j = joint->second;
    if (seen[j]++) return error_at(where, "bone " + quoted(first) + " given twice in frame " + std::to_string(frame + 1));
    DECOUPLE_RETURN_IF_ERROR(set_bone(clip, asf, rad, frame, j, l, where));
  }
  if (frame < 0) return error_at(source, "no frames (a frame starts with its number on a line of its own)");
  DECOUPLE_RETURN_IF_ERROR(complete(source));
  return clip;
}

Result<Clip> read_amc(const std::string& path, const AsfSkeleton& skeleton, double frame_rate) {
  Result<std::string> text = read_file(path);
  if (!text) return text.status().error();
  return parse_amc(text.value(), skeleton, frame_rate, path);
}

Result<std::string> asf_beside(const std::string& amc_path) {
  namespace fs = std::filesystem;
  const fs::path amc(amc_path);
  const std::string stem = amc.stem().string();
  const fs::path folder = amc.parent_path().empty() ? fs::path(".") : amc.parent_path();
  const fs::path named = folder / (stem.substr(0, stem.find('_')) + ".asf");
  std::error_code ec;
  // The longest leading part of the name before a '_' that names an ASF: CMU's 02 of 02_01.amc,
  // HDM05's HDM_bd of HDM_bd_jog..._001_120.amc (in a folder that holds several actors' ASFs).
  for (std::size_t cut = stem.rfind('_'); cut != std::string::npos && cut > 0; cut = stem.rfind('_', cut - 1)) {
    const fs::path candidate = folder / (stem.substr(0, cut) + ".asf");
    if (fs::is_regular_file(candidate, ec)) return (amc.parent_path() / candidate.filename()).string();
  }
  std::vector<fs::path> found;
  for (const auto& e : fs::directory_iterator(folder, ec))
    if (e.path().extension() == ".asf" || e.path().extension() == ".ASF") found.push_back(e.path());
  if (found.size() == 1) return found[0].string();
  return error_at(amc_path,
                  "no ASF skeleton found: looked for " + named.string() +
                      (found.empty() ? " and any .asf beside it" : " (" + std::to_string(found.size()) + " other .asf files beside it)") +
                      "; give it with --asf FILE (in a config: data.SET.asf)");
}

bool is_amc_path(const std::string& path) { return lowercase_extension(path) == ".amc"; }

Result<Clip> read_clip(const std::string& path, const ClipReadOptions& options) {
  const std::string ext = lowercase_extension(path);
  if (ext == ".glb" || ext == ".gltf" || ext == ".fbx")
    return error_at(path,
                    "only the decouple command reads glTF and FBX; data sets and the Python module read BVH and AMC (decouple convert " +
                        std::filesystem::path(path).filename().string() + " -o clip.bvh)");
  if (!is_amc_path(path)) return read_bvh(path);
  Result<std::string> asf_path = options.asf.empty() ? asf_beside(path) : Result<std::string>(options.asf);
  if (!asf_path) return asf_path.status().error();
  Result<AsfSkeleton> asf = read_asf(asf_path.value());
  if (!asf) return asf.status().error();
  return read_amc(path, asf.value(), options.amc_frame_rate);
}

}  // namespace decouple
