// Skeleton mapping (motion/retarget.h, runtime ModelClip): round trips on every Bandai clip, bones
// that point where the rig's do, a Mixamo-style rig derived from a CMU clip (prefixed names, an
// A-pose rest pose, metres) mapped back onto the CMU clip, and split through the shipped model to
// the same layers as the CMU clip itself.

#include "motion/retarget.h"
#include "core/quaternion.h"
#include "decoupling/body_parts.h"
#include "motion/bvh.h"
#include "motion/kinematics.h"
#include "motion/rest_pose.h"
#include "runtime/actor.h"
#include "runtime/clip_split.h"
#include "runtime/decoupler.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace decouple {
namespace {

std::string data_file(const std::string& relative) { return testing::data_dir().empty() ? "" : testing::data_dir() + "/" + relative; }

// The model's skeleton for these tests: a CMU clip's, with its rest pose (as a model file has it).
Skeleton cmu_model() {
  Result<Clip> c = read_bvh(data_file("neutral/02_01.bvh"));
  EXPECT_TRUE(c.ok()) << c.message();
  return c.ok() ? c.value().skeleton : Skeleton{};
}

// The shipped model, loaded once for the file (it verifies itself on load).
const Decoupler& shipped_model() {
  static const Decoupler model = [] {
    Result<Decoupler> d = Decoupler::load(std::string(DECOUPLE_SOURCE_DIR) + "/models/cmu-neutral-300.dcm");
    if (!d) ADD_FAILURE() << d.message();
    return std::move(d).value();
  }();
  return model;
}

#define REQUIRE_DATA(path)                                                               \
  if (testing::data_dir().empty() || !std::filesystem::exists(path)) {                   \
    if (testing::data_is_optional()) GTEST_SKIP() << "no real clips (" << (path) << ")"; \
    FAIL() << "DECOUPLE_REQUIRE_DATA is set but " << (path) << " is missing";            \
  }

std::vector<std::string> bandai_clips() {
  std::vector<std::string> out = testing::real_clips("bandai/neutral");
  for (const std::string& c : testing::real_clips("bandai/expressive")) out.push_back(c);
  return out;
}

RigMapping mapping_for(const Skeleton& model, const Clip& clip, const std::string& source, const RigOptions& options = {}) {
  Result<JointMap> map = map_joints(model, clip.skeleton, source);
  EXPECT_TRUE(map.ok()) << map.message();
  Result<RigMapping> m = RigMapping::make(model, Axis::Y, map.value(), clip, options, source);
  EXPECT_TRUE(m.ok()) << m.message();
  return std::move(m).value();
}

TEST(Retarget, EveryBandaiClipGoesToTheModelAndBackUnchanged) {
  const std::vector<std::string> clips = bandai_clips();
  REQUIRE_DATA(clips.empty() ? std::string("bandai/") : clips.front());
  EXPECT_EQ(clips.size(), 31u);
  const Skeleton model = cmu_model();
  for (const std::string& path : clips) {
    Result<Clip> c = read_bvh(path);
    ASSERT_TRUE(c.ok()) << c.message();
    const RigMapping m = mapping_for(model, c.value(), path);
    EXPECT_TRUE(m.twist_from_motion()) << path;  // Bandai's zero pose lies folded along X
    EXPECT_DOUBLE_EQ(m.units(), 1.0) << path;    // both in centimetres
    const Clip back = m.to_rig(m.to_model(c.value()), c.value());
    double worst = 0, worst_position = 0;
    for (int f = 0; f < c.value().num_frames; ++f) {
      for (int j = 0; j < c.value().num_joints(); ++j)
        worst = std::max(worst, angle_between(back.rotation(f, j), c.value().rotation(f, j)));
      for (int j = 0; j < c.value().num_joints(); ++j)
        worst_position = std::max(worst_position, (back.local_translation(f, j) - c.value().local_translation(f, j)).norm());
    }
    EXPECT_LT(worst * kDegreesPerRadian, 1e-4) << path;
    EXPECT_LT(worst_position, 1e-6) << path;  // cm
  }
}

// The bone each mapped joint aims along (towards the next mapped joint) points in the model's world
// where the rig's points in the rig's world: the mapped pose is the rig's pose.
TEST(Retarget, MappedBonesPointWhereTheRigsDo) {
  const std::string path = data_file("bandai/expressive/dataset-1_bye_normal_001.bvh");
  REQUIRE_DATA(path);
  Result<Clip> c = read_bvh(path);
  ASSERT_TRUE(c.ok()) << c.message();
  const Skeleton model = cmu_model();
  const RigMapping m = mapping_for(model, c.value(), path);
  const Clip mapped = m.to_model(c.value());
  const GlobalPoses gm = forward_kinematics(mapped), gr = forward_kinematics(c.value());
  // Chains of one joint each, model joint -> the next mapped joint down (Bandai's rig has nothing
  // between them): thighs, shins, upper arms, forearms.
  const std::vector<std::pair<std::string, std::string>> bones = {{"LeftUpLeg", "LeftLeg"},     {"LeftLeg", "LeftFoot"},
                                                                  {"RightUpLeg", "RightLeg"},   {"RightLeg", "RightFoot"},
                                                                  {"LeftArm", "LeftForeArm"},   {"LeftForeArm", "LeftHand"},
                                                                  {"RightArm", "RightForeArm"}, {"RightForeArm", "RightHand"},
                                                                  {"LeftShoulder", "LeftArm"},  {"Neck", "Head"}};
  double worst = 0;
  for (const auto& [from, to] : bones) {
    const int a = mapped.skeleton.find(from), b = mapped.skeleton.find(to);
    ASSERT_GE(a, 0);
    ASSERT_GE(b, 0);
    for (int f = 0; f < c.value().num_frames; ++f) {
      const Eigen::Vector3d dm = (gm.position(f, b) - gm.position(f, a)).normalized();
      const Eigen::Vector3d dr = (gr.position(f, m.rig_joint(b)) - gr.position(f, m.rig_joint(a))).normalized();
      worst = std::max(worst, std::acos(std::clamp(dm.dot(dr), -1.0, 1.0)));  // both worlds are Y up
    }
  }
  EXPECT_LT(worst * kDegreesPerRadian, 1e-3);  // rounding of long chains of products only
  // The hips travel as the rig's do.
  double worst_hips = 0;
  for (int f = 0; f < c.value().num_frames; ++f)
    worst_hips = std::max(worst_hips, (gm.position(f, 0) - gr.position(f, c.value().skeleton.find("Hips"))).norm());
  EXPECT_LT(worst_hips, 1e-9);
}

// A Mixamo-style export of a CMU clip: joints renamed with the "mixamorig:" prefix, the arms' rest
// pose lowered 45 degrees into an A-pose about the body's forward axis, lengths in metres. The same
// motion: every joint's global pose is the CMU clip's (the rotations re-expressed against the new
// rest pose).
Clip derive_mixamo_rig(const Clip& cmu) {
  const Skeleton& s = cmu.skeleton;
  // The body's forward axis as the mapping reads it from a standing zero pose: left (between the
  // thighs) across up (hips to the spine), both from the rest pose.
  const std::vector<Eigen::Vector3d> rest = rest_positions(s);
  const Eigen::Vector3d up = (rest[s.find("Spine")] - rest[s.find("Hips")]).normalized();
  Eigen::Vector3d left = rest[s.find("LeftUpLeg")] - rest[s.find("RightUpLeg")];
  left = (left - left.dot(up) * up).normalized();
  const Eigen::Vector3d forward = left.cross(up);
  std::vector<Quat> lower(s.size(), Quat::Identity());  // P_j: the rest pose change of joint j's frame
  for (int j = 0; j < s.size(); ++j) {
    const int p = s.joints[j].parent;
    if (s.joints[j].name == "LeftArm")
      lower[j] = Quat(Eigen::AngleAxisd(-kPi / 4, forward));
    else if (s.joints[j].name == "RightArm")
      lower[j] = Quat(Eigen::AngleAxisd(kPi / 4, forward));
    else if (p >= 0)
      lower[j] = lower[p];
  }
  Clip out = cmu;
  for (int j = 0; j < s.size(); ++j) {
    Joint& joint = out.skeleton.joints[j];
    const int p = joint.parent;
    joint.name = "mixamorig:" + joint.name;
    joint.offset = 0.01 * ((p < 0 ? Quat::Identity() : lower[p]) * s.joints[j].offset);
    if (joint.end_site) joint.end_site = 0.01 * (lower[j] * *s.joints[j].end_site);
  }
  for (int f = 0; f < cmu.num_frames; ++f) {
    for (int j = 0; j < s.size(); ++j) {
      const int p = s.joints[j].parent;
      // G'_j = G_j P_j^-1, so q'_j = P_parent q_j P_j^-1.
      out.rotation(f, j) = ((p < 0 ? Quat::Identity() : lower[p]) * cmu.rotation(f, j) * lower[j].conjugate()).normalized();
    }
    for (int t = 0; t < cmu.num_translated; ++t) out.translations[static_cast<std::size_t>(f) * cmu.num_translated + t] *= 0.01;
  }
  return out;
}

TEST(Retarget, AMixamoStyleRigInMetresWithAnAPoseMapsOntoTheCmuClip) {
  const std::string path = data_file("expressive/05_02.bvh");
  REQUIRE_DATA(path);
  Result<Clip> c = read_bvh(path);
  ASSERT_TRUE(c.ok()) << c.message();
  const Clip rig = derive_mixamo_rig(c.value());
  // The derived clip is the same motion: joint positions (in metres) are the CMU clip's / 100.
  const GlobalPoses ga = forward_kinematics(c.value()), gb = forward_kinematics(rig);
  double worst_position = 0;
  for (std::size_t i = 0; i < ga.positions.size(); ++i)
    worst_position = std::max(worst_position, (100 * gb.positions[i] - ga.positions[i]).norm());
  ASSERT_LT(worst_position, 1e-9);

  const RigMapping m = mapping_for(c.value().skeleton, rig, "derived.bvh");
  EXPECT_FALSE(m.twist_from_motion());  // an A-pose stands
  EXPECT_DOUBLE_EQ(m.units(), 100.0);
  const Clip mapped = m.to_model(rig);
  double worst = 0;
  for (int f = 0; f < c.value().num_frames; ++f)
    for (int j = 0; j < c.value().num_joints(); ++j)
      if (m.rig_joint(j) >= 0) worst = std::max(worst, angle_between(mapped.rotation(f, j), c.value().rotation(f, j)));
  EXPECT_LT(worst * kDegreesPerRadian, 0.01);  // the A-pose's swing is about the body's forward axis, to rounding
  for (int j = 0; j < c.value().num_joints(); ++j)
    EXPECT_LT((mapped.skeleton.joints[j].offset - c.value().skeleton.joints[j].offset).norm(), 1e-9) << c.value().skeleton.joints[j].name;
  // Round trip on the derived rig too.
  const Clip back = m.to_rig(mapped, rig);
  double worst_back = 0;
  for (int f = 0; f < rig.num_frames; ++f)
    for (int j = 0; j < rig.num_joints(); ++j) worst_back = std::max(worst_back, angle_between(back.rotation(f, j), rig.rotation(f, j)));
  EXPECT_LT(worst_back * kDegreesPerRadian, 1e-4);
}

TEST(Retarget, SplittingTheDerivedRigGivesTheCmuClipsLayers) {
  const std::string path = data_file("expressive/05_02.bvh");
  REQUIRE_DATA(path);
  const Decoupler& model = shipped_model();
  Result<Clip> c = read_bvh(path);
  ASSERT_TRUE(c.ok()) << c.message();
  Result<ClipLayers> direct = model.split(c.value(), path);
  ASSERT_TRUE(direct.ok()) << direct.message();

  Clip rig = derive_mixamo_rig(c.value());
  Result<ModelClip> mapped = model.on_model(rig, {}, "derived.bvh");
  ASSERT_TRUE(mapped.ok()) << mapped.message();
  ASSERT_TRUE(mapped.value().mapping.has_value());
  Result<ClipLayers> through = model.split(mapped.value().clip, "derived.bvh");
  ASSERT_TRUE(through.ok()) << through.message();
  // Both layers on the derived rig, against the CMU clip's layers carried to it the same way.
  for (const auto& [name, cmu_layer, rig_layer] :
       {std::tuple<const char*, const Clip*, const Clip*>{"E*", &direct.value().expression, &through.value().expression},
        {"B'", &direct.value().mechanics, &through.value().mechanics}}) {
    const Clip expected = derive_mixamo_rig(*cmu_layer);
    const Clip got = mapped.value().on_rig(*rig_layer, rig);
    double worst = 0;
    std::string where;
    for (int j = 0; j < rig.num_joints(); ++j) {
      if (mapped.value().mapping->rig_joint(j) < 0) continue;  // fingers: not the model's to split
      for (int f = 0; f < rig.num_frames; ++f) {
        const double a = angle_between(got.rotation(f, j), expected.rotation(f, j));
        if (a > worst) {
          worst = a;
          where = rig.skeleton.joints[j].name + " frame " + std::to_string(f);
        }
      }
    }
    EXPECT_LT(worst * kDegreesPerRadian, 0.5) << name << " at " << where;
    std::printf("[ derived rig ] %s: largest difference %.4f degrees (%s)\n", name, worst * kDegreesPerRadian, where.c_str());
  }
}

// Issue 26 asks whether a person's calibration serves their captures on another rig. The same
// takes of CMU subject 02 on the derived rig (other names, an A-pose, metres) calibrate to the same
// offsets, and split with them to the same E*: what a calibration holds is the person's, not the
// rig's. The file still names its rig and is refused on another (one calibrates each rig on its own
// takes), since a mapping that is not exact would shift every residual.
TEST(Retarget, ACalibrationOnTheDerivedRigIsTheCmuRigs) {
  const std::string path_a = data_file("neutral/02_01.bvh"), path_b = data_file("neutral/02_02.bvh");
  REQUIRE_DATA(path_a);
  const Decoupler& model = shipped_model();
  Result<Clip> a = read_bvh(path_a), b = read_bvh(path_b);
  ASSERT_TRUE(a.ok() && b.ok()) << a.message() << b.message();
  const Clip rig_a = derive_mixamo_rig(a.value()), rig_b = derive_mixamo_rig(b.value());
  Result<ClipSplit> cmu = split_whole_clip(model, a.value(), {}, {}, "a.bvh"),
                    derived = split_whole_clip(model, rig_a, {}, {}, "a-rig.bvh");
  ASSERT_TRUE(cmu.ok() && derived.ok()) << cmu.message() << derived.message();
  ASSERT_TRUE(derived.value().mapped.mapping.has_value());
  Result<ActorCalibration> on_cmu = calibrate_actor(model, {cmu.value()}, {"a.bvh"}, ActivityFilter{});
  Result<ActorCalibration> on_rig = calibrate_actor(model, {derived.value()}, {"a-rig.bvh"}, ActivityFilter{});
  ASSERT_TRUE(on_cmu.ok() && on_rig.ok()) << on_cmu.message() << on_rig.message();
  double worst_offset = 0.0, largest = 0.0;
  for (std::size_t j = 0; j < on_cmu.value().offset.size(); ++j) {
    EXPECT_EQ(on_cmu.value().judged[j], on_rig.value().judged[j]) << on_cmu.value().joints[j];
    worst_offset = std::max(worst_offset, angle_between(on_cmu.value().offset[j], on_rig.value().offset[j]));
    largest = std::max(largest, quat_angle(on_cmu.value().offset[j]));
  }
  EXPECT_LT(worst_offset * kDegreesPerRadian, 0.01);
  EXPECT_GT(largest * kDegreesPerRadian, 5.0);  // the person's offsets are there to compare
  // Each rig's calibration on the other take of that rig: the same E*, joint by joint.
  SplitSettings settings;
  settings.actor = actor_constants(on_cmu.value(), model);
  Result<ClipSplit> split_cmu = split_whole_clip(model, b.value(), {}, settings, "b.bvh");
  settings.actor = actor_constants(on_rig.value(), model);
  Result<ClipSplit> split_rig = split_whole_clip(model, rig_b, {}, settings, "b-rig.bvh");
  ASSERT_TRUE(split_cmu.ok() && split_rig.ok()) << split_cmu.message() << split_rig.message();
  const std::vector<JointActivity> want = activity_summary(split_cmu.value().layers), got = activity_summary(split_rig.value().layers);
  ASSERT_EQ(want.size(), got.size());
  double worst_e = 0.0;
  for (std::size_t j = 0; j < want.size(); ++j) worst_e = std::max(worst_e, std::abs(want[j].mean_angle - got[j].mean_angle));
  EXPECT_LT(worst_e * kDegreesPerRadian, 0.01);
  std::printf("[ derived rig ] calibration offsets within %.4f degrees, calibrated E* per joint within %.4f\n",
              worst_offset * kDegreesPerRadian, worst_e * kDegreesPerRadian);
  // Each file is for its own rig.
  const Status refused = check_actor(on_cmu.value(), model, rig_b.skeleton, "actor.yaml", "b-rig.bvh");
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.message().rfind("actor.yaml: error: was made for another rig", 0), 0u) << refused.message();
  EXPECT_TRUE(check_actor(on_rig.value(), model, rig_b.skeleton, "actor.yaml", "b-rig.bvh").ok());
}

