// Left/right mirroring (motion/mirror.h): partners by name, an exact involution, and the mirror
// image of a real walk in the world.

#include "motion/mirror.h"
#include "motion/bvh.h"
#include "motion/kinematics.h"
#include "motion/proportions.h"
#include "test_support.h"

#include <gtest/gtest.h>

namespace decouple {
namespace {

Clip walk() {
  const std::string root = testing::data_dir();
  Result<Clip> c = read_bvh(root + "/neutral/02_01.bvh");
  return c ? std::move(c).value() : Clip{};
}

TEST(Mirror, PartnersAreTheJointsWithTheSideSwapped) {
  const Clip c = walk();
  if (c.num_frames == 0) {
    if (testing::data_is_optional()) GTEST_SKIP() << "no real clips";
    FAIL() << "DECOUPLE_REQUIRE_DATA is set but neutral/02_01.bvh is missing";
  }
  const std::vector<int> p = mirror_partners(c.skeleton, "02_01").value();
  auto partner = [&](const char* name) { return c.skeleton.joints[p[c.skeleton.find(name)]].name; };
  EXPECT_EQ(partner("LHipJoint"), "RHipJoint");
  EXPECT_EQ(partner("LeftUpLeg"), "RightUpLeg");
  EXPECT_EQ(partner("RightHandIndex1"), "LeftHandIndex1");
  EXPECT_EQ(partner("LThumb"), "RThumb");
  EXPECT_EQ(partner("Hips"), "Hips");
  EXPECT_EQ(partner("LowerBack"), "LowerBack");  // an L that is not a side
  EXPECT_EQ(partner("Head"), "Head");
  // Other rigs' ways of naming a side.
  Skeleton s;
  for (const char* name : {"mixamorig:Hips", "mixamorig:LeftArm", "mixamorig:RightArm", "Shoulder_L", "Shoulder_R", "hand.L", "hand.R"}) {
    Joint j;
    j.name = name;
    j.parent = s.joints.empty() ? -1 : 0;
    s.joints.push_back(j);
  }
  const std::vector<int> q = mirror_partners(s, "rig").value();
  EXPECT_EQ(q, (std::vector<int>{0, 2, 1, 4, 3, 6, 5}));
  s.joints.pop_back();  // hand.L without hand.R
  const Result<std::vector<int>> missing = mirror_partners(s, "rig");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.message().find("rig: error: cannot mirror: joint 'hand.L' has no partner 'hand.R'"), std::string::npos)
      << missing.message();
}

TEST(Mirror, AWalkMirroredIsItsMirrorImageAndMirroredTwiceItself) {
  const Clip c = walk();
  if (c.num_frames == 0) {
    if (testing::data_is_optional()) GTEST_SKIP() << "no real clips";
    FAIL() << "DECOUPLE_REQUIRE_DATA is set but neutral/02_01.bvh is missing";
  }
  const Clip m = mirrored(c, "02_01").value();
  const Clip twice = mirrored(m, "02_01").value();
  const testing::ClipDifference back = testing::compare_clips(twice, c);
  EXPECT_LT(back.max_angle_deg, 1e-9);
  EXPECT_LT(back.max_translation, 1e-9);
  // In the world: on a skeleton made symmetric (each bone the mean of itself and its partner's
  // reflection), every joint of the mirror image is exactly where its partner's reflection is.
  const std::vector<int> p = mirror_partners(c.skeleton, "02_01").value();
  std::vector<Eigen::Vector3d> rest(c.skeleton.size(), Eigen::Vector3d::Zero());
  for (int j = 0; j < c.skeleton.size(); ++j) {
    const int parent = c.skeleton.joints[j].parent;
    rest[j] = parent < 0 ? Eigen::Vector3d::Zero() : Eigen::Vector3d(rest[parent] + c.skeleton.joints[j].offset);
  }
  const Eigen::Vector3d n = (rest[c.skeleton.find("LeftUpLeg")] - rest[c.skeleton.find("RightUpLeg")]).normalized();
  const Eigen::Matrix3d reflect = Eigen::Matrix3d::Identity() - 2.0 * n * n.transpose();
  Clip symmetric = c;
  for (int j = 0; j < c.skeleton.size(); ++j)
    symmetric.skeleton.joints[j].offset = 0.5 * (c.skeleton.joints[j].offset + reflect * c.skeleton.joints[p[j]].offset);
  const Clip m2 = mirrored(symmetric, "02_01").value();
  const GlobalPoses a = forward_kinematics(symmetric), b = forward_kinematics(m2);
  double worst = 0.0;
  for (int f = 0; f < c.num_frames; ++f)
    for (int j = 0; j < c.skeleton.size(); ++j) worst = std::max(worst, (b.position(f, j) - reflect * a.position(f, p[j])).norm());
  EXPECT_LT(worst, 1e-9);
  // And its joints turn as the reflections of its partners' (R' = M R M in the world).
  for (int f = 0; f < c.num_frames; f += 5)
    for (int j = 0; j < c.skeleton.size(); ++j) {
      const Eigen::Matrix3d want = reflect * b.rotations[static_cast<std::size_t>(f) * c.skeleton.size() + j].toRotationMatrix() * reflect;
      const Eigen::Matrix3d got = a.rotations[static_cast<std::size_t>(f) * c.skeleton.size() + p[j]].toRotationMatrix();
      EXPECT_LT((want - got).norm(), 1e-9) << c.skeleton.joints[j].name << " frame " << f;
    }
}

TEST(Proportions, OneScaleForEveryBoneIsTheWholeMotionScaled) {
  const Clip c = walk();
  if (c.num_frames == 0) {
    if (testing::data_is_optional()) GTEST_SKIP() << "no real clips";
    FAIL() << "DECOUPLE_REQUIRE_DATA is set but neutral/02_01.bvh is missing";
  }
  // Every bone 1.2 times as long: every joint 1.2 times as far from the origin, the same angles.
  const Clip big = with_proportions(c, std::vector<double>(c.num_joints(), 1.2));
  const GlobalPoses a = forward_kinematics(c), b = forward_kinematics(big);
  double worst = 0.0;
  for (std::size_t i = 0; i < a.positions.size(); ++i) worst = std::max(worst, (b.positions[i] - 1.2 * a.positions[i]).norm());
  EXPECT_LT(worst, 1e-9);
  EXPECT_EQ(big.rotations, c.rotations);
  // Longer legs only: the root's path grows with them, the arms keep their length.
  std::vector<double> legs(c.num_joints(), 1.0);
  for (const char* name :
       {"LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase", "LHipJoint", "RHipJoint"})
    legs[c.skeleton.find(name)] = 1.1;
  const Clip tall = with_proportions(c, legs);
  EXPECT_NEAR((tall.root_position(10) - 1.1 * c.root_position(10)).norm(), 0.0, 1e-9);
  const int arm = c.skeleton.find("LeftForeArm");
  EXPECT_EQ(tall.skeleton.joints[arm].offset, c.skeleton.joints[arm].offset);
}

}  // namespace
}  // namespace decouple
