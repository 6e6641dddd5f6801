#include "motion/kinematics.h"
#include "motion/bvh.h"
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

}  // namespace
}  // namespace decouple