TEST(Retarget, AnEditOfSomeJointsLeavesEveryOtherJointOfTheRigAsItWas) {
  const std::string path = data_file("expressive/05_02.bvh");
  REQUIRE_DATA(path);
  const Decoupler& model = shipped_model();
  Result<Clip> c = read_bvh(path);
  ASSERT_TRUE(c.ok()) << c.message();
  const Clip rig = derive_mixamo_rig(c.value());
  Result<ModelClip> mapped = model.on_model(rig, {}, "derived.bvh");
  ASSERT_TRUE(mapped.ok()) << mapped.message();
  Result<ClipLayers> l = model.split(mapped.value().clip, "derived.bvh");
  ASSERT_TRUE(l.ok()) << l.message();
  // The rig's own joint names select joints too.
  Result<JointControl> control = read_joint_control(mapped.value().clip.skeleton, l.value().global_joints, "left_arm,mixamorig:Head", "1.5",
                                                    1.0, 0.0, 4.0, mapped.value().rig_names(rig.skeleton));
  ASSERT_TRUE(control.ok()) << control.message();
  Clip edit = mapped.value().on_rig(modulate(l.value(), control.value()), rig);
  mapped.value().keep_unedited(edit, rig, control.value().edited);
  int changed = 0;
  for (int r = 0; r < rig.num_joints(); ++r) {
    const std::string& name = rig.skeleton.joints[r].name;
    const bool edited = name == "mixamorig:Head" || name.rfind("mixamorig:LeftShoulder", 0) == 0 ||
                        name.rfind("mixamorig:LeftArm", 0) == 0 || name.rfind("mixamorig:LeftForeArm", 0) == 0 ||
                        name.rfind("mixamorig:LeftHand", 0) == 0 || name.rfind("mixamorig:LeftFingerBase", 0) == 0 ||
                        name == "mixamorig:LThumb";
    bool same = true;
    for (int f = 0; f < rig.num_frames; ++f) same = same && edit.rotation(f, r).coeffs() == rig.rotation(f, r).coeffs();
    if (!edited) {
      EXPECT_TRUE(same) << name;
    }
    changed += edited && !same;
  }
  EXPECT_GE(changed, 4);  // the arm and the head did change
}

