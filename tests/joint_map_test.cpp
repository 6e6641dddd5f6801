// Joint correspondence by role: the CMU skeleton onto itself, real rigs of four other kinds onto
// it, and a rig with no legs refused with what was found.

#include "motion/joint_map.h"
#include "motion/bvh.h"
#include "synth/actor.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <map>

namespace decouple {
namespace {

Skeleton cmu() { return synth::make_cmu_skeleton(synth::ActorShape{}); }

std::map<std::string, std::string> pairs(const Skeleton& model, const Skeleton& rig, const JointMap& m) {
  std::map<std::string, std::string> out;
  for (int j = 0; j < model.size(); ++j)
    if (m.rig_joint[j] >= 0) out[model.joints[j].name] = rig.joints[m.rig_joint[j]].name;
  return out;
}

TEST(JointMap, RolesFromNamesOfManyRigs) {
  EXPECT_EQ(joint_role("LeftUpLeg"), "left upper leg");
  EXPECT_EQ(joint_role("mixamorig7:RightForeArm"), "right lower arm");
  EXPECT_EQ(joint_role("UpperLeg_L"), "left upper leg");
  EXPECT_EQ(joint_role("LHipJoint"), "left hip joint");
  EXPECT_EQ(joint_role("LeftHip"), "left upper leg");  // MocapBank's thigh
  EXPECT_EQ(joint_role("thigh.R"), "right upper leg");
  EXPECT_EQ(joint_role("pelvis"), "hips");
  EXPECT_EQ(joint_role("Spine1"), "spine");
  EXPECT_EQ(joint_role("LeftHandThumb1"), "");
  EXPECT_EQ(joint_role("HeadTop_End"), "");
}

TEST(JointMap, TheCmuSkeletonMapsOntoItselfJointForJoint) {
  const Skeleton s = cmu();
  Result<JointMap> m = map_joints(s, s, "cmu");
  ASSERT_TRUE(m.ok()) << m.message();
  for (int j = 0; j < s.size(); ++j) {
    if (!joint_role(s.joints[j].name).empty()) {
      EXPECT_EQ(m.value().rig_joint[j], j) << s.joints[j].name;
    }
  }
}

TEST(JointMap, RealRigsOfOtherKindsFindTheirLegsArmsAndSpine) {
  const std::string root = testing::data_dir();
  const std::map<std::string, std::map<std::string, std::string>> expected = {
      {"bandai/neutral/dataset-1_dash_normal_001.bvh",
       {{"Hips", "Hips"}, {"LeftUpLeg", "UpperLeg_L"}, {"RightFoot", "Foot_R"}, {"LeftArm", "UpperArm_L"}, {"Spine1", "Chest"}}},
      {"other-rigs/mixamo/Walk-In-Circle.bvh",
       {{"Hips", "mixamorig7:Hips"},
        {"LeftLeg", "mixamorig7:LeftLeg"},
        {"Spine1", "mixamorig7:Spine2"},
        {"RightHand", "mixamorig7:RightHand"}}},
      {"other-rigs/mocapbank/test_mocapbank.bvh",
       {{"LeftUpLeg", "LeftHip"},
        {"LeftLeg", "LeftKnee"},
        {"LeftShoulder", "LeftCollar"},
        {"LeftArm", "LeftShoulder"},
        {"LeftHand", "LeftWrist"}}},
      {"other-rigs/sfu-affective/AV_8Walk_Meredith_HVHA_Rep1.bvh", {{"LeftToeBase", "LeftToeBase"}, {"RightForeArm", "RightForeArm"}}}};
  int checked = 0;
  for (const auto& [file, want] : expected) {
    const std::string path = root + "/" + file;
    if (root.empty() || !std::filesystem::exists(path)) continue;
    Result<Clip> clip = read_bvh(path);
    ASSERT_TRUE(clip.ok()) << clip.message();
    Result<JointMap> m = map_joints(cmu(), clip.value().skeleton, path);
    ASSERT_TRUE(m.ok()) << m.message();
    const auto found = pairs(cmu(), clip.value().skeleton, m.value());
    for (const auto& [model_joint, rig_joint] : want) {
      const auto it = found.find(model_joint);
      EXPECT_TRUE(it != found.end() && it->second == rig_joint) << file << ": " << model_joint << " should be " << rig_joint;
    }
    // No rig joint plays two model joints.
    std::map<int, int> uses;
    for (int r : m.value().rig_joint) {
      if (r >= 0) {
        EXPECT_EQ(++uses[r], 1) << file;
      }
    }
    ++checked;
  }
  if (checked == 0) {
    if (testing::data_is_optional()) GTEST_SKIP() << "no real rigs in " << root;
    FAIL() << "DECOUPLE_REQUIRE_DATA is set but no rig was found in " << root;
  }
  EXPECT_EQ(checked, 4);
}

// Issue 29: joints without a role (fingers) are matched by their exact name, with or without a
// namespace prefix, before any role rule; a name two prefixes share is left to the roles.
TEST(JointMap, ExactNamesWithOrWithoutAPrefixComeFirst) {
  const Skeleton model = cmu();
  for (const std::string prefix : {"", "mixamorig:", "mixamorig7:", "rig:", "Armature|"}) {
    Skeleton rig = model;
    for (Joint& j : rig.joints) j.name = prefix + j.name;
    Result<JointMap> m = map_joints(model, rig, "rig.bvh");
    ASSERT_TRUE(m.ok()) << m.message();
    for (int j = 0; j < model.size(); ++j) EXPECT_EQ(m.value().rig_joint[j], j) << prefix << model.joints[j].name;
    EXPECT_TRUE(m.value().model_only.empty()) << prefix;
    EXPECT_TRUE(m.value().rig_only.empty()) << prefix;
  }
  EXPECT_EQ(unprefixed_name("Armature|mixamorig:LeftHand"), "LeftHand");
  EXPECT_EQ(unprefixed_name("LThumb"), "LThumb");
}

// Issue 29: a joint map that gives one rig joint twice, or breaks the hierarchy, is refused at its
// line; the first case used to unmap the first joint silently ("no joint found" for a leg).
TEST(JointMap, AJointMapIsCheckedAtItsLines) {
  const Skeleton model = cmu();
  Skeleton rig = model;
  for (Joint& j : rig.joints) j.name = "x:" + j.name;
  auto error = [&](const std::vector<JointPair>& pairs) {
    Result<JointMap> m = map_joints(model, rig, "rig.bvh", pairs);
    return m.ok() ? std::string() : m.message();
  };
  EXPECT_EQ(
      error({{"LeftUpLeg", "x:LeftUpLeg", "map.yaml:2"}, {"RightUpLeg", "x:LeftUpLeg", "map.yaml:3"}}),
      "map.yaml:3: error: the joint map gives 'x:LeftUpLeg' for both 'LeftUpLeg' and 'RightUpLeg'; a rig joint plays one model joint");
  EXPECT_EQ(error({{"LeftUpLeg", "x:Hips", "map.yaml:4"}}).rfind("map.yaml:4: error: the joint map gives 'x:Hips' for 'LeftUpLeg', but", 0),
            0u)
      << error({{"LeftUpLeg", "x:Hips", "map.yaml:4"}});
  EXPECT_EQ(error({{"LeftUpLeg", "nowhere", "map.yaml:5"}}),
            "map.yaml:5: error: the joint map names 'nowhere', which is not a joint of the clip's rig");
  EXPECT_EQ(error({{"LeftUpLeg", "x:LeftUpLeg", "map.yaml:2"}}), "");
}

TEST(JointMap, ARigWithoutLegsIsRefusedWithWhatWasFound) {
  Skeleton rig;
  for (const auto& [name, parent] : std::vector<std::pair<std::string, int>>{{"pelvis", -1}, {"spine", 0}, {"arm_l", 1}}) {
    Joint j;
    j.name = name;
    j.parent = parent;
    rig.joints.push_back(j);
  }
  Result<JointMap> m = map_joints(cmu(), rig, "robot.bvh");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.message().rfind(
                "robot.bvh: error: cannot map this rig onto the model: no joint found for left upper leg, left lower leg, left foot, "
                "right upper leg, right lower leg, right foot; found hips (pelvis), left upper arm (arm_l), spine (spine).",
                0),
            0u)
      << m.message();
}

}  // namespace
}  // namespace decouple
