// Two-bone IK and the foot clean-up of edits (runtime/foot_fix.h): pinned feet stay within 0.5 cm
// of their targets, knees never bend past straight, the hips never move, and easing in and out
// adds no sudden joint motion.

#include "runtime/foot_fix.h"
#include "decoupling/layers.h"
#include "features/clip_features.h"
#include "motion/kinematics.h"
#include "motion/two_bone_ik.h"
#include "synth/corpus.h"

#include <gtest/gtest.h>

#include <random>

namespace decouple {
namespace {

// The knee's interior angle (pi = straight) and whether it bends to the side `right` says
// (forward for a knee whose rotation about the body's right straightens it).
double knee_angle(const Eigen::Vector3d& hip, const Eigen::Vector3d& knee, const Eigen::Vector3d& ankle) {
  const Eigen::Vector3d u = hip - knee, v = ankle - knee;
  return std::atan2(u.cross(v).norm(), u.dot(v));
}
double bend_side(const Eigen::Vector3d& hip, const Eigen::Vector3d& knee, const Eigen::Vector3d& ankle, const Eigen::Vector3d& right) {
  return (hip - knee).cross(ankle - knee).dot(right);
}

// A leg along -Y with the knee a little forward (+Z); the body's right is -X.
LegPose bent_leg(double forward = 2.0) {
  LegPose leg;
  leg.hip = Eigen::Vector3d(0, 90, 0);
  leg.knee = Eigen::Vector3d(0, 48, forward);
  leg.ankle = Eigen::Vector3d(0, 8, 0);
  leg.hip_rotation = Quat(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitY()));
  leg.knee_rotation = Quat(Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitX()));
  return leg;
}

// Where the solved rotations put the knee and the ankle: the bones turned rigidly with them.
std::pair<Eigen::Vector3d, Eigen::Vector3d> solved_positions(const LegPose& leg, const LegSolution& s) {
  const Eigen::Vector3d thigh_local = leg.hip_rotation.conjugate() * (leg.knee - leg.hip);
  const Eigen::Vector3d shin_local = leg.knee_rotation.conjugate() * (leg.ankle - leg.knee);
  const Eigen::Vector3d knee = leg.hip + s.hip_rotation * thigh_local;
  return {knee, knee + s.knee_rotation * shin_local};
}

TEST(TwoBoneIk, ReachesTargetsWithinReachKeepingBonesAndKneeDirection) {
  const LegPose leg = bent_leg();
  const Eigen::Vector3d right(-1, 0, 0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-30.0, 30.0);
  for (int k = 0; k < 200; ++k) {
    const Eigen::Vector3d target = leg.ankle + Eigen::Vector3d(u(rng), 0.5 * u(rng), u(rng));
    const LegSolution s = solve_two_bone_ik(leg, target, right);
    const auto [knee, ankle] = solved_positions(leg, s);
    if ((target - leg.hip).norm() < kMaxLegReach * 82.0 - 1e-6) {
      EXPECT_LT((ankle - target).norm(), 1e-9) << k;
      EXPECT_LT((s.ankle - target).norm(), 1e-9) << k;
    }
    EXPECT_NEAR((knee - leg.hip).norm(), (leg.knee - leg.hip).norm(), 1e-9);
    EXPECT_NEAR((ankle - knee).norm(), (leg.ankle - leg.knee).norm(), 1e-9);
    EXPECT_LT(knee_angle(leg.hip, knee, ankle), kPi - 1e-3);
    EXPECT_GT(bend_side(leg.hip, knee, ankle, right), 0.0) << "the knee flipped backwards for target " << k;
  }
}

TEST(TwoBoneIk, ATargetOutOfReachStretchesTheLegWithoutLockingOrFlippingTheKnee) {
  const LegPose leg = bent_leg();
  const Eigen::Vector3d right(-1, 0, 0);
  const Eigen::Vector3d target(10, -40, 15);
  const LegSolution s = solve_two_bone_ik(leg, target, right);
  const auto [knee, ankle] = solved_positions(leg, s);
  const double a = (leg.knee - leg.hip).norm(), b = (leg.ankle - leg.knee).norm();
  EXPECT_NEAR((ankle - leg.hip).norm(), kMaxLegReach * (a + b), 1e-9);
  EXPECT_LT(((ankle - leg.hip).normalized() - (target - leg.hip).normalized()).norm(), 1e-9);  // pointing at the target
  const double interior = knee_angle(leg.hip, knee, ankle);
  EXPECT_LT(interior, kPi - 0.02);  // still bent by more than a degree
  EXPECT_GT(bend_side(leg.hip, knee, ankle, right), 0.0);
}

TEST(TwoBoneIk, AStraightLegBendsItsKneeForward) {
  LegPose leg = bent_leg(0.0);  // knee on the hip-ankle line
  leg.ankle = Eigen::Vector3d(0, 6, 0);
  const Eigen::Vector3d right(-1, 0, 0);
  const LegSolution s = solve_two_bone_ik(leg, Eigen::Vector3d(0, 20, 5), right);
  const auto [knee, ankle] = solved_positions(leg, s);
  EXPECT_LT((ankle - Eigen::Vector3d(0, 20, 5)).norm(), 1e-9);
  EXPECT_GT(bend_side(leg.hip, knee, ankle, right), 0.0);
  EXPECT_GT(knee.z(), 5.0);  // forward of the hip-ankle line
}