// `clip` with joints in another order (each joint's children visited last to first), names given
// `prefix`, lengths times `scale`, and, when `extra` is set, a leaf "HeadTop_End" under the head
// (where the head's End Site was, turning 30 degrees about X): the model's skeleton up to names,
// order, units and a leaf joint.
Clip disguised_copy(const Clip& clip, const std::string& prefix, double scale, bool extra) {
  const Skeleton& s = clip.skeleton;
  std::vector<int> order, stack{0};
  while (!stack.empty()) {
    const int j = stack.back();
    stack.pop_back();
    order.push_back(j);
    for (int c : s.children(j)) stack.push_back(c);  // popped last to first
  }
  std::vector<int> new_index(s.size());
  for (int k = 0; k < s.size(); ++k) new_index[order[k]] = k;
  Skeleton out;
  for (int j : order) {
    Joint joint = s.joints[j];
    joint.name = prefix + joint.name;
    joint.parent = joint.parent < 0 ? -1 : new_index[joint.parent];
    joint.offset *= scale;
    if (joint.end_site) *joint.end_site *= scale;
    out.joints.push_back(joint);
  }
  const int head = new_index[s.find("Head")];
  if (extra) {
    Joint top{prefix + "HeadTop_End", head, *out.joints[head].end_site, out.joints[head].channels, Eigen::Vector3d::Zero()};
    out.joints[head].end_site.reset();
    out.joints.insert(out.joints.begin() + head + 1, top);  // right after its parent: parents stay first
    for (int k = head + 2; k < out.size(); ++k)
      if (out.joints[k].parent > head) ++out.joints[k].parent;
  }
  Clip c = Clip::make(out, clip.num_frames, clip.frame_time);
  for (int f = 0; f < clip.num_frames; ++f) {
    for (int k = 0; k < s.size(); ++k) {
      const int at = extra && k > head ? k + 1 : k;
      c.rotation(f, at) = clip.rotation(f, order[k]);
    }
    if (extra) c.rotation(f, head + 1) = Quat(Eigen::AngleAxisd(kPi / 6, Eigen::Vector3d::UnitX()));
    c.set_local_translation(f, 0, scale * clip.local_translation(f, 0));
  }
  return c;
}

