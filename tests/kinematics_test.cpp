#include "motion/kinematics.h"
#include "motion/bvh.h"
#include "motion/rest_pose.h"
#include "test_support.h"

#include <gtest/gtest.h>

namespace decouple {
namespace {

using testing::small_bvh;

TEST(Kinematics, KnownChainAnswers) {
  // Frame 0: rest pose at root (1, 2, 3). Frame 1: Hips rotated 90 about Z, Chest 90 about X.
  Result<Clip> r = parse_bvh(small_bvh({"1 2 3 0 0 0 0 0 0 0 0 0", "0 0 0 90 0 0 0 0 90 0 0 0"}), "chain.bvh");
  ASSERT_TRUE(r.ok()) << r.message();
  const GlobalPoses g = forward_kinematics(r.value());
  ASSERT_EQ(g.num_frames, 2);
  EXPECT_LT((g.position(0, 0) - Eigen::Vector3d(1, 2, 3)).norm(), 1e-12);
  EXPECT_LT((g.position(0, 1) - Eigen::Vector3d(1, 12, 3)).norm(), 1e-12);
  EXPECT_LT((g.position(0, 2) - Eigen::Vector3d(1, 32, 3)).norm(), 1e-12);
  ASSERT_EQ(g.end_site_joints, std::vector<int>{2});
  EXPECT_LT((g.end_sites[0] - Eigen::Vector3d(1, 37, 3)).norm(), 1e-12);
  // Frame 1: Hips' Z turn takes Chest's offset (0, 10, 0) to (-10, 0, 0). Chest's global rotation
  // is Rz(90) Rx(90), which takes Head's offset (0, 20, 0) to Rz(90) (0, 0, 20) = (0, 0, 20).
  EXPECT_LT((g.position(1, 1) - Eigen::Vector3d(-10, 0, 0)).norm(), 1e-12);
  EXPECT_LT((g.position(1, 2) - Eigen::Vector3d(-10, 0, 20)).norm(), 1e-12);
  EXPECT_LT((g.end_sites[1] - Eigen::Vector3d(-10, 0, 25)).norm(), 1e-12);
}

TEST(Kinematics, FrameFunctionMatchesBatch) {
  Result<Clip> r = parse_bvh(small_bvh({"1 2 3 10 20 30 40 50 60 70 80 90", "4 5 6 -10 5 7 1 2 3 4 5 6"}), "c.bvh");
  ASSERT_TRUE(r.ok());
  const GlobalPoses g = forward_kinematics(r.value());
  Eigen::Vector3d p[3];
  Quat q[3];
  forward_kinematics_frame(r.value(), 1, p, q);
  for (int j = 0; j < 3; ++j) {
    EXPECT_EQ(p[j], g.position(1, j));
    EXPECT_EQ(q[j].coeffs(), g.rotation(1, j).coeffs());
  }
}

// Largest distance between the same joint of two clips of one skeleton in any frame.
double largest_position_difference(const Clip& a, const Clip& b) {
  const GlobalPoses ga = forward_kinematics(a), gb = forward_kinematics(b);
  double worst = 0.0;
  for (int f = 0; f < a.num_frames; ++f)
    for (int j = 0; j < a.num_joints(); ++j) worst = std::max(worst, (ga.position(f, j) - gb.position(f, j)).norm());
  for (std::size_t e = 0; e < ga.end_sites.size(); ++e) worst = std::max(worst, (ga.end_sites[e] - gb.end_sites[e]).norm());
  return worst;
}

TEST(RestAtFrame, ASavedPoseIsUndoneByTheFrameThatStandsInTheRest) {
  // An FBX without its mesh holds the pose it was saved in as its rest: made here from a CMU clip
  // (and a Bandai one, with a translation channel on every joint) whose frame 0 is put in the
  // rest pose, re-rested at a walking frame. --rest-frame 0 must give the clip back.
  const std::vector<std::string> cmu = testing::real_clips("neutral"), bandai = testing::real_clips("bandai");
  DECOUPLE_REQUIRE_REAL_CLIPS(cmu);
  DECOUPLE_REQUIRE_REAL_CLIPS(bandai);
  const std::vector<std::string> clips = {cmu.front(), bandai.front()};
  for (const std::string& path : clips) {
    Result<Clip> read = read_bvh(path);
    ASSERT_TRUE(read.ok()) << read.message();
    Clip clip = read.value();
    for (int j = 0; j < clip.num_joints(); ++j) clip.rotation(0, j) = Quat::Identity();
    for (int j = 1; j < clip.num_joints(); ++j)
      if (clip.translation_slot[j] >= 0) clip.set_local_translation(0, j, clip.skeleton.joints[j].offset);
    Result<Clip> saved = with_rest_at_frame(clip, 40, path);
    ASSERT_TRUE(saved.ok()) << saved.message();
    EXPECT_LT(largest_position_difference(clip, saved.value()), 1e-9) << path;
    for (int j = 0; j < clip.num_joints(); ++j) EXPECT_LT(angle_between(saved.value().rotation(40, j), Quat::Identity()), 1e-9);
    EXPECT_GT(testing::compare_clips(clip, saved.value()).max_angle_deg, 10.0) << path << ": the saved pose is not the rest";
    Result<Clip> back = with_rest_at_frame(saved.value(), 0, path);
    ASSERT_TRUE(back.ok()) << back.message();
    const testing::ClipDifference d = testing::compare_clips(clip, back.value());
    EXPECT_LT(d.max_angle_deg, 1e-6) << path;
    EXPECT_LT(d.max_translation, 1e-9) << path;
  }
  Result<Clip> beyond = with_rest_at_frame(read_bvh(clips[0]).value(), 100000, "clip.fbx");
  ASSERT_FALSE(beyond.ok());
  EXPECT_NE(beyond.message().find("clip.fbx"), std::string::npos) << beyond.message();
  EXPECT_NE(beyond.message().find("--rest-frame 100000"), std::string::npos) << beyond.message();
}

}  // namespace
}  // namespace decouple