struct FootFixCase {
  Clip source, edit, fixed;
  FeatureSettings settings;
  std::vector<std::uint8_t> contact;
};

// A synthetic walk and an edit of it that makes both feet slide during their contacts (a slow
// sway of the thighs and knees, as a careless edit of the legs would).
FootFixCase sliding_walk(double ease_s = 0.1) {
  synth::CorpusOptions o;
  o.neutral = 4;
  o.expressive = 0;
  o.seconds = 6.0;
  FootFixCase c;
  c.source = synth::make_corpus_clip(o, 0).original;
  c.edit = c.source;
  const Skeleton& s = c.source.skeleton;
  for (int f = 0; f < c.edit.num_frames; ++f) {
    const double t = f * c.edit.frame_time;
    for (const char* name : {"LeftUpLeg", "RightUpLeg", "LeftLeg", "RightLeg"}) {
      const int j = s.find(name);
      const double angle = 0.12 * std::sin(2 * kPi * 0.7 * t + j);
      c.edit.rotation(f, j) = (c.edit.rotation(f, j) * Quat(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitX()))).normalized();
    }
  }
  FootFixOptions options;
  options.ease_s = ease_s;
  Result<Clip> fixed = fix_feet(c.edit, c.source, c.settings, options, "walk");
  EXPECT_TRUE(fixed.ok()) << fixed.message();
  c.fixed = fixed.value();
  c.contact = extract_clip_features(c.source, c.settings).value().contact;
  return c;
}

TEST(FootFix, PinnedFeetFollowTheSourcesFeetWithinHalfACentimetre) {
  const FootFixCase c = sliding_walk();
  const GlobalPoses src = forward_kinematics(c.source), edit = forward_kinematics(c.edit), fixed = forward_kinematics(c.fixed);
  const Skeleton& s = c.source.skeleton;
  const int ease = static_cast<int>(std::round(0.1 / c.source.frame_time));
  double worst = 0, worst_unfixed = 0;
  int scored = 0;
  for (int side = 0; side < 2; ++side) {
    const int ball = s.find(side == 0 ? "LeftToeBase" : "RightToeBase");  // the point held
    int onset = -1;
    for (int f = 0; f < c.source.num_frames; ++f) {
      const bool down = c.contact[2 * f + side] != 0;
      if (!down) {
        onset = -1;
        continue;
      }
      if (onset < 0) onset = f;
      if (f - onset + 1 < ease) continue;  // still easing in
      // Pinned where the foot was when the contact began, moved as the source's foot moved since.
      const Eigen::Vector3d target = edit.position(onset, ball) + src.position(f, ball) - src.position(onset, ball);
      worst = std::max(worst, (fixed.position(f, ball) - target).norm());
      worst_unfixed = std::max(worst_unfixed, (edit.position(f, ball) - target).norm());
      ++scored;
    }
  }
  std::printf("[ foot fix ] pinned ball of the foot: largest error %.4f cm (the edit's own: %.2f cm)\n", worst, worst_unfixed);
  EXPECT_GT(scored, 100);
  EXPECT_LT(worst, 0.5);          // cm
  EXPECT_GT(worst_unfixed, 2.0);  // the edit did slide its feet
  // The hips and everything above them are the edit's, bit for bit.
  for (int f = 0; f < c.source.num_frames; ++f) {
    EXPECT_EQ(c.fixed.root_position(f), c.edit.root_position(f));
    for (const char* name : {"Hips", "LowerBack", "Spine", "Head", "LeftArm", "LHipJoint"})
      EXPECT_EQ(c.fixed.rotation(f, s.find(name)).coeffs(), c.edit.rotation(f, s.find(name)).coeffs()) << name;
  }
}

