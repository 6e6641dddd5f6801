#include "decoupling/evaluation.h"

#include <algorithm>

namespace decouple {

std::string joint_group(const std::string& joint) {
  if (joint.find("Leg") != std::string::npos || joint.find("Foot") != std::string::npos || joint.find("Toe") != std::string::npos ||
      joint.find("HipJoint") != std::string::npos)
    return "legs";
  if (joint == "LowerBack" || joint == "Spine" || joint == "Spine1") return "spine";
  if (joint == "Neck" || joint == "Neck1" || joint == "Head") return "neck and head";
  if (joint.rfind("Left", 0) == 0 || joint == "LThumb") return "left arm";
  if (joint.rfind("Right", 0) == 0 || joint == "RThumb") return "right arm";
  return "other";
}

void ExpressionErrors::add(const Clip& original, const ClipLayers& l, const Clip& truth) {
  const std::vector<int>& global = l.global_joints;
  for (int f = 0; f < original.num_frames; ++f)
    for (int j = 0; j < original.num_joints(); ++j) {
      if (std::find(global.begin(), global.end(), j) != global.end()) continue;
      const Quat raw = original.rotation(f, j) * l.network.rotation(f, j).conjugate();  // E with A = 1
      for (ExpressionErrorSum* s : {&groups_[joint_group(original.skeleton.joints[j].name)], &groups_["all joints"]}) {
        s->truth += quat_angle(truth.rotation(f, j));
        s->raw += angle_between(raw, truth.rotation(f, j));
        s->filtered += angle_between(l.expression.rotation(f, j), truth.rotation(f, j));
        ++s->joint_frames;
      }
    }
}

std::vector<std::pair<std::string, ExpressionErrorSum>> ExpressionErrors::rows() const {
  std::vector<std::pair<std::string, ExpressionErrorSum>> rows;
  for (const auto& [name, s] : groups_)
    if (name != "all joints") rows.emplace_back(name, s);
  const auto all = groups_.find("all joints");
  if (all != groups_.end()) rows.emplace_back(all->first, all->second);
  return rows;
}

}  // namespace decouple