// Issue 29: a CMU clip after a round trip through another tool (prefixed names, metres, another
// joint order, one more leaf joint) splits as the clip itself, to 0.01 degrees on every joint;
// the extra joint is the identity in E* and the input's rotation in B'.
TEST(Retarget, TheModelsSkeletonInDisguiseSplitsAsItself) {
  const std::string path = data_file("expressive/05_02.bvh");
  REQUIRE_DATA(path);
  const Decoupler& model = shipped_model();
  Result<Clip> c = read_bvh(path);
  ASSERT_TRUE(c.ok()) << c.message();
  Result<ClipLayers> own = model.split(c.value(), path);
  ASSERT_TRUE(own.ok()) << own.message();
  struct Case {
    const char* name;
    std::string prefix;
    double scale;
    bool extra;
  };
  for (const Case& k : {Case{"mixamorig: names in metres", "mixamorig:", 0.01, false}, Case{"an extra leaf joint", "", 1.0, true},
                        Case{"both, Blender's prefix", "Armature|", 0.01, true}}) {
    const Clip rig = disguised_copy(c.value(), k.prefix, k.scale, k.extra);
    Result<ModelClip> mapped = model.on_model(rig, {}, "copy.bvh");
    ASSERT_TRUE(mapped.ok()) << mapped.message();
    ASSERT_TRUE(mapped.value().mapping && mapped.value().mapping->direct()) << k.name;
    EXPECT_DOUBLE_EQ(mapped.value().mapping->units(), 1.0 / k.scale) << k.name;
    Result<ClipLayers> l = model.split(mapped.value().clip, "copy.bvh");
    ASSERT_TRUE(l.ok()) << l.message();
    const Clip mechanics = mapped.value().on_rig(l.value().mechanics, rig);
    const Clip expression = mapped.value().on_rig(l.value().expression, rig, RigMapping::RigOnly::kIdentity);
    double worst = 0;
    std::string where;
    for (int r = 0; r < rig.num_joints(); ++r) {
      const std::string name = unprefixed_name(rig.skeleton.joints[r].name);
      const int j = c.value().skeleton.find(name);
      for (int f = 0; f < rig.num_frames; ++f) {
        if (j < 0) {  // the extra joint: the model cannot judge it
          EXPECT_LT(quat_angle(expression.rotation(f, r)), 1e-9) << name;
          EXPECT_LT(angle_between(mechanics.rotation(f, r), rig.rotation(f, r)), 1e-9) << name;
          continue;
        }
        for (const auto& [mine, theirs] :
             {std::pair<const Clip*, const Clip*>{&mechanics, &own.value().mechanics}, {&expression, &own.value().expression}}) {
          const double a = angle_between(mine->rotation(f, r), theirs->rotation(f, j));
          if (a > worst) {
            worst = a;
            where = name + " frame " + std::to_string(f);
          }
        }
      }
    }
    EXPECT_LT(worst * kDegreesPerRadian, 0.01) << k.name << ": at " << where;
    std::printf("[ disguised ] %s: largest difference %.6f degrees\n", k.name, worst * kDegreesPerRadian);
  }
}

