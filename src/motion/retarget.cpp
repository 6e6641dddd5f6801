#include "motion/retarget.h"

#include "core/text.h"
#include "motion/kinematics.h"
#include "motion/rest_pose.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>

namespace decouple {

template <>
const std::vector<const char*>& enum_names<RigRest>() {
  static const std::vector<const char*> names = {"auto", "zero-pose", "from-motion"};
  return names;
}

namespace {

using Vec = Eigen::Vector3d;

// The rotation taking the frame spanned by (from_primary, from_secondary) onto the one spanned by
// (to_primary, to_secondary): exact on the primaries, the secondaries fix the twist about them.
Quat triad(const Vec& from_primary, const Vec& from_secondary, const Vec& to_primary, const Vec& to_secondary) {
  auto frame = [](const Vec& p, const Vec& s) {
    Eigen::Matrix3d m;
    const Vec e1 = p.normalized();
    const Vec e2 = (s - s.dot(e1) * e1).normalized();
    m << e1, e2, e1.cross(e2);
    return m;
  };
  return Quat(frame(to_primary, to_secondary) * frame(from_primary, from_secondary).transpose()).normalized();
}

int side_of(const std::string& name) {
  const std::string role = joint_role(name);
  if (role.rfind("left ", 0) == 0) return 1;
  if (role.rfind("right ", 0) == 0) return -1;
  return 0;
}

// Per child of model joint j, the first mapped joint in that child's subtree (preorder): the
// joints j's bones point at.
std::vector<int> mapped_targets(const Skeleton& model, const std::vector<int>& rig_joint, int j) {
  std::vector<int> targets;
  for (int child : model.children(j)) {
    std::vector<int> stack{child};
    while (!stack.empty()) {
      const int k = stack.back();
      stack.pop_back();
      if (rig_joint[k] >= 0) {
        targets.push_back(k);
        break;
      }
      const std::vector<int> kids = model.children(k);
      stack.insert(stack.end(), kids.rbegin(), kids.rend());
    }
  }
  return targets;
}

// The direction of a joint's own bone when no mapped joint lies below it: towards its first child,
// else its End Site; zero when it has neither.
Vec own_bone(const Skeleton& s, int j) {
  const std::vector<int> kids = s.children(j);
  if (!kids.empty()) return s.joints[kids.front()].offset;
  return s.joints[j].end_site.value_or(Vec::Zero());
}

// One joint's bone directions in the zero poses of the model (u) and the rig (v), and the
// lateral line (left minus right) when the body branches there.
struct Bones {
  Vec u = Vec::Zero(), v = Vec::Zero();
  std::optional<std::pair<Vec, Vec>> lateral;  // model, rig
  bool own = false;                            // the joint's own bone: no mapped joint below it
  bool usable() const { return u.norm() > 1e-9 && v.norm() > 1e-9; }
};

// `rig_vec(r, a, b)`: the vector from rig joint b to rig joint a in rig joint r's frame (in the zero
// pose every frame is the world's, so there it is a difference of rest positions).
using RigVec = std::function<Vec(int, int, int)>;

Bones bones_of(const Skeleton& model, const std::vector<Vec>& pm, const RigVec& rig_vec, const std::vector<int>& rig_joint, int j) {
  Bones b;
  const int r = rig_joint[j];
  auto next_down = [&](int k) {
    const std::vector<int> below = mapped_targets(model, rig_joint, k);
    return below.empty() ? -1 : below.front();
  };
  std::vector<int> unsided;
  int left = -1, right = -1;
  for (int k : mapped_targets(model, rig_joint, j)) {
    // A target where j is (CMU's LowerBack sits on its Hips) gives no direction: look past it.
    while (k >= 0 && (pm[k] - pm[j]).norm() < 1e-6) k = next_down(k);
    if (k < 0) continue;
    const int side = side_of(model.joints[k].name);
    if (side == 0) unsided.push_back(k);
    if (side > 0 && left < 0) left = k;
    if (side < 0 && right < 0) right = k;
  }
  // Left and right targets in one place (CMU's shoulders both sit on the neck) give no line
  // across: look past both.
  while (left >= 0 && right >= 0 && (pm[left] - pm[right]).norm() < 1e-6) {
    left = next_down(left);
    right = next_down(right);
  }
  if (left >= 0 && right >= 0) b.lateral = std::make_pair(Vec(pm[left] - pm[right]), rig_vec(r, rig_joint[left], rig_joint[right]));
  if (!unsided.empty()) {
    b.u = pm[unsided.front()] - pm[j];
    b.v = rig_vec(r, rig_joint[unsided.front()], r);
  } else if (b.lateral) {
    b.u = b.lateral->first;
    b.v = b.lateral->second;
    b.lateral.reset();
  } else if (const std::vector<int> t = mapped_targets(model, rig_joint, j); !t.empty()) {
    b.u = pm[t.front()] - pm[j];
    b.v = rig_vec(r, rig_joint[t.front()], r);
  } else {
    return Bones{own_bone(model, j), Vec::Zero(), std::nullopt, true};  // v filled by the caller
  }
  return b;
}

// bones_of for every mapped model joint; a joint with no direction to aim at takes its own bone.
std::vector<Bones> all_bones(const Skeleton& model, const Skeleton& rig, const std::vector<Vec>& pm, const RigVec& rig_vec,
                             const std::vector<int>& rig_joint) {
  std::vector<Bones> bones(model.size());
  for (int j = 0; j < model.size(); ++j) {
    if (rig_joint[j] < 0) continue;
    bones[j] = bones_of(model, pm, rig_vec, rig_joint, j);
    if (bones[j].v.norm() <= 1e-9 && bones[j].u.norm() > 1e-9) bones[j].v = own_bone(rig, rig_joint[j]);
  }
  return bones;
}

// The rotation among the 24 that take each axis onto an axis (either sign) closest to `q`.
Quat nearest_axis_turn(const Quat& q) {
  const Eigen::Matrix3d r = q.toRotationMatrix();
  Eigen::Matrix3d best = Eigen::Matrix3d::Identity();
  double best_score = -1e9;
  // Each column of a rotation is a unit vector: round it to its largest component's signed axis.
  for (int x = 0; x < 6; ++x)
    for (int y = 0; y < 6; ++y) {
      if (x / 2 == y / 2) continue;
      Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
      m(x / 2, 0) = x % 2 ? -1.0 : 1.0;
      m(y / 2, 1) = y % 2 ? -1.0 : 1.0;
      m.col(2) = m.col(0).cross(m.col(1));
      const double score = (m.array() * r.array()).sum();  // trace(m^T r): larger is closer
      if (score > best_score) {
        best_score = score;
        best = m;
      }
    }
  return Quat(best).normalized();
}

// The twist angle of `q` about the unit `axis` (swing-twist decomposition), with its weight: how
// well defined it is (0 when q swings the axis by 180 degrees).
std::pair<double, double> twist_about(const Quat& q, const Vec& axis) {
  const double along = q.vec().dot(axis);
  return {2.0 * std::atan2(along, q.w()), std::hypot(along, q.w())};
}

// From a standing zero pose, differences of up to kKeep are kept: CMU's subjects' zero poses
// differ from each other's by up to 23.6 degrees (the head's bone, 05 against 09; the arms' by
// 11) and the model was trained on each as it is, so only larger differences, another convention
// (an A-pose's 45 degrees), are turned away, fully from kTurn on and smoothly in between.
constexpr double kKeep = 25.0 * kRadiansPerDegree, kTurn = 40.0 * kRadiansPerDegree;

// The rig's motion at most kSampledFrames frames, evenly spread, as global poses: enough for the
// means of the mapping (up axis, twists), and bounded for a long clip (a whole clip's poses would
// be gigabytes).
GlobalPoses sampled_poses(const Clip& clip) {
  constexpr int kSampledFrames = 2000;
  const int step = std::max(1, clip.num_frames / kSampledFrames);
  GlobalPoses g;
  g.num_joints = clip.num_joints();
  for (int f = 0; f < clip.num_frames; f += step) ++g.num_frames;
  g.positions.resize(static_cast<std::size_t>(g.num_frames) * g.num_joints);
  g.rotations.resize(g.positions.size());
  for (int i = 0; i < g.num_frames; ++i)
    forward_kinematics_frame(clip, i * step, &g.positions[static_cast<std::size_t>(i) * g.num_joints],
                             &g.rotations[static_cast<std::size_t>(i) * g.num_joints]);
  return g;
}

// The rig's world up axis (unit, +-X, +-Y or +-Z): the options', else the mean direction from the
// hips to the highest mapped joint of the trunk over `g`, rounded to the nearest axis.
Result<Vec> rig_up(const Skeleton& model, const std::vector<int>& rig_joint, const GlobalPoses& g, const RigOptions& options,
                   const std::string& source) {
  int top = -1;
  for (int j = 0; j < model.size(); ++j) {
    const std::string role = joint_role(model.joints[j].name);
    if (rig_joint[j] >= 0 && (role == "head" || role == "neck" || role == "spine")) top = j;  // the last one in order is the highest
  }
  Vec mean = Vec::Zero();
  const int top_rig = top >= 0 ? rig_joint[top] : -1, hips = rig_joint[0];
  for (int f = 0; f < g.num_frames && top_rig >= 0; ++f) {
    const Vec d = g.position(f, top_rig) - g.position(f, hips);
    if (d.norm() > 1e-9) mean += d.normalized();
  }
  if (!options.up.isZero()) {
    // A given up axis the body contradicts (its head mostly below or beside its hips) is a
    // mistake that would lay every pose on its side.
    if (mean.norm() > 1e-6 && mean.normalized().dot(options.up) < 0.5) {
      Eigen::Index along = 0;
      mean.cwiseAbs().maxCoeff(&along);
      return error_at(source, std::string("the joint map's up axis contradicts the motion: the hips-to-head direction is mostly ") +
                                  (mean[along] > 0 ? "+" : "-") + "xyz"[along] + "; leave up: auto or give that axis");
    }
    return Vec(options.up);
  }
  if (mean.norm() < 1e-6)
    return error_at(source, "cannot tell which way is up in this clip; give the rig's up axis in a joint map (up: y)");
  Eigen::Index axis = 0;
  mean.cwiseAbs().maxCoeff(&axis);
  Vec up = Vec::Zero();
  up[axis] = mean[axis] > 0 ? 1.0 : -1.0;
  return up;
}

// Model units per rig unit: the options', else the ratio of common length units that brings the
// rig actor (`mapped`, the model's hierarchy in rig units) closest to the model's height.
Result<double> rig_units(const Skeleton& mapped, const Skeleton& model, Axis model_up, const RigOptions& options,
                         const std::string& source) {
  if (options.units > 0) return options.units;
  const double hr = rest_pose_facts(mapped, model_up).height, hm = rest_pose_facts(model, model_up).height;
  if (!(hr > 0) || !(hm > 0)) return error_at(source, "cannot measure the rig actor's height; give its units in a joint map (units: 100)");
  double best = std::numeric_limits<double>::infinity(), units = 1.0;
  for (double rig_unit : kLengthUnitsMm)
    for (double model_unit : kLengthUnitsMm) {
      const double c = rig_unit / model_unit, miss = std::abs(std::log(c * hr / hm));
      if (miss < best - 1e-12) {
        best = miss;
        units = c;
      }
    }
  return units;
}

// The end of rig joint r's chain in its rest pose, from r: its End Site, else the tip of its
// first child the model lacks (a "HeadTop_End" leaf: its OFFSET and End Site), else none.
std::optional<Vec> rig_chain_end(const Skeleton& rig, const std::vector<int>& model_of, int r) {
  if (rig.joints[r].end_site) return rig.joints[r].end_site;
  for (int c : rig.children(r))
    if (model_of[c] < 0) return Vec(rig.joints[c].offset + rig.joints[c].end_site.value_or(Vec::Zero()));
  return std::nullopt;
}

// Whether the rig is the model's skeleton up to names, prefixes, joint order, units and extra leaf
// joints: every model joint played, the root by the rig's root (with position channels), each
// other joint's parent by its rig joint's parent (so rig joints the model lacks can only hang
// below, as leaves), and every bone pointing within kKeep of the model's in the zero poses (what
// the aligned mapping keeps as the actor's own: another CMU subject's clip under other names is
// the model's skeleton; an A-pose rig's arms, 45 degrees off, are mapped, not taken as they are).
bool is_model_skeleton(const Skeleton& model, const std::vector<int>& rig_joint, const std::vector<int>& model_of, const Skeleton& rig) {
  for (int j = 0; j < model.size(); ++j) {
    const int r = rig_joint[j], parent = model.joints[j].parent;
    if (r < 0 || rig.joints[r].parent != (parent < 0 ? -1 : rig_joint[parent])) return false;
  }
  if (!rig.joints[rig_joint[0]].has_position_channels()) return false;
  auto agree = [](const Vec& u, const Vec& v) {
    return u.norm() < 1e-9 || v.norm() < 1e-9 || std::acos(std::clamp(u.normalized().dot(v.normalized()), -1.0, 1.0)) < kKeep;
  };
  for (int j = 0; j < model.size(); ++j) {
    const Joint& joint = model.joints[j];
    if (j > 0 && !agree(joint.offset, rig.joints[rig_joint[j]].offset)) return false;
    const std::optional<Vec> end = rig_chain_end(rig, model_of, rig_joint[j]);
    if (joint.end_site && end && !agree(*joint.end_site, *end)) return false;
  }
  return true;
}

}  // namespace

Status RigMapping::init(const Skeleton& model, const JointMap& map, const Skeleton& rig, const std::string& source) {
  rig_ = rig;
  rig_joint_ = map.rig_joint;
  model_of_.assign(rig_.size(), -1);
  for (int j = 0; j < model.size(); ++j)
    if (map.rig_joint[j] >= 0) model_of_[map.rig_joint[j]] = j;
  if (rig_joint_[0] < 0 || joint_role(model.joints[0].name) != "hips")
    return error_at(source,
                    "the model's root " + quoted(model.joints[0].name) + " must be its hips and played by a rig joint to map a rig");
  rig_hips_ = rig_joint_[0];
  rig_slots_ = rig_.translation_slots();
  // The joint whose translation carries the hips: the hips themselves, or the nearest ancestor
  // with position channels (the root).
  anchor_ = rig_hips_;
  while (anchor_ >= 0 && rig_slots_[anchor_] < 0) anchor_ = rig_.joints[anchor_].parent;
  twist_axis_.assign(model.size(), Vec::Zero());
  open_.assign(model.size(), Open::kNothing);
  align_.assign(model.size(), Quat::Identity());
  return Status::success();
}

Result<RigMapping> RigMapping::restore(const Skeleton& model, const JointMap& map, const Skeleton& rig, const FrozenMapping& frozen,
                                       const std::string& source) {
  const std::size_t n = static_cast<std::size_t>(model.size());
  if (frozen.align.size() != n || frozen.offset.size() != n || frozen.end_site.size() != n)
    return error_at(source, "the saved mapping has " + std::to_string(frozen.align.size()) + " joints, the model " + std::to_string(n));
  if (!(frozen.units > 0) || !std::isfinite(frozen.units)) return error_at(source, "the saved mapping's units must be a positive number");
  // The saved vectors are by joint name; in another order (a hand-edited file) they would turn
  // the wrong joints.
  for (std::size_t j = 0; j < n; ++j)
    if (frozen.joints.size() != n || frozen.joints[j] != model.joints[j].name)
      return error_at(source, "the saved mapping lists " + (j < frozen.joints.size() ? quoted(frozen.joints[j]) : std::string("nothing")) +
                                  " where the model has " + quoted(model.joints[j].name) + " (it was made for another model?)");
  RigMapping m;
  DECOUPLE_RETURN_IF_ERROR(m.init(model, map, rig, source));
  m.world_ = frozen.world.normalized();
  m.units_ = frozen.units;
  m.from_motion_ = frozen.from_motion;
  m.direct_ = frozen.direct;
  m.mapped_ = model;
  for (std::size_t j = 0; j < n; ++j) {
    m.align_[j] = frozen.align[j].normalized();
    m.mapped_.joints[j].offset = frozen.offset[j];
    m.mapped_.joints[j].end_site = frozen.end_site[j];
  }
  return m;
}

FrozenMapping RigMapping::frozen() const {
  FrozenMapping f;
  f.world = world_;
  f.units = units_;
  f.from_motion = from_motion_;
  f.direct = direct_;
  f.align = align_;
  for (const Joint& j : mapped_.joints) {
    f.joints.push_back(j.name);
    f.offset.push_back(j.offset);
    f.end_site.push_back(j.end_site);
  }
  return f;
}

Result<RigMapping> RigMapping::make(const Skeleton& model, Axis model_up, const JointMap& map, const Clip& rig_clip,
                                    const RigOptions& options, const std::string& source) {
  RigMapping m;
  DECOUPLE_RETURN_IF_ERROR(m.init(model, map, rig_clip.skeleton, source));
  {
    const std::vector<Vec> pr = rest_positions(m.rig_);
    double extent = 0;
    for (const Vec& p : pr) extent = std::max(extent, (p - pr[m.rig_hips_]).norm());
    if (!(extent > 0)) return error_at(source, "the rig's rest pose has no height (its bones have length 0)");
  }
  const GlobalPoses g = sampled_poses(rig_clip);
  Result<Vec> up = rig_up(model, m.rig_joint_, g, options, source);
  if (!up) return up.status().error();
  Vec model_up_vec = Vec::Zero();
  model_up_vec[static_cast<int>(model_up)] = 1.0;
  m.world_ = Quat::FromTwoVectors(up.value(), model_up_vec).normalized();
  m.direct_ = is_model_skeleton(model, m.rig_joint_, m.model_of_, m.rig_);
  DECOUPLE_RETURN_IF_ERROR(m.direct_ ? m.make_direct(model) : m.make_aligned(model, g, options, source));
  Result<double> units = rig_units(m.mapped_, model, model_up, options, source);
  if (!units) return units.status().error();
  m.units_ = units.value();
  for (Joint& joint : m.mapped_.joints) {
    joint.offset *= m.units_;
    if (joint.end_site) *joint.end_site *= m.units_;
  }
  return m;
}

Status RigMapping::make_direct(const Skeleton& model) {
  // The model's skeleton as the rig has it: each joint's local frame is its rig joint's (A_j is the
  // identity), so the mapped clip holds the rig's own local rotations and bones, as the clip would
  // be on the model's skeleton itself.
  mapped_ = model;
  for (int j = 0; j < model.size(); ++j) {
    const int r = rig_joint_[j];
    mapped_.joints[j].offset = rig_.joints[r].offset;
    mapped_.joints[j].end_site = rig_chain_end(rig_, model_of_, r);
  }
  return Status::success();
}

Status RigMapping::make_aligned(const Skeleton& model, const GlobalPoses& g, const RigOptions& options, const std::string& source) {
  const std::vector<Vec> pm = rest_positions(model), pr = rest_positions(rig_);
  auto mapped_parent = [&](int j) { return mapped_ancestor(model, j); };

  // Bone directions per mapped joint, from the zero pose.
  const RigVec zero_pose = [&](int, int a, int b) { return Vec(pr[a] - pr[b]); };
  std::vector<Bones> bones = all_bones(model, rig_, pm, zero_pose, rig_joint_);
  const Bones& hips = bones[0];
  if (!hips.usable() || !hips.lateral)
    return error_at(source, "cannot map this rig: its hips " + quoted(rig_.joints[rig_hips_].name) +
                                " need a spine joint and both upper legs below them");

  // The body's axes in both zero poses: up (hips to spine) and left (between the thighs).
  auto body_axes = [](const Vec& up, const Vec& left) {
    const Vec u = up.normalized();
    return std::array<Vec, 2>{u, (left - left.dot(u) * u).normalized()};
  };
  const std::array<Vec, 2> body_m = body_axes(hips.u, hips.lateral->first), body_r = body_axes(hips.v, hips.lateral->second);
  // The rig's body frame onto the model's. Rest poses are built along the axes, so within kKeep
  // (below) of a turn between axes (none, a Z-up rig's quarter turn, a rig facing another way) the
  // difference is the actor's own and the axis turn is the whole alignment: identity for a CMU
  // clip of another subject.
  Quat body = triad(body_r[0], body_r[1], body_m[0], body_m[1]);
  if (const Quat snapped = nearest_axis_turn(body); angle_between(snapped, body) < kKeep) body = snapped;

  // Does the rig's zero pose stand like a body? Feet below the hips, and every joint where the
  // body branches facing the way the hips face.
  bool standing = true;
  for (const char* foot : {"left foot", "right foot"})
    for (int j = 0; j < model.size(); ++j)
      if (rig_joint_[j] >= 0 && joint_role(model.joints[j].name) == foot)
        standing = standing && (pr[rig_joint_[j]] - pr[rig_hips_]).normalized().dot(body_r[0]) < -0.75;
  for (int j = 1; j < model.size(); ++j)
    if (bones[j].lateral) standing = standing && bones[j].lateral->second.normalized().dot(body_r[1]) > 0.85;
  from_motion_ = options.rest == RigRest::kFromMotion || (options.rest == RigRest::kAuto && !standing);
  if (from_motion_) {
    // A zero pose that does not stand says nothing of how the rig's joint frames sit against
    // each other (Bandai's are twisted): each bone and line across the body is read in its joint's
    // own frame, averaged over the motion (a CMU walk on a rig of turned frames: 34 degrees of
    // mean E* from the zero pose's world directions).
    const RigVec moving = [&](int r, int a, int b) {
      Vec sum = Vec::Zero();
      for (int f = 0; f < g.num_frames; ++f) sum += g.rotation(f, r).conjugate() * (g.position(f, a) - g.position(f, b));
      return Vec(sum / std::max(1, g.num_frames));
    };
    bones = all_bones(model, rig_, pm, moving, rig_joint_);
  }
  for (int j = 1; j < model.size() && from_motion_; ++j) {
    if (rig_joint_[j] < 0 || bones[j].lateral) continue;
    open_[j] = bones[j].usable() ? Open::kTwist : Open::kAll;
    if (bones[j].usable()) twist_axis_[j] = bones[j].u.normalized();
  }

  // A_j from the zero poses: the rig's bone turned onto the model's, by the children's frame where
  // the body branches and by the shortest swing elsewhere (differences below kKeep kept).
  for (int j = 0; j < model.size(); ++j) {
    if (rig_joint_[j] < 0) continue;
    const Bones& b = bones[j];
    const int a = mapped_parent(j);
    if (!b.usable()) {
      align_[j] = a >= 0 ? align_[a] : body;  // nothing to aim: keep the parent's relation
      continue;
    }
    // A bone at the end of a chain (a thumb, a hand with no mapped fingers) swings from its
    // parent's relation: one bone fixes no twist, and the parent's holds the rest pose's turn (an
    // A-pose arm's 45 degrees) that the shortest swing from the body would miss.
    const Quat base = b.own && a >= 0 && !from_motion_ ? align_[a] : body;
    const Quat full =
        b.lateral ? triad(b.v, b.lateral->second, b.u, b.lateral->first) : (Quat::FromTwoVectors(base * b.v, b.u) * base).normalized();
    if (from_motion_) {
      align_[j] = full;
      continue;
    }
    const double x = std::clamp((angle_between(full, base) - kKeep) / (kTurn - kKeep), 0.0, 1.0);
    align_[j] = quat_slerp(base, full, x * x * (3 - 2 * x));
  }

  // Twists from the motion: each joint with one bone gets no mean twist against its mapped parent
  // (parents first, so each correction sees its parent's final frame).
  if (from_motion_) {
    std::vector<Quat> relative;
    for (int j = 1; j < model.size(); ++j) {
      const int r = rig_joint_[j];
      if (r < 0 || bones[j].lateral || !bones[j].usable()) continue;
      const int a = mapped_parent(j);
      relative.clear();
      for (int f = 0; f < g.num_frames; ++f)
        relative.push_back(align_[a] * g.rotation(f, rig_joint_[a]).conjugate() * g.rotation(f, r) * align_[j].conjugate());
      const Vec axis = bones[j].u.normalized();
      turn(j, Quat(Eigen::AngleAxisd(mean_twist(relative.data(), static_cast<int>(relative.size()), 1, axis), axis)));
    }
  }

  scale_bones(model, pm, pr);
  return Status::success();
}

void RigMapping::scale_bones(const Skeleton& model, const std::vector<Vec>& pm, const std::vector<Vec>& pr) {
  auto mapped_parent = [&](int j) { return mapped_ancestor(model, j); };
  // The mapped skeleton: the rig's bones in its rest pose turned by A (the canonical pose), so
  // every mapped joint sits where the rig's does and the features see the rig actor's body. Model
  // joints between two mapped ones (CMU's LHipJoint, Spine, Neck1) keep the model's bones scaled
  // to the rig's stretch, the last one of the stretch reaching the rig's joint; joints below the
  // last mapped one of a chain (fingers) scale with their parent.
  mapped_ = model;
  std::vector<double> scale(model.size(), -1.0);
  for (int j = 1; j < model.size(); ++j) {
    if (rig_joint_[j] < 0) continue;
    const int a = mapped_parent(j);
    const Vec bone = align_[a] * (pr[rig_joint_[j]] - pr[rig_joint_[a]]);
    std::vector<int> path;  // j and the model-only joints above it, up to a
    for (int p = j; p != a; p = model.joints[p].parent) path.push_back(p);
    const double lm = (pm[j] - pm[a]).norm(), k = lm > 1e-9 ? bone.norm() / lm : 1.0;
    Vec reached = Vec::Zero();
    for (std::size_t i = path.size(); i-- > 1;) {
      mapped_.joints[path[i]].offset = k * model.joints[path[i]].offset;
      reached += mapped_.joints[path[i]].offset;
      scale[path[i]] = k;
    }
    mapped_.joints[j].offset = bone - reached;
    scale[j] = k;
  }
  for (int j = 0; j < model.size(); ++j) {
    Joint& joint = mapped_.joints[j];
    if (scale[j] < 0) {  // the root, or below the last mapped joint of a chain
      scale[j] = j == 0 ? 1.0 : scale[joint.parent];
      joint.offset = scale[j] * model.joints[j].offset;
    }
    if (joint.end_site) *joint.end_site *= scale[j];
  }
}

int RigMapping::mapped_ancestor(const Skeleton& model, int j) const {
  int a = model.joints[j].parent;
  while (a >= 0 && rig_joint_[a] < 0) a = model.joints[a].parent;
  return a;
}

double mean_twist(const Quat* rotations, int count, int stride, const Vec& axis) {
  double s = 0.0, c = 0.0;
  for (int i = 0; i < count; ++i) {
    const auto [angle, weight] = twist_about(rotations[static_cast<std::size_t>(i) * stride].normalized(), axis);
    s += weight * std::sin(angle);
    c += weight * std::cos(angle);
  }
  return std::hypot(s, c) > 1e-9 ? std::atan2(s, c) : 0.0;
}

Quat mean_rotation(const Quat* rotations, int count) {
  RunningRotationMean mean;
  for (int i = 0; i < count; ++i) mean.push(rotations[i]);
  return mean.value();
}

void RigMapping::turn(int j, const Quat& r) { align_[j] = (r * align_[j]).normalized(); }

RigMapping::Workspace RigMapping::make_workspace() const {
  Workspace w;
  w.rig_global.resize(rig_.size());
  w.rig_position.resize(rig_.size());
  w.model_global.resize(mapped_.size());
  return w;
}

void RigMapping::to_model_frame(const Quat* rotations, const Eigen::Vector3d* translations, Quat* model_rotations,
                                Eigen::Vector3d* model_translations, Workspace& w) const noexcept {
  forward_kinematics_local(rig_, rig_slots_, rotations, translations, w.rig_position.data(), w.rig_global.data());
  for (int j = 0; j < mapped_.size(); ++j) {
    const int parent = mapped_.joints[j].parent, r = rig_joint_[j];
    // Model joints the rig lacks stay at rest: their parent's frame.
    w.model_global[j] = r >= 0 ? (world_ * w.rig_global[r] * align_[j].conjugate()).normalized() : w.model_global[parent];
    model_rotations[j] = parent < 0 ? w.model_global[j] : (w.model_global[parent].conjugate() * w.model_global[j]).normalized();
  }
  // The mapped skeleton translates its root (the hips) alone; the rest are its OFFSETs.
  model_translations[0] = units_ * (world_ * w.rig_position[rig_hips_]);
}

void RigMapping::to_rig_frame(const Quat* model_rotations, const Eigen::Vector3d* model_translations, const Quat* rotations,
                              const Eigen::Vector3d* translations, Quat* rig_rotations, Eigen::Vector3d* rig_translations,
                              Workspace& w) const noexcept {
  for (int j = 0; j < mapped_.size(); ++j) {
    const int parent = mapped_.joints[j].parent;
    w.model_global[j] = parent < 0 ? model_rotations[j] : w.model_global[parent] * model_rotations[j];
  }
  for (int r = 0; r < rig_.size(); ++r) {
    const int parent = rig_.joints[r].parent, j = model_of_[r];
    if (j >= 0) {
      w.rig_global[r] = (world_.conjugate() * w.model_global[j] * align_[j]).normalized();
      rig_rotations[r] = parent < 0 ? w.rig_global[r] : (w.rig_global[parent].conjugate() * w.rig_global[r]).normalized();
    } else {
      rig_rotations[r] = rotations[r];
      w.rig_global[r] = parent < 0 ? rotations[r] : w.rig_global[parent] * rotations[r];
    }
  }
  const int translated = rig_.translated_joint_count();
  for (int t = 0; t < translated; ++t) rig_translations[t] = translations[t];
  if (anchor_ < 0) return;  // nothing carries a translation: the hips stay where the rig has them
  // The hips go where the model's root is: the anchor's translation moves them rigidly.
  forward_kinematics_local(rig_, rig_slots_, rig_rotations, rig_translations, w.rig_position.data(), w.rig_global.data());
  const Eigen::Vector3d target = world_.conjugate() * (model_translations[0] / units_);
  const int parent = rig_.joints[anchor_].parent;
  const Quat frame = parent < 0 ? Quat::Identity() : w.rig_global[parent];
  rig_translations[rig_slots_[anchor_]] += frame.conjugate() * (target - w.rig_position[rig_hips_]);
}

Clip RigMapping::to_model(const Clip& clip) const {
  assert(clip.skeleton.same_hierarchy(rig_));
  Clip out = Clip::make(mapped_, clip.num_frames, clip.frame_time);
  Workspace w = make_workspace();
  std::vector<Eigen::Vector3d> translations(std::max(1, mapped_.translated_joint_count()));
  const int n = mapped_.size();
  for (int f = 0; f < clip.num_frames; ++f) {
    const std::size_t i = static_cast<std::size_t>(f);
    to_model_frame(&clip.rotations[i * clip.num_joints()], clip.translations.data() + i * clip.num_translated, &out.rotations[i * n],
                   translations.data(), w);
    out.set_local_translation(f, 0, translations[0]);
  }
  return out;
}

Clip RigMapping::to_rig(const Clip& layer, const Clip& rig_clip, RigOnly rig_only) const {
  assert(layer.num_frames == rig_clip.num_frames && layer.skeleton.same_hierarchy(mapped_));
  Clip out = rig_clip;
  out.frame_time = layer.frame_time;
  Workspace w = make_workspace();
  const int n = rig_.size();
  // to_rig_frame reads the input's rotations only for the joints the model lacks.
  const std::vector<Quat> identity(static_cast<std::size_t>(n), Quat::Identity());
  for (int f = 0; f < layer.num_frames; ++f) {
    const std::size_t i = static_cast<std::size_t>(f);
    const Quat* input = rig_only == RigOnly::kIdentity ? identity.data() : &rig_clip.rotations[i * n];
    to_rig_frame(&layer.rotations[i * layer.num_joints()], layer.translations.data() + i * layer.num_translated, input,
                 rig_clip.translations.data() + i * rig_clip.num_translated, &out.rotations[i * n],
                 out.translations.data() + i * out.num_translated, w);
  }
  return out;
}

}  // namespace decouple
