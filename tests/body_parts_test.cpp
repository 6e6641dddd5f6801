// Body parts read from a skeleton and the --joints / --gain control of the editing commands.

#include "decoupling/body_parts.h"
#include "synth/actor.h"

#include <gtest/gtest.h>

namespace decouple {
namespace {

std::vector<std::string> names_of(const Skeleton& s, const std::vector<int>& joints) {
  std::vector<std::string> out;
  for (int j : joints) out.push_back(s.joints[j].name);
  return out;
}

std::vector<int> part(const Skeleton& s, const std::string& name) {
  const auto& names = body_part_names();
  const auto at = std::find(names.begin(), names.end(), name) - names.begin();
  return body_part_joints(s, {0})[at];
}

TEST(BodyParts, TheCmuSkeletonsPartsFollowItsJointNamesAndHierarchy) {
  const Skeleton s = synth::make_cmu_skeleton(synth::ActorShape{});
  using V = std::vector<std::string>;
  EXPECT_EQ(names_of(s, part(s, "left_arm")),
            (V{"LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand", "LeftFingerBase", "LeftHandIndex1", "LThumb"}));
  EXPECT_EQ(names_of(s, part(s, "hands")),
            (V{"LeftHand", "LeftFingerBase", "LeftHandIndex1", "LThumb", "RightHand", "RightFingerBase", "RightHandIndex1", "RThumb"}));
  EXPECT_EQ(names_of(s, part(s, "right_leg")), (V{"RHipJoint", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase"}));
  EXPECT_EQ(names_of(s, part(s, "spine")), (V{"LowerBack", "Spine", "Spine1"}));
  EXPECT_EQ(names_of(s, part(s, "head")), (V{"Neck", "Neck1", "Head"}));
  EXPECT_EQ(part(s, "legs").size(), 10u);
  EXPECT_EQ(part(s, "arms").size(), 14u);
  // Every joint but the hips is in some part.
  std::vector<char> in(s.size(), 0);
  for (const auto& p : body_part_joints(s, {0}))
    for (int j : p) in[j] = 1;
  for (int j = 1; j < s.size(); ++j) EXPECT_TRUE(in[j]) << s.joints[j].name;
  EXPECT_FALSE(in[0]);
}

TEST(BodyParts, FingersAreTheHandsBelowTheWrists) {
  const Skeleton s = synth::make_cmu_skeleton(synth::ActorShape{});
  using V = std::vector<std::string>;
  EXPECT_EQ(names_of(s, finger_joints(s, {0})),
            (V{"LeftFingerBase", "LeftHandIndex1", "LThumb", "RightFingerBase", "RightHandIndex1", "RThumb"}));
  // A rig whose hands end at the wrist has no fingers.
  Skeleton wrists = s;
  wrists.joints.resize(s.find("LeftFingerBase"));
  EXPECT_TRUE(finger_joints(wrists, {0}).empty());
}

TEST(BodyParts, APrefixedRigHasTheSameParts) {
  Skeleton s = synth::make_cmu_skeleton(synth::ActorShape{});
  const Skeleton cmu = s;
  for (Joint& j : s.joints) j.name = "mixamorig:" + j.name;
  for (const std::string& p : body_part_names()) EXPECT_EQ(part(s, p), part(cmu, p)) << p;
}

TEST(JointControl, TheMostSpecificEntryGivesAJointItsGain) {
  const Skeleton s = synth::make_cmu_skeleton(synth::ActorShape{});
  Result<JointControl> c = read_joint_control(s, {0}, "", "arms=1.5,hands=0,*=0.5,LThumb=2", 1.0, 0.0, 4.0);
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_EQ(c.value().gain[s.find("LeftArm")], 1.5);
  EXPECT_EQ(c.value().gain[s.find("RightHand")], 0.0);  // hands beats arms
  EXPECT_EQ(c.value().gain[s.find("LThumb")], 2.0);     // a joint name beats every part
  EXPECT_EQ(c.value().gain[s.find("Head")], 0.5);       // only * holds it
  EXPECT_FALSE(c.value().edited[0]);
  // The order of the entries does not matter.
  Result<JointControl> reordered = read_joint_control(s, {0}, "", "LThumb=2,*=0.5,hands=0,arms=1.5", 1.0, 0.0, 4.0);
  ASSERT_TRUE(reordered.ok());
  EXPECT_EQ(reordered.value().gain, c.value().gain);
  // Unnamed joints keep the default; a bare number is every joint's gain.
  Result<JointControl> head = read_joint_control(s, {0}, "", "head=0.5", 1.0, 0.0, 4.0);
  ASSERT_TRUE(head.ok());
  EXPECT_EQ(head.value().gain[s.find("LeftArm")], 1.0);
  EXPECT_EQ(head.value().gain[s.find("Neck")], 0.5);
  Result<JointControl> bare = read_joint_control(s, {0}, "", "0.25", 1.0, 0.0, 4.0);
  ASSERT_TRUE(bare.ok());
  EXPECT_EQ(bare.value().gain[s.find("LeftFoot")], 0.25);
}

TEST(JointControl, JointsSelectPartsAndNamesIncludingARigsOwnNames) {
  const Skeleton s = synth::make_cmu_skeleton(synth::ActorShape{});
  Result<JointControl> c = read_joint_control(s, {0}, "left_arm, Head,rig_neck", "1.5", 1.0, 0.0, 4.0, {{"rig_neck", s.find("Neck")}});
  ASSERT_TRUE(c.ok()) << c.message();
  for (int j = 0; j < s.size(); ++j) {
    const std::string& n = s.joints[j].name;
    const bool want = n == "Head" || n == "Neck" || n == "LeftShoulder" || n == "LeftArm" || n == "LeftForeArm" || n == "LeftHand" ||
                      n == "LeftFingerBase" || n == "LeftHandIndex1" || n == "LThumb";
    EXPECT_EQ(c.value().edited[j] != 0, want) << n;
    EXPECT_EQ(c.value().gain[j], want ? 1.5 : 1.0) << n;
  }
}

TEST(JointControl, MistakesAreRefusedNamingTheOptionAndTheEntry) {
  const Skeleton s = synth::make_cmu_skeleton(synth::ActorShape{});
  auto message = [&](const std::string& joints, const std::string& gains) {
    Result<JointControl> c = read_joint_control(s, {0}, joints, gains, 1.0, 0.0, 4.0);
    return c.ok() ? std::string("accepted") : c.message();
  };
  EXPECT_NE(message("left_arn", "").find("--joints: error: unknown part or joint 'left_arn' (parts: legs,"), std::string::npos)
      << message("left_arn", "");
  EXPECT_NE(message("Hips", "").find("--joints: error: 'Hips' carries the clip's global motion"), std::string::npos);
  EXPECT_NE(message("head,,legs", "").find("--joints: error: empty entry"), std::string::npos);
  EXPECT_NE(message("", "arms=1.5,arms=2").find("--gain: error: 'arms' is given twice"), std::string::npos);
  EXPECT_NE(message("", "arms=fast").find("--gain: error: must be a number from 0 to 4, got 'fast' in 'arms=fast'"), std::string::npos);
  EXPECT_NE(message("", "arms=5").find("--gain: error: must be a number from 0 to 4, got '5' in 'arms=5'"), std::string::npos);
  EXPECT_NE(message("", "arms").find("--gain: error: must be a number from 0 to 4, got 'arms'"), std::string::npos);
  EXPECT_NE(
      message("", "arms=1,head").find("--gain: error: expected a number or NAME=GAIN entries (e.g. arms=1.5,head=0.5,*=1), got 'head'"),
      std::string::npos);
  EXPECT_NE(message("", "nan").find("--gain: error: must be a number from 0 to 4, got 'nan'"), std::string::npos);
  // Issue 29: a gain for a part the edit leaves out was a silent no-op.
  EXPECT_EQ(message("legs", "arms=1.5"),
            "--gain: error: 'arms' is not among the joints edited (--joints 'legs'): its gain would change nothing");
  EXPECT_EQ(message("legs,left_arm", "arms=1.5"), "accepted");
  // A skeleton without hands has no `hands` part to name.
  Skeleton legs_only;
  legs_only.joints = {s.joints[0], s.joints[1], s.joints[2]};
  Result<JointControl> c = read_joint_control(legs_only, {0}, "hands", "", 1.0, 0.0, 4.0);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.message().find("the part 'hands' has no joint on this skeleton"), std::string::npos) << c.message();
}

}  // namespace
}  // namespace decouple