// Issue 29: on another rig, joints the model lacks (fingers of an A-pose rig that the model has no
// names for) hold the identity in E* and the input's rotation in B', so B' * E* = O there too.
TEST(Retarget, JointsTheModelLacksAreIdentityInTheExpressionAndTheInputInTheMechanics) {
  const std::string path = data_file("expressive/05_02.bvh");
  REQUIRE_DATA(path);
  const Decoupler& model = shipped_model();
  Result<Clip> c = read_bvh(path);
  ASSERT_TRUE(c.ok()) << c.message();
  Clip rig = derive_mixamo_rig(c.value());
  for (Joint& j : rig.skeleton.joints)
    if (j.name == "mixamorig:LThumb" || j.name == "mixamorig:RThumb") j.name += "_Extra";
  Result<ModelClip> mapped = model.on_model(rig, {}, "derived.bvh");
  ASSERT_TRUE(mapped.ok()) << mapped.message();
  ASSERT_TRUE(mapped.value().mapping && !mapped.value().mapping->direct());
  Result<ClipLayers> l = model.split(mapped.value().clip, "derived.bvh");
  ASSERT_TRUE(l.ok()) << l.message();
  const Clip mechanics = mapped.value().on_rig(l.value().mechanics, rig);
  const Clip expression = mapped.value().on_rig(l.value().expression, rig, RigMapping::RigOnly::kIdentity);
  int checked = 0;
  for (int r = 0; r < rig.num_joints(); ++r) {
    if (rig.skeleton.joints[r].name.find("_Extra") == std::string::npos) continue;
    ++checked;
    double moved = 0;
    for (int f = 0; f < rig.num_frames; ++f) {
      EXPECT_LT(quat_angle(expression.rotation(f, r)), 1e-9);
      EXPECT_LT(angle_between(mechanics.rotation(f, r), rig.rotation(f, r)), 1e-9);
      moved = std::max(moved, quat_angle(rig.rotation(f, r)));
    }
    EXPECT_GT(moved, 0.1) << "the thumb moves in the input";  // so identity and input differ
  }
  EXPECT_EQ(checked, 2);
}

