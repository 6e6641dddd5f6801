#include "motion/skeleton.h"
#include "motion/rest_pose.h"

#include <gtest/gtest.h>

namespace decouple {
namespace {

Joint make_joint(const std::string& name, int parent, Eigen::Vector3d offset,
                 std::vector<Channel> channels = {Channel::Zrotation, Channel::Yrotation, Channel::Xrotation}) {
  Joint j;
  j.name = name;
  j.parent = parent;
  j.offset = offset;
  j.channels = std::move(channels);
  return j;
}

// A stick figure standing on y = 0: hips at 100, legs to the floor, spine to a head top at 180.
Skeleton stick_figure() {
  Skeleton s;
  s.joints.push_back(
      make_joint("Hips", -1, {0, 100, 0},
                 {Channel::Xposition, Channel::Yposition, Channel::Zposition, Channel::Zrotation, Channel::Yrotation, Channel::Xrotation}));
  s.joints.push_back(make_joint("LeftLeg", 0, {10, 0, 0}));
  s.joints.push_back(make_joint("LeftFoot", 1, {0, -100, 0}));
  s.joints.back().end_site = Eigen::Vector3d(0, 0, 10);
  s.joints.push_back(make_joint("RightLeg", 0, {-10, 0, 0}));
  s.joints.push_back(make_joint("RightFoot", 3, {0, -100, 0}));
  s.joints.back().end_site = Eigen::Vector3d(0, 0, 10);
  s.joints.push_back(make_joint("Spine", 0, {0, 50, 0}));
  s.joints.push_back(make_joint("Head", 5, {0, 20, 0}));
  s.joints.back().end_site = Eigen::Vector3d(0, 10, 0);
  return s;
}

TEST(Skeleton, ValidStickFigure) {
  const Skeleton s = stick_figure();
  EXPECT_TRUE(s.validate().ok()) << s.validate().message();
  EXPECT_EQ(s.find("Spine"), 5);
  EXPECT_EQ(s.find("Tail"), -1);
  EXPECT_EQ(s.channel_count(), 6 + 6 * 3);
  EXPECT_EQ(s.children(0), (std::vector<int>{1, 3, 5}));
  EXPECT_EQ(s.end_site_count(), 3);
  EXPECT_EQ(s.joints[0].rotation_order().name(), "ZYX");
}

TEST(Skeleton, RejectsDuplicateNames) {
  Skeleton s = stick_figure();
  s.joints[4].name = "LeftFoot";
  const Status st = s.validate();
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("duplicate joint name 'LeftFoot'"), std::string::npos) << st.message();
}

TEST(Skeleton, RejectsSecondRoot) {
  Skeleton s = stick_figure();
  s.joints[3].parent = -1;
  const Status st = s.validate();
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("second root"), std::string::npos) << st.message();
}

TEST(Skeleton, RejectsCyclesAndForwardParents) {
  Skeleton s = stick_figure();
  s.joints[1].parent = 2;  // LeftLeg <- LeftFoot <- LeftLeg: a cycle
  const Status st = s.validate();
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("'LeftLeg'"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("cycle"), std::string::npos) << st.message();
}

TEST(Skeleton, RejectsEmptyAndRootNotFirst) {
  EXPECT_FALSE(Skeleton{}.validate().ok());
  Skeleton s = stick_figure();
  s.joints[0].parent = 3;
  EXPECT_FALSE(s.validate().ok());
}

TEST(Skeleton, RejectsPartialOrRepeatedChannelSets) {
  Skeleton s = stick_figure();
  s.joints[2].channels = {Channel::Zrotation, Channel::Zrotation, Channel::Xrotation};
  EXPECT_FALSE(s.validate().ok());
  s.joints[2].channels = {Channel::Xposition, Channel::Zrotation, Channel::Yrotation, Channel::Xrotation};
  const Status st = s.validate();
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("position channel"), std::string::npos) << st.message();
  s.joints[2].channels = {};
  EXPECT_TRUE(s.validate().ok());
}

TEST(Skeleton, HierarchyComparisonNamesTheDifferences) {
  const Skeleton a = stick_figure();
  Skeleton b = stick_figure();
  b.joints[2].offset *= 1.2;  // another actor: same hierarchy
  EXPECT_TRUE(a.same_hierarchy(b));
  EXPECT_EQ(a.hierarchy_differences(b), "");
  b.joints[6].name = "Skull";
  b.joints[4].parent = 1;
  EXPECT_FALSE(a.same_hierarchy(b));
  const std::string d = a.hierarchy_differences(b);
  EXPECT_NE(d.find("'Head' vs 'Skull'"), std::string::npos) << d;
  EXPECT_NE(d.find("'RightFoot' has parent"), std::string::npos) << d;
}

TEST(RestPose, HeightAndHipsHeightOfKnownFigure) {
  const RestPoseFacts f = rest_pose_facts(stick_figure());
  // Lowest point: the feet at y = 0; highest: the head end site at 100 + 50 + 20 + 10 = 180.
  EXPECT_DOUBLE_EQ(f.height, 180.0);
  EXPECT_DOUBLE_EQ(f.hips_height, 100.0);
  EXPECT_EQ(f.hips_joint, 0);
  EXPECT_TRUE(f.upright);
}

TEST(RestPose, UpAxisIsConfigurable) {
  Skeleton s = stick_figure();
  for (Joint& j : s.joints) {  // the same figure with Z up: (x, y, z) -> (x, -z, y)
    j.offset = Eigen::Vector3d(j.offset.x(), -j.offset.z(), j.offset.y());
    if (j.end_site) j.end_site = Eigen::Vector3d(j.end_site->x(), -j.end_site->z(), j.end_site->y());
  }
  const RestPoseFacts f = rest_pose_facts(s, Axis::Z);
  EXPECT_DOUBLE_EQ(f.height, 180.0);
  EXPECT_DOUBLE_EQ(f.hips_height, 100.0);
}

TEST(RestPose, LyingRestPoseIsNotUpright) {
  Skeleton s = stick_figure();
  for (Joint& j : s.joints) {  // everything along X, as the Bandai skeleton's zero pose
    j.offset = Eigen::Vector3d(j.offset.norm(), 0, 0);
    if (j.end_site) j.end_site = Eigen::Vector3d(j.end_site->norm(), 0, 0);
  }
  EXPECT_FALSE(rest_pose_facts(s).upright);
}

TEST(RestPose, HipsFoundByNameOrBranching) {
  Skeleton s = stick_figure();
  s.joints[0].name = "Pelvis";
  EXPECT_EQ(find_hips_joint(s), 0);  // first joint with two or more children
}

}  // namespace
}  // namespace decouple
