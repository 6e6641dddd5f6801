// The foot and pose metrics on constructed cases with known answers.

#include "features/clip_features.h"
#include "metrics/foot_metrics.h"
#include "metrics/pose_metrics.h"
#include "motion/bvh.h"
#include "motion/resample.h"
#include "synth/actor.h"
#include "synth/corpus.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <filesystem>

namespace decouple {
namespace {

// The CMU rest pose (toes on the floor) carried along +X at `speed_cm_s`, `lift_cm` above the
// floor after the first frame; 120 Hz, 2 s. The first frame stays on the floor so the floor is.
Clip gliding(double speed_cm_s, double lift_cm = 0.0) {
  const Skeleton s = synth::make_cmu_skeleton(synth::ActorShape{});
  Clip c = Clip::make(s, 240, 1.0 / 120);
  for (int f = 0; f < c.num_frames; ++f) {
    Eigen::Vector3d p = s.joints[0].offset;
    p.x() += speed_cm_s * f * c.frame_time;
    if (f >= c.num_frames / 2) p.y() += lift_cm;
    c.set_local_translation(f, 0, p);
  }
  return c;
}

TEST(FootSkate, AFootSlidingFasterThanTheThresholdSkatesAndASlowerOneDoesNot) {
  Result<FootSkate> fast = foot_skate(gliding(100.0), FeatureSettings{}, {}, "fast");
  ASSERT_TRUE(fast.ok()) << fast.message();
  EXPECT_DOUBLE_EQ(fast.value().units_per_metre, 100.0);  // a 1.7 m actor in centimetres
  EXPECT_DOUBLE_EQ(fast.value().ratio, 1.0);
  EXPECT_DOUBLE_EQ(fast.value().foot[0], 1.0);
  EXPECT_EQ(fast.value().frame_pairs, 239);
  Result<FootSkate> slow = foot_skate(gliding(40.0), FeatureSettings{}, {}, "slow");
  ASSERT_TRUE(slow.ok());
  EXPECT_DOUBLE_EQ(slow.value().ratio, 0.0);  // 0.4 m/s is under 0.5 m/s
  // Lifted 10 cm for the second half: only the pairs with both frames near the floor count.
  Result<FootSkate> lifted = foot_skate(gliding(100.0, 10.0), FeatureSettings{}, {}, "lifted");
  ASSERT_TRUE(lifted.ok());
  EXPECT_NEAR(lifted.value().ratio, 119.0 / 239.0, 1e-12);
  // The thresholds follow the clip's units: the same glide in metres.
  Clip metres = gliding(100.0);
  for (Joint& j : metres.skeleton.joints) {
    j.offset *= 0.01;
    if (j.end_site) *j.end_site *= 0.01;
  }
  for (Eigen::Vector3d& t : metres.translations) t *= 0.01;
  Result<FootSkate> m = foot_skate(metres, FeatureSettings{}, {}, "metres");
  ASSERT_TRUE(m.ok());
  EXPECT_DOUBLE_EQ(m.value().units_per_metre, 1.0);
  EXPECT_DOUBLE_EQ(m.value().ratio, 1.0);
}

TEST(FootSkate, EachFramePairSaysWhereAndWhyAFootSkatesAndAGivenFloorIsUsed) {
  // Lifted 10 cm for the second half: the samples carry each pair's height and speed.
  Result<FootSkate> lifted = foot_skate(gliding(100.0, 10.0), FeatureSettings{}, {}, "lifted");
  ASSERT_TRUE(lifted.ok());
  const FootSample& on = lifted.value().samples[0][10];
  const FootSample& off = lifted.value().samples[0][200];
  EXPECT_TRUE(on.skates);
  EXPECT_NEAR(on.speed_m_s, 1.0, 1e-5);
  EXPECT_NEAR(on.mean_speed_m_s, 1.0, 1e-5);
  EXPECT_NEAR(on.height_m, 0.0, 1e-5);
  EXPECT_FALSE(off.skates);
  EXPECT_NEAR(off.height_m, 0.10, 1e-5);
  long skating = 0;
  for (const FootSample& x : lifted.value().samples[1]) skating += x.skates;
  EXPECT_NEAR(lifted.value().foot[1], static_cast<double>(skating) / 239.0, 1e-12);
  // A floor given 20 cm lower puts every frame out of the contact height: no skate.
  SkateSettings low;
  low.floor_height = lifted.value().floor_height - 20.0;
  Result<FootSkate> below = foot_skate(gliding(100.0), FeatureSettings{}, low, "floor");
  ASSERT_TRUE(below.ok());
  EXPECT_DOUBLE_EQ(below.value().floor_height, low.floor_height);
  EXPECT_DOUBLE_EQ(below.value().ratio, 0.0);
  EXPECT_NEAR(below.value().samples[0][0].height_m, 0.20, 1e-5);
}

TEST(FootSkate, OneFastFrameIsNotASkate) {
  // Standing still but one frame jumps 3 cm (a capture glitch): the raw speed is high there, the
  // 5-frame mean is not.
  Clip c = gliding(0.0);
  Eigen::Vector3d p = c.root_position(100);
  p.x() += 3.0;
  c.set_local_translation(100, 0, p);
  Result<FootSkate> s = foot_skate(c, FeatureSettings{}, {}, "glitch");
  ASSERT_TRUE(s.ok());
  EXPECT_DOUBLE_EQ(s.value().ratio, 0.0);
  SkateSettings raw;
  raw.average_frames = 1;
  EXPECT_NEAR(foot_skate(c, FeatureSettings{}, raw, "glitch").value().ratio, 2.0 / 239.0, 1e-12);
}

TEST(FootSkate, RigsWithOtherJointNamesAreReadByRole) {
  Clip c = gliding(100.0);
  for (Joint& j : c.skeleton.joints) j.name = "mixamorig:" + j.name;
  Result<FootSkate> s = foot_skate(c, FeatureSettings{}, {}, "mixamo");
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_EQ(c.skeleton.joints[s.value().contact_joint[0]].name, "mixamorig:LeftToeBase");
  EXPECT_DOUBLE_EQ(s.value().ratio, 1.0);
  Result<FootSkate> short_clip = foot_skate(Clip::make(c.skeleton, 1, 0.01), FeatureSettings{}, {}, "one.bvh");
  ASSERT_FALSE(short_clip.ok());
  EXPECT_NE(short_clip.message().find("one.bvh: error: the foot-skate ratio needs at least 2 frames"), std::string::npos);
}

// Issue 29: a rig without toes (MocapBank's) is measured at its ankles, contacts included; the
// feature detector used to stop at the missing features.joints.left_toe, a key metrics cannot set.
TEST(FootSkate, ARigWithoutToesIsMeasuredAtItsAnkles) {
  const std::string path = testing::data_dir().empty() ? "" : testing::data_dir() + "/other-rigs/mocapbank/test_mocapbank.bvh";
  if (path.empty() || !std::filesystem::exists(path)) {
    if (testing::data_is_optional()) GTEST_SKIP() << "no real clips";
    FAIL() << "DECOUPLE_REQUIRE_DATA is set but " << path << " is missing";
  }
  Result<Clip> c = read_bvh(path);
  ASSERT_TRUE(c.ok()) << c.message();
  const FeatureJoints joints = joints_by_role(c.value().skeleton);
  EXPECT_EQ(joints.left_toe, "LeftAnkle");
  EXPECT_EQ(joints.right_toe, "RightAnkle");
  FeatureSettings fs;
  fs.joints = joints;
  Result<ClipFeatures> f = extract_clip_features(c.value(), fs);
  ASSERT_TRUE(f.ok()) << f.message();
  Result<FootSkate> s = foot_skate(c.value(), FeatureSettings{}, {}, path);
  ASSERT_TRUE(s.ok()) << s.message();
  EXPECT_LT(s.value().ratio, 0.1);  // a capture's planted feet
}

TEST(ContactF1, AClipAgainstItselfIsOneAndAgainstAGliderNearZero) {
  synth::CorpusOptions o;
  o.neutral = 2;
  o.expressive = 0;
  o.seconds = 4.0;
  const Clip walk = synth::make_corpus_clip(o, 0).original;
  Result<ContactF1> same = contact_f1(walk, walk, FeatureSettings{}, "walk");
  ASSERT_TRUE(same.ok()) << same.message();
  EXPECT_GT(same.value().reference_contacts, 100);
  EXPECT_DOUBLE_EQ(same.value().f1, 1.0);
  // A body standing still against one gliding at 2 m/s: the glider's feet are never down but for
  // the detector's first frames (there is no speed before the second frame).
  Result<ContactF1> none = contact_f1(gliding(0.0), gliding(200.0), FeatureSettings{}, "glide");
  ASSERT_TRUE(none.ok());
  EXPECT_EQ(none.value().reference_contacts, 480);
  EXPECT_LT(none.value().recall, 0.02);
  EXPECT_LT(none.value().f1, 0.04);
}

// A synthetic walk of 4 s at 60 Hz (neutral clip 1 walks).
Clip walk_clip() {
  synth::CorpusOptions o;
  o.neutral = 2;
  o.expressive = 0;
  o.seconds = 4.0;
  return synth::make_corpus_clip(o, 1).original;
}

TEST(PoseDistance, AClipAgainstItselfIsZeroWhereverItStandsAndFaces) {
  const Clip walk = walk_clip();
  Result<PoseDistance> same = pose_distance(walk, walk, FeatureSettings{}, {}, "walk");
  ASSERT_TRUE(same.ok()) << same.message();
  EXPECT_EQ(same.value().sum_m, 0.0);
  EXPECT_EQ(same.value().joints, walk.num_joints() - 1);  // all but the hips
  EXPECT_EQ(same.value().frames, walk.num_frames);
  // The same walk turned 135 degrees about the up axis and moved 3 m: the facing normalisation
  // and the hips origin take both away.
  Clip turned = walk;
  const Quat turn = quat_from_axis_angle(Axis::Y, 135.0 * kPi / 180.0);
  for (int f = 0; f < turned.num_frames; ++f) {
    turned.rotation(f, 0) = (turn * turned.rotation(f, 0)).normalized();
    turned.set_local_translation(f, 0, turn * turned.root_position(f) + Eigen::Vector3d(300, 0, -120));
  }
  Result<PoseDistance> moved = pose_distance(walk, turned, FeatureSettings{}, {}, "turned");
  ASSERT_TRUE(moved.ok());
  EXPECT_LT(moved.value().sum_m, 1e-9);
  // At twice the frame rate: resampled back onto the first clip's frames, the same poses.
  Result<Clip> fast = resample(walk, 2.0 * walk.frame_rate());
  ASSERT_TRUE(fast.ok());
  Result<PoseDistance> rate = pose_distance(walk, fast.value(), FeatureSettings{}, {}, "fast");
  ASSERT_TRUE(rate.ok());
  EXPECT_LT(rate.value().sum_m, 1e-6);
}

TEST(PoseDistance, ATurnedArmIsItsChordAwayOnEveryJointItCarries) {
  // The walk with everything below the left shoulder at rest, and a copy whose shoulder is turned
  // a further 90 degrees about its own Y axis. A joint below moves along a chord of
  // sqrt(2) * |p - (p.y) y|, p its rest position from the shoulder (the sum of the offsets down to
  // it), the same on every frame. Units given (cm).
  Clip base = walk_clip();
  const Skeleton& s = base.skeleton;
  const int shoulder = s.find("LeftArm");
  ASSERT_GE(shoulder, 0);
  auto below = [&](int j) {
    for (int k = s.joints[j].parent; k >= 0; k = s.joints[k].parent)
      if (k == shoulder) return true;
    return false;
  };
  for (int f = 0; f < base.num_frames; ++f)
    for (int j = 0; j < base.num_joints(); ++j)
      if (below(j)) base.rotation(f, j) = Quat::Identity();
  Clip arm = base;
  for (int f = 0; f < arm.num_frames; ++f)
    arm.rotation(f, shoulder) = (arm.rotation(f, shoulder) * quat_from_axis_angle(Axis::Y, kPi / 2)).normalized();
  double expected = 0.0;
  for (int j = 0; j < base.num_joints(); ++j) {
    if (!below(j)) continue;
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    for (int k = j; k != shoulder; k = s.joints[k].parent) p += s.joints[k].offset;
    expected += std::sqrt(2.0) * std::hypot(p.x(), p.z()) / 100.0;  // metres
  }
  PoseDistanceSettings cm;
  cm.units_per_metre_a = cm.units_per_metre_b = 100.0;
  Result<PoseDistance> d = pose_distance(base, arm, FeatureSettings{}, cm, "arm");
  ASSERT_TRUE(d.ok()) << d.message();
  EXPECT_GT(expected, 0.3);
  EXPECT_NEAR(d.value().sum_m, expected, 1e-9);
  EXPECT_NEAR(d.value().per_joint_m, expected / d.value().joints, 1e-12);
}

TEST(PoseDistance, ClipsThatShareTooFewJointsAreRefused) {
  const Clip walk = walk_clip();
  Clip other = walk;
  for (Joint& j : other.skeleton.joints)
    if (j.name != "Hips") j.name = "x_" + j.name;
  Result<PoseDistance> d = pose_distance(walk, other, FeatureSettings{}, {}, "other.bvh");
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.message().find("other.bvh: error: the two clips name only 0 joints alike besides the hips"), std::string::npos)
      << d.message();
}

TEST(StretchToFrames, KeepsTheEndsAndSpacesFramesEvenly) {
  const Clip walk = walk_clip();
  const Clip half = stretch_to_frames(walk, (walk.num_frames + 1) / 2);  // 240 -> 120 frames
  EXPECT_EQ(half.num_frames, 120);
  EXPECT_NEAR(half.frame_time * (half.num_frames - 1), walk.frame_time * (walk.num_frames - 1), 1e-12);
  EXPECT_EQ(half.rotation(0, 3).coeffs(), walk.rotation(0, 3).coeffs());
  EXPECT_EQ(half.rotation(119, 3).coeffs(), walk.rotation(239, 3).coeffs());
  EXPECT_EQ(stretch_to_frames(walk, walk.num_frames).rotations, walk.rotations);
}

}  // namespace
}  // namespace decouple