// Issue 29: how much of a folded rig's expressiveness the mapping makes. A CMU walk on a rig whose
// joint frames are all turned (zero pose no longer standing, as Bandai's: twists read from the
// motion) should split as the walk itself; what differs is the mapping's, not the actor's. The
// walk is of the subject whose skeleton the shipped model holds (02, its first training clip's),
// so that the bones the folded rig's motion gives are that skeleton's and no actor's difference
// enters.
TEST(Retarget, AFoldedRigOfACmuWalkSplitsAsTheWalk) {
  const std::string path = data_file("neutral/02_01.bvh");
  REQUIRE_DATA(path);
  const Decoupler& model = shipped_model();
  Result<Clip> c = read_bvh(path);
  ASSERT_TRUE(c.ok()) << c.message();
  const Skeleton& s = c.value().skeleton;
  // P_j: each joint's frame turned by its own fixed rotation (G'_j = G_j P_j^-1), about axes
  // spread over the sphere, 60 to 120 degrees: a rig whose zero pose lies folded.
  std::vector<Quat> turn(s.size());
  for (int j = 0; j < s.size(); ++j) {
    const Eigen::Vector3d axis = Eigen::Vector3d(std::sin(1.7 * j + 0.3), std::cos(2.3 * j), std::sin(0.9 * j + 1.1)).normalized();
    turn[j] = Quat(Eigen::AngleAxisd((60.0 + 60.0 * ((j * 37) % 11) / 10.0) * kRadiansPerDegree, axis));
  }
  Clip rig = c.value();
  for (int j = 0; j < s.size(); ++j) {
    Joint& joint = rig.skeleton.joints[j];
    joint.name = "rig:" + joint.name;
    const int p = joint.parent;
    joint.offset = (p < 0 ? Quat::Identity() : turn[p]) * s.joints[j].offset;
    if (joint.end_site) joint.end_site = turn[j] * *s.joints[j].end_site;
  }
  for (int f = 0; f < rig.num_frames; ++f)
    for (int j = 0; j < s.size(); ++j) {
      const int p = s.joints[j].parent;
      rig.rotation(f, j) = ((p < 0 ? Quat::Identity() : turn[p]) * c.value().rotation(f, j) * turn[j].conjugate()).normalized();
    }
  Result<ClipLayers> own = model.split(c.value(), path);
  ASSERT_TRUE(own.ok()) << own.message();
  Result<ModelClip> mapped = model.on_model(rig, {}, "folded.bvh");
  ASSERT_TRUE(mapped.ok()) << mapped.message();
  ASSERT_TRUE(mapped.value().mapping && mapped.value().mapping->twist_from_motion()) << "the folded zero pose does not stand";
  Result<ClipLayers> l = model.split(mapped.value().clip, "folded.bvh");
  ASSERT_TRUE(l.ok()) << l.message();
  const std::vector<JointActivity> a = activity_summary(own.value()), b = activity_summary(l.value());
  // The hands (wrists, fingers, thumbs) are left out: their E* is the model's noise, 8-12 degrees
  // on walks it trained on, and a hand's twist read from the motion moves it by as much.
  const std::vector<std::string>& parts = body_part_names();
  const auto hands = body_part_joints(s, {})[std::find(parts.begin(), parts.end(), "hands") - parts.begin()];
  double worst = 0, sum = 0;
  int n = 0;
  for (std::size_t j = 0; j < a.size(); ++j) {
    if (mapped.value().mapping->rig_joint(static_cast<int>(j)) < 0) continue;
    if (std::find(hands.begin(), hands.end(), static_cast<int>(j)) != hands.end()) continue;
    const double extra = (b[j].mean_angle - a[j].mean_angle) * kDegreesPerRadian;
    std::printf("[ folded ] %-16s E* %6.2f deg on the walk, %6.2f on the folded rig\n", a[j].joint.c_str(),
                a[j].mean_angle * kDegreesPerRadian, b[j].mean_angle * kDegreesPerRadian);
    worst = std::max(worst, std::abs(extra));
    sum += std::abs(extra);
    ++n;
  }
  std::printf("[ folded ] mean |difference| %.3f deg, largest %.3f deg over %d joints\n", sum / n, worst, n);
  EXPECT_LT(sum / n, 1.0);  // 34 degrees when the bones were read from the folded zero pose
  EXPECT_LT(worst, 5.0);    // 118 degrees then (Spine1)
}