TEST(FootFix, KneesNeverBendPastStraightAndJointsNeverJump) {
  const FootFixCase c = sliding_walk();
  const GlobalPoses fixed = forward_kinematics(c.fixed);
  const Skeleton& s = c.source.skeleton;
  for (int side = 0; side < 2; ++side) {
    const std::string p = side == 0 ? "Left" : "Right";
    const int hip = s.find(p + "UpLeg"), knee = s.find(p + "Leg"), ankle = s.find(p + "Foot");
    for (int f = 0; f < c.source.num_frames; ++f) {
      const Eigen::Vector3d right = fixed.rotation(f, 0) * Eigen::Vector3d(-1, 0, 0);  // the CMU rest pose faces +Z
      EXPECT_LT(knee_angle(fixed.position(f, hip), fixed.position(f, knee), fixed.position(f, ankle)), kPi - 1e-3) << f;
      EXPECT_GE(bend_side(fixed.position(f, hip), fixed.position(f, knee), fixed.position(f, ankle), right), 0.0) << p << " frame " << f;
    }
  }
  // Frame to frame, no leg joint turns more than 2 degrees beyond what the edit itself turns it.
  double worst = 0;
  for (int f = 1; f < c.source.num_frames; ++f)
    for (const char* name : {"LeftUpLeg", "LeftLeg", "LeftFoot", "RightUpLeg", "RightLeg", "RightFoot"}) {
      const int j = s.find(name);
      const double fixed_step = angle_between(c.fixed.rotation(f - 1, j), c.fixed.rotation(f, j));
      const double edit_step = angle_between(c.edit.rotation(f - 1, j), c.edit.rotation(f, j));
      worst = std::max(worst, fixed_step - edit_step);
    }
  std::printf("[ foot fix ] largest extra joint turn in one frame: %.3f degrees\n", worst * kDegreesPerRadian);
  EXPECT_LT(worst * kDegreesPerRadian, 2.0);
}

TEST(FootFix, AnEditThatIsItsSourceIsLeftAsItIsAndUnfixedLegsAreUntouched) {
  const FootFixCase c = sliding_walk();
  Result<Clip> same = fix_feet(c.source, c.source, c.settings, {}, "walk");
  ASSERT_TRUE(same.ok());
  double worst = 0;
  for (std::size_t i = 0; i < same.value().rotations.size(); ++i)
    worst = std::max(worst, angle_between(same.value().rotations[i], c.source.rotations[i]));
  EXPECT_LT(worst, 1e-7);
  FootFixOptions none;
  none.legs = {false, false};
  Result<Clip> untouched = fix_feet(c.edit, c.source, c.settings, none, "walk");
  ASSERT_TRUE(untouched.ok());
  EXPECT_EQ(untouched.value().rotations, c.edit.rotations);
}

TEST(FootFix, TheLiveFixIsTheOfflineFix) {
  // FootFix frame by frame with the contacts given is what fix_feet does to the whole clip.
  const FootFixCase c = sliding_walk();
  Result<FootFix> live = FootFix::create(c.source.skeleton, c.settings, c.source.frame_time, {}, "live");
  ASSERT_TRUE(live.ok()) << live.message();
  Clip out = c.edit;
  const int joints = out.num_joints();
  for (int f = 0; f < out.num_frames; ++f) {
    const std::size_t i = static_cast<std::size_t>(f);
    live.value().push(&out.rotations[i * joints], out.translations.data() + i * out.num_translated, &c.source.rotations[i * joints],
                      c.source.translations.data() + i * c.source.num_translated, {c.contact[2 * i] != 0, c.contact[2 * i + 1] != 0});
  }
  EXPECT_EQ(out.rotations, c.fixed.rotations);
}

TEST(FootFix, ATransitionBetweenAClipAndItselfIsThatClipsFix) {
  // The source of a blend moves by the weighted motions of its two clips' feet: with the same
  // clip twice, any weights give the clip's own motion and so the single-source fix.
  const FootFixCase c = sliding_walk();
  const Clip twin = c.source;  // another object: the two-clip path
  std::vector<double> w(c.source.num_frames);
  for (int f = 0; f < c.source.num_frames; ++f) w[f] = blend_weight(f * c.source.frame_time, 1.0, 3.0);
  Result<Clip> through = fix_feet(c.edit, c.source, twin, w, c.settings, {}, "walk");
  ASSERT_TRUE(through.ok()) << through.message();
  double worst = 0;
  for (std::size_t i = 0; i < through.value().rotations.size(); ++i)
    worst = std::max(worst, angle_between(through.value().rotations[i], c.fixed.rotations[i]));
  EXPECT_LT(worst, 1e-6);
  EXPECT_FALSE(fix_feet(c.edit, c.source, twin, std::vector<double>(3, 0.0), c.settings, {}, "walk").ok());
}

TEST(FootFix, ASkeletonWithoutLegsIsRefused) {
  Skeleton s;
  s.joints = {Joint{"Hips", -1, {}, {}, {}}, Joint{"LeftFoot", 0, {}, {}, {}}};
  Result<FootFix> fix = FootFix::create(s, FeatureSettings{}, 1.0 / 60, {}, "odd.bvh");
  ASSERT_FALSE(fix.ok());
  EXPECT_NE(fix.message().find("odd.bvh: error: the foot fix needs a thigh and a knee above the ankle 'LeftFoot'"), std::string::npos)
      << fix.message();
  // A thigh that is the root has no parent to take its local rotation against.
  Skeleton rooted;
  rooted.joints = {Joint{"LeftUpLeg", -1, {}, {}, {}}, Joint{"LeftLeg", 0, {}, {}, {}}, Joint{"LeftFoot", 1, {}, {}, {}},
                   Joint{"Hips", 0, {}, {}, {}}};
  EXPECT_FALSE(FootFix::create(rooted, FeatureSettings{}, 1.0 / 60, {}, "rooted.bvh").ok());
}

}  // namespace
}  // namespace decouple