// Issue 29: a rig of zero-length bones on the model's names (or mapped, with a prefix) is refused
// naming what is missing; it used to split with exit code 0 and layers 42 degrees off (or be read
// as inches).
TEST(Retarget, ARigWithoutBoneLengthsIsRefused) {
  const std::string path = data_file("neutral/02_01.bvh");
  REQUIRE_DATA(path);
  const Decoupler& model = shipped_model();
  Result<Clip> c = read_bvh(path);
  ASSERT_TRUE(c.ok()) << c.message();
  auto error = [&](Clip clip) {
    Result<ModelClip> m = model.on_model(clip, {}, "bad.bvh");
    return m.ok() ? std::string("mapped") : m.message();
  };
  for (const std::string prefix : {"", "mixamorig:"}) {
    Clip flat = disguised_copy(c.value(), prefix, 1.0, false);
    for (Joint& j : flat.skeleton.joints) {
      j.offset.setZero();
      if (j.end_site) j.end_site->setZero();
    }
    EXPECT_NE(error(flat).find("bad.bvh: error: "), std::string::npos) << prefix;
    EXPECT_NE(error(flat).find("length 0"), std::string::npos) << prefix << error(flat);
    Clip no_shin = disguised_copy(c.value(), prefix, 1.0, false);
    no_shin.skeleton.joints[no_shin.skeleton.find(prefix + "LeftFoot")].offset.setZero();
    EXPECT_EQ(error(no_shin).rfind("bad.bvh: error: the rig's bone to 'LeftFoot' has length 0", 0), 0u) << prefix << error(no_shin);
  }
  EXPECT_EQ(error(c.value()), "mapped");
}

// The shipped model on a neutral Bandai walk: the rig's zero pose lies folded along X and its End
// Sites are points, so the mapping matches what the zero pose leaves open to the model's body
// mechanics. Without that step the toes, hands and head came out 150 to 175 degrees "expressive"
// (mean E* 38 degrees over the joints); with it the walk is 8.6 (experiments/bandai/results.md).
TEST(Retarget, TheShippedModelSplitsABandaiWalkAsMostlyMechanics) {
  const std::string path = data_file("bandai/neutral/dataset-1_walk_normal_001.bvh");
  REQUIRE_DATA(path);
  const Decoupler& model = shipped_model();
  Result<Clip> c = read_bvh(path);
  ASSERT_TRUE(c.ok()) << c.message();
  Result<ModelClip> mapped = model.on_model(c.value(), {}, path);
  ASSERT_TRUE(mapped.ok()) << mapped.message();
  ASSERT_TRUE(mapped.value().mapping && mapped.value().mapping->twist_from_motion());
  Result<ClipLayers> l = model.split(mapped.value().clip, path);
  ASSERT_TRUE(l.ok()) << l.message();
  double sum = 0, worst = 0;
  int n = 0;
  for (const JointActivity& a : activity_summary(l.value())) {
    const int j = mapped.value().clip.skeleton.find(a.joint);
    if (j <= 0 || mapped.value().mapping->rig_joint(j) < 0) continue;
    sum += a.mean_angle;
    worst = std::max(worst, a.mean_angle);
    ++n;
  }
  EXPECT_LT(sum / n * kDegreesPerRadian, 12.0);
  EXPECT_LT(worst * kDegreesPerRadian, 45.0);  // no joint flipped
  // And back on the rig, the round trip of the mapping still holds after the matching.
  const Clip back = mapped.value().on_rig(mapped.value().clip, c.value());
  double round_trip = 0;
  for (int f = 0; f < c.value().num_frames; ++f)
    for (int j = 0; j < c.value().num_joints(); ++j)
      round_trip = std::max(round_trip, angle_between(back.rotation(f, j), c.value().rotation(f, j)));
  EXPECT_LT(round_trip * kDegreesPerRadian, 1e-4);
}

TEST(Retarget, ARigWithoutLegsIsRefusedWithWhatToDo) {
  const Skeleton model = cmu_model();
  if (model.joints.empty()) GTEST_SKIP() << "no real clips";
  Skeleton rig;
  rig.joints.push_back(Joint{"pelvis", -1, Eigen::Vector3d::Zero(), {}, std::nullopt});
  rig.joints.push_back(Joint{"chest", 0, Eigen::Vector3d(0, 20, 0), {}, Eigen::Vector3d(0, 10, 0)});
  Result<JointMap> map = map_joints(model, rig, "arms.bvh");
  ASSERT_FALSE(map.ok());
  EXPECT_NE(map.message().find("arms.bvh: error: cannot map this rig onto the model: no joint found for left upper leg"), std::string::npos)
      << map.message();
  EXPECT_NE(map.message().find("--joint-map"), std::string::npos) << map.message();
}

}  // namespace
}  // namespace decouple
