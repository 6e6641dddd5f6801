// The runtime's one pipeline: the whole-clip split (runtime/clip_split.h) against the steps it is
// made of, and the live session (runtime/live_session.h) against the whole-clip split, on the
// model's skeleton and on another rig.

#include "core/file_io.h"
#include "decoupling/body_parts.h"
#include "files/user_files.h"
#include "motion/bvh.h"
#include "motion/resample.h"
#include "motion/retarget.h"
#include "runtime/actor.h"
#include "runtime/adapt.h"
#include "runtime/clip_split.h"
#include "runtime/edits.h"
#include "runtime/foot_fix.h"
#include "runtime/live_session.h"
#include "synth/corpus.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace decouple {
namespace {

Decoupler shipped_model() {
  Result<Decoupler> d = Decoupler::load(std::string(DECOUPLE_SOURCE_DIR) + "/models/cmu-neutral-300.dcm");
  EXPECT_TRUE(d.ok()) << d.message();
  return std::move(d).value();
}

// Largest angle between the rotations of two clips of the same shape, radians.
double largest_difference(const Clip& a, const Clip& b) {
  EXPECT_EQ(a.rotations.size(), b.rotations.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < a.rotations.size() && i < b.rotations.size(); ++i)
    worst = std::max(worst, angle_between(a.rotations[i], b.rotations[i]));
  return worst;
}

// What a live session gives for every frame of `clip`, collected as clips on the clip's rig.
struct Collected {
  Clip mechanics, expression, network;
  std::vector<float> activity;
};
Collected run_session(const Decoupler& model, const Clip& clip, std::optional<RigMapping> mapping, const LiveSessionOptions& options) {
  Collected out{Clip::make(clip.skeleton, 0, clip.frame_time),
                Clip::make(clip.skeleton, 0, clip.frame_time),
                Clip::make(clip.skeleton, 0, clip.frame_time),
                {}};
  const int joints = clip.num_joints();
  auto sink = [&](const LiveFrame& f) {
    EXPECT_EQ(f.index, out.mechanics.num_frames);
    for (auto [layer, from] : {std::pair{&out.mechanics, f.mechanics}, {&out.expression, f.expression}, {&out.network, f.network}}) {
      if (!from) continue;
      layer->rotations.insert(layer->rotations.end(), from, from + joints);
      layer->translations.insert(layer->translations.end(), f.translations, f.translations + clip.num_translated);
      ++layer->num_frames;
    }
    out.activity.insert(out.activity.end(), f.activity, f.activity + model.model().skeleton.size());
  };
  Result<LiveSession> s = LiveSession::create(model, clip.skeleton, clip.frame_time, std::move(mapping), options, sink, "clip");
  EXPECT_TRUE(s.ok()) << s.message();
  if (!s.ok()) return out;
  for (int f = 0; f < clip.num_frames; ++f)
    s.value().push(&clip.rotations[static_cast<std::size_t>(f) * joints], clip.translations.data() + f * clip.num_translated);
  s.value().finish();
  return out;
}

TEST(ClipSplit, IsTheSplitThenTheFootFixWithTheFeaturesExtractedOnce) {
  const std::vector<std::string> clips = testing::real_clips("expressive");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  const Decoupler model = shipped_model();
  const Clip clip = read_bvh(clips.front()).value();
  SplitSettings model_fingers;  // Decoupler::split leaves the fingers' posture to the model
  model_fingers.finger_posture_from_take = false;
  Result<ClipSplit> s = split_whole_clip(model, clip, {}, model_fingers, clips.front());
  ASSERT_TRUE(s.ok()) << s.message();
  // The steps one by one, each extracting the features itself: the same numbers, bit for bit.
  const ClipLayers l = model.split(clip, clips.front()).value();
  const Clip fixed = fix_feet(l.mechanics, clip, model.model().features, FootFixOptions{}, clips.front()).value();
  EXPECT_EQ(s.value().layers.expression.rotations, l.expression.rotations);
  EXPECT_EQ(s.value().layers.network.rotations, l.network.rotations);
  EXPECT_EQ(s.value().layers.activity, l.activity);
  EXPECT_EQ(s.value().mechanics.rotations, fixed.rotations);
  EXPECT_EQ(s.value().floor_height(), estimate_floor_height(clip, model.model().features));
  // On the model's skeleton the layers on the rig are the layers.
  EXPECT_EQ(s.value().mechanics_on_rig().rotations, fixed.rotations);
  // Without the foot fix the mechanics are B'.
  model_fingers.foot_fix = false;
  Result<ClipSplit> unfixed = split_whole_clip(model, clip, {}, model_fingers, clips.front());
  ASSERT_TRUE(unfixed.ok()) << unfixed.message();
  EXPECT_EQ(unfixed.value().mechanics.rotations, l.mechanics.rotations);
}

TEST(LiveSession, WithTheLookAheadAndTheSplitsFloorGivesTheSplit) {
  const std::vector<std::string> clips = testing::real_clips("expressive");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  const Decoupler model = shipped_model();
  const Clip clip = read_bvh(clips.front()).value();
  const ClipSplit whole = split_whole_clip(model, clip, {}, {}, clips.front()).value();
  LiveSessionOptions options;
  options.floor = whole.floor_height();
  options.latency_frames = look_ahead_frames(FootFixOptions{}, clip.frame_time);
  options.layers = {true, true, true};
  const Collected one = run_session(model, clip, std::nullopt, options);
  ASSERT_EQ(one.mechanics.num_frames, clip.num_frames);
  // A stream's features are the whole clip's to rounding (velocities from one frame back).
  EXPECT_LT(largest_difference(one.mechanics, whole.mechanics), 1e-6);
  EXPECT_LT(largest_difference(one.expression, whole.layers.expression), 1e-6);
  EXPECT_LT(largest_difference(one.network, whole.layers.network), 1e-6);
  // Four frames through the network at once change the speed, not one bit of the outputs; a second
  // take after finish() starts afresh.
  options.group = Network::kMaxFrames;
  const Collected four = run_session(model, clip, std::nullopt, options);
  EXPECT_EQ(four.mechanics.rotations, one.mechanics.rotations);
  EXPECT_EQ(four.expression.rotations, one.expression.rotations);
  EXPECT_EQ(four.activity, one.activity);
  // Without a latency the foot fix cannot look ahead: the feet ease in late, nothing else moves.
  options.latency_frames = 0;
  options.group = 1;
  const Collected causal = run_session(model, clip, std::nullopt, options);
  EXPECT_EQ(causal.expression.rotations, one.expression.rotations);
  EXPECT_GT(largest_difference(causal.mechanics, whole.mechanics), 1e-3);
}

TEST(LiveSession, OnAnotherRigWithTheSplitsMappingGivesTheSplitOnTheRig) {
  const std::string dir = testing::data_dir();
  const std::string path = dir.empty() ? "" : dir + "/other-rigs/mixamo/Gangnam-Style.bvh";
  Result<Clip> read = read_bvh(path);
  if (!read.ok() && testing::data_is_optional()) GTEST_SKIP() << read.message();
  ASSERT_TRUE(read.ok()) << read.message();
  const Clip& clip = read.value();
  const Decoupler model = shipped_model();
  const ClipSplit whole = split_whole_clip(model, clip, {}, {}, path).value();
  ASSERT_TRUE(whole.mapped.mapping.has_value());
  LiveSessionOptions options;
  options.floor = whole.floor_height();
  options.latency_frames = look_ahead_frames(FootFixOptions{}, clip.frame_time);
  options.layers = {true, true, true};
  const Collected live = run_session(model, clip, whole.mapped.mapping, options);
  ASSERT_EQ(live.mechanics.num_frames, clip.num_frames);
  EXPECT_LT(largest_difference(live.mechanics, whole.mechanics_on_rig()), 1e-6);
  EXPECT_LT(largest_difference(live.expression, whole.expression_on_rig()), 1e-6);
  EXPECT_LT(largest_difference(live.network, whole.network_on_rig()), 1e-6);
  // The root's path is the input's in every layer.
  EXPECT_EQ(live.mechanics.translations.size(), clip.translations.size());
  const Clip mechanics = whole.mechanics_on_rig();
  double moved = 0.0;
  for (std::size_t i = 0; i < clip.translations.size(); ++i)
    moved = std::max(moved, (live.mechanics.translations[i] - mechanics.translations[i]).norm());
  EXPECT_LT(moved, 1e-9);
}

TEST(LiveSession, RefusesSettingsItCannotRun) {
  const std::vector<std::string> clips = testing::real_clips("expressive");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  const Decoupler model = shipped_model();
  const Clip clip = read_bvh(clips.front()).value();
  LiveSessionOptions options;
  options.group = Network::kMaxFrames + 1;
  Result<LiveSession> s = LiveSession::create(model, clip.skeleton, clip.frame_time, std::nullopt, options, {}, "take.bvh");
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message().rfind("take.bvh: error: ", 0), 0u) << s.message();
  options.group = 1;
  options.latency_frames = -1;
  EXPECT_FALSE(LiveSession::create(model, clip.skeleton, clip.frame_time, std::nullopt, options, {}, "take.bvh").ok());
}

// A made-up actor: a constant turn of 3 to 15 degrees, in the parent's frame (O' = D_j O), on every
// joint the model splits but those of the legs. The legs' rotations feed the features (the thighs
// directly, the feet through the contacts), so an offset there changes the network's B itself: a
// constant removed from the residual cannot undo that (the shipped model's arms then move by up to
// 45 degrees; the calibration's note in experiments/calibration says what is left).
bool leg_joint(const std::string& name) {
  for (const char* part : {"HipJoint", "Leg", "Foot", "Toe"})
    if (name.find(part) != std::string::npos) return true;
  return false;
}
// `phase` gives another actor, or the same actor in another kind of motion.
Clip with_actor(Clip clip, const std::vector<int>& global, double phase = 0.0) {
  for (int j = 0; j < clip.num_joints(); ++j) {
    if (std::find(global.begin(), global.end(), j) != global.end() || leg_joint(clip.skeleton.joints[j].name)) continue;
    const double degrees = 3.0 + 12.0 * std::abs(std::sin(1.7 * j + phase));  // 3 to 15
    const Eigen::Vector3d axis = Eigen::Vector3d(std::cos(j + phase), std::sin(2.0 * j), 0.5).normalized();
    const Quat d(Eigen::AngleAxisd(degrees * kRadiansPerDegree, axis));
    for (int f = 0; f < clip.num_frames; ++f) {
      Quat& q = clip.rotations[static_cast<std::size_t>(f) * clip.num_joints() + j];
      q = (d * q).normalized();
    }
  }
  return clip;
}

// Subject 02's walks 02_01 and 02_02 from the test data (the takes of a made-up actor, with_actor).
Result<std::pair<Clip, Clip>> subject_02_walks() {
  const std::string dir = testing::data_dir();
  Result<Clip> a = read_bvh(dir + "/neutral/02_01.bvh"), b = read_bvh(dir + "/neutral/02_02.bvh");
  if (!a.ok()) return a.status().error();
  if (!b.ok()) return b.status().error();
  return std::make_pair(std::move(a).value(), std::move(b).value());
}

TEST(ActorCalibration, RemovesAnActorsConstantPostureFromAnotherTake) {
  Result<std::pair<Clip, Clip>> walks = subject_02_walks();
  if (!walks.ok() && testing::data_is_optional()) GTEST_SKIP() << walks.message();
  ASSERT_TRUE(walks.ok()) << walks.message();
  const auto& [a, b] = walks.value();
  const Decoupler model = shipped_model();
  const std::vector<int> global = model.global_joints(a.skeleton);
  const Clip actor_a = with_actor(a, global), actor_b = with_actor(b, global);
  // Calibrated on one take of the actor, a split of the other.
  const ClipSplit calibration = split_whole_clip(model, actor_a, {}, SplitSettings{{}, false, {}}, "a").value();
  Result<ActorCalibration> actor = calibrate_actor(model, {calibration}, {"a"}, ActivityFilter{});
  ASSERT_TRUE(actor.ok()) << actor.message();
  const ClipSplit calibrated =
      split_whole_clip(model, actor_b, {}, SplitSettings{{}, true, actor_constants(actor.value(), model)}, "b").value();
  const ClipSplit plain = split_whole_clip(model, actor_b, {}, {}, "b").value();
  // The original takes, calibrated the same way: the subject's own constant goes there too.
  const ClipSplit own = split_whole_clip(model, a, {}, SplitSettings{{}, false, {}}, "a").value();
  Result<ActorCalibration> subject = calibrate_actor(model, {own}, {"a"}, ActivityFilter{});
  ASSERT_TRUE(subject.ok()) << subject.message();
  const ClipSplit original = split_whole_clip(model, b, {}, SplitSettings{{}, true, actor_constants(subject.value(), model)}, "b").value();
  // Per joint, the mean E* of the calibrated split is that of the original take's split.
  const std::vector<JointActivity> want = activity_summary(original.layers), got = activity_summary(calibrated.layers),
                                   uncalibrated = activity_summary(plain.layers);
  double worst = 0.0, worst_uncalibrated = 0.0;
  for (std::size_t j = 0; j < want.size(); ++j) {
    worst = std::max(worst, std::abs(got[j].mean_angle - want[j].mean_angle));
    worst_uncalibrated = std::max(worst_uncalibrated, std::abs(uncalibrated[j].mean_angle - want[j].mean_angle));
  }
  EXPECT_LT(worst * kDegreesPerRadian, 0.5);
  EXPECT_GT(worst_uncalibrated * kDegreesPerRadian, 5.0);  // what the calibration removed
  // The made-up actor leaves the network's input alone: its B is the original take's.
  EXPECT_LT(largest_difference(calibrated.layers.network, original.layers.network), 1e-9);
  // The layers still compose to the input on every joint.
  const Clip& o = calibrated.mapped.clip;
  double composed = 0.0;
  for (std::size_t i = 0; i < o.rotations.size(); ++i)
    if (std::find(global.begin(), global.end(), static_cast<int>(i % o.num_joints())) == global.end())
      composed = std::max(
          composed, angle_between(calibrated.layers.expression.rotations[i] * calibrated.layers.mechanics.rotations[i], o.rotations[i]));
  EXPECT_LT(composed, 1e-9);
  // A calibration is for one model and one rig.
  EXPECT_TRUE(check_actor(actor.value(), model, actor_b.skeleton, "actor.yaml", "b.bvh").ok());
  Skeleton other = actor_b.skeleton;
  other.joints.back().name += "_renamed";
  const Status rig = check_actor(actor.value(), model, other, "actor.yaml", "b.bvh");
  ASSERT_FALSE(rig.ok());
  EXPECT_EQ(rig.message().rfind("actor.yaml: error: was made for another rig", 0), 0u) << rig.message();
  ActorCalibration foreign = actor.value();
  foreign.model_checksum ^= 1;
  const Status m = check_actor(foreign, model, actor_b.skeleton, "actor.yaml", "b.bvh");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.message().rfind("actor.yaml: error: was made with another model file", 0), 0u) << m.message();
}

TEST(ActorCalibration, LeavesOutAJointFlippedForAWholeTake) {
  // HDM_bd's first jog holds its left hand half a turn about the bone for the whole take, which no
  // posture is: that take's frames stay out of LeftHand's offset, and the other take's make it.
  Result<std::pair<Clip, Clip>> walks = subject_02_walks();
  if (!walks.ok() && testing::data_is_optional()) GTEST_SKIP() << walks.message();
  ASSERT_TRUE(walks.ok()) << walks.message();
  const auto& [a, b] = walks.value();
  const Decoupler model = shipped_model();
  const int hand = a.skeleton.find("LeftHand");
  ASSERT_GE(hand, 0);
  Clip flipped = a;
  const Quat half(Eigen::AngleAxisd(165.0 * kRadiansPerDegree, Eigen::Vector3d::UnitX()));
  for (int f = 0; f < flipped.num_frames; ++f) flipped.rotation(f, hand) = (half * flipped.rotation(f, hand)).normalized();
  const SplitSettings plain{{}, false, {}};
  const ClipSplit sa = split_whole_clip(model, flipped, {}, plain, "a").value(), sb = split_whole_clip(model, b, {}, plain, "b").value();
  const ActorCalibration both = calibrate_actor(model, {sa, sb}, {"a", "b"}, ActivityFilter{}).value();
  ASSERT_EQ(both.takes.size(), 2u);
  EXPECT_EQ(both.takes[0].left_out, std::vector<std::string>{"LeftHand"});
  EXPECT_TRUE(both.takes[1].left_out.empty());
  const ActorCalibration only_b = calibrate_actor(model, {sb}, {"b"}, ActivityFilter{}).value();
  EXPECT_LT(angle_between(both.offset[hand], only_b.offset[hand]), 1e-12) << "LeftHand's offset is b's alone";
  for (int j = 0; j < static_cast<int>(both.offset.size()); ++j)
    if (j != hand && both.judged[j]) {
      EXPECT_GT(angle_between(both.offset[j], only_b.offset[j]), 0.0) << "both takes make the others";
    }
  const ActorCalibration only_a = calibrate_actor(model, {sa}, {"a"}, ActivityFilter{}).value();
  EXPECT_EQ(only_a.offset[hand].coeffs(), Quat::Identity().coeffs()) << "no take is left for it";
  EXPECT_TRUE(only_a.judged[hand]);
}

// Subject 16's walk and run, and another walk and run: the clips of kWalksAndRunsOf16, or none
// with `missing` the reading error when the real clips are not there.
const std::vector<std::string> kWalksAndRunsOf16 = {"16_15", "16_36", "16_21", "16_45"};
std::vector<Clip> walks_and_runs_of_16(std::string& missing) {
  std::vector<Clip> takes;
  for (const std::string& n : kWalksAndRunsOf16) {
    Result<Clip> c = read_bvh(testing::data_dir() + "/neutral/" + n + ".bvh");
    if (!c.ok()) {
      missing = c.message();
      return {};
    }
    takes.push_back(std::move(c).value());
  }
  return takes;
}

// Issue 26: a person's constant carries within a kind of motion, not across kinds. A made-up actor
// whose constant differs between walking and running (with_actor's two phases), calibrated on a
// walk and a run of CMU's subject 16: each frame of another walk and another run takes the
// constants of the takes it moves like, so both split close to how the subject's own takes split
// with the subject's own calibration on the same two takes, per joint: the run within 0.5 degrees
// (0.11 found), the walk within 2 (1.55: the motion features are scaled by their spread over both
// takes, so a walking frame sits about two standard deviations from the run and keeps some of its
// constant). One constant for both, the mean over both takes' frames, is nearly the walk's: the run
// misses by 36.
TEST(ActorCalibration, OnAWalkAndARunFollowsTheKindOfMotion) {
  std::string missing;
  const std::vector<Clip> takes = walks_and_runs_of_16(missing);
  if (takes.empty() && testing::data_is_optional()) GTEST_SKIP() << missing;
  ASSERT_FALSE(takes.empty()) << missing;
  const std::vector<std::string>& names = kWalksAndRunsOf16;
  const Decoupler model = shipped_model();
  const std::vector<int> global = model.global_joints(takes[0].skeleton);
  const SplitSettings plain{{}, false, {}};
  auto calibrated_on = [&](const Clip& walk, const Clip& run) {
    const std::vector<ClipSplit> s = {split_whole_clip(model, walk, {}, plain, "walk").value(),
                                      split_whole_clip(model, run, {}, plain, "run").value()};
    return calibrate_actor(model, s, {"walk", "run"}, ActivityFilter{}).value();
  };
  const ActorCalibration actor = calibrated_on(with_actor(takes[0], global, 0.0), with_actor(takes[1], global, 2.0));
  const ActorCalibration subject = calibrated_on(takes[0], takes[1]);
  ASSERT_EQ(actor.motion_features, actor_motion_features());
  ASSERT_EQ(actor.takes.size(), 2u);
  ASSERT_EQ(actor.takes[0].motion.size(), actor_motion_features().size());
  const ActorConstants follows = actor_constants(actor, model), constant{actor.offset, {}, {}};
  ASSERT_FALSE(follows.motion.empty());
  double worst_one = 0.0;  // over both takes: the mean constant sits nearer the take with more frames
  for (int k = 2; k < 4; ++k) {
    const double phase = k == 2 ? 0.0 : 2.0;
    auto joints = [&](const Clip& clip, const ActorConstants& a) {
      return activity_summary(split_whole_clip(model, clip, {}, SplitSettings{{}, true, a}, names[k]).value().layers);
    };
    const Clip disguised = with_actor(takes[k], global, phase);
    const std::vector<JointActivity> want = joints(takes[k], actor_constants(subject, model)), got = joints(disguised, follows),
                                     one = joints(disguised, constant);
    double worst = 0.0;
    for (std::size_t j = 0; j < want.size(); ++j) {
      worst = std::max(worst, std::abs(got[j].mean_angle - want[j].mean_angle));
      worst_one = std::max(worst_one, std::abs(one[j].mean_angle - want[j].mean_angle));
    }
    std::printf("[ motion ] %s: worst joint %.3f degrees off\n", names[k].c_str(), worst * kDegreesPerRadian);
    EXPECT_LT(worst * kDegreesPerRadian, k == 2 ? 2.0 : 0.5) << names[k];
  }
  EXPECT_GT(worst_one * kDegreesPerRadian, 3.0) << "one constant for both kinds";
  // The file keeps what the split follows: written and read back, the same constants every frame.
  const std::string path = testing::temp_path("actor-motion.yaml");
  ASSERT_TRUE(write_file_atomically(path, actor_yaml(actor)).ok());
  Result<ActorConstants> read = load_actor(path, model, takes[2].skeleton, names[2]);
  ASSERT_TRUE(read.ok()) << read.message();
  const ClipFeatures features = split_whole_clip(model, takes[2], {}, plain, names[2]).value().features;
  const std::vector<Quat> a = actor_per_frame(follows, features.values, features.frames, features.dimension),
                          b = actor_per_frame(read.value(), features.values, features.frames, features.dimension);
  ASSERT_EQ(a.size(), b.size());
  double differs = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) differs = std::max(differs, angle_between(a[i], b[i]));
  EXPECT_LT(differs, 1e-12);
}

// A split tells a clip that moves unlike every calibration take (issue 26: a walk calibrated on a
// run went from 1.13 to 4.35 degrees on the subject folds): calibrated on subject 16's walk 16_15,
// its run 16_45 warns, naming the clip and both speeds, and its walk 16_21 does not; calibrated on
// the walk and the run 16_36, neither does. The takes' speeds survive the file.
TEST(ActorCalibration, ASplitOfAClipUnlikeEveryTakeWarns) {
  std::string missing;
  const std::vector<Clip> takes = walks_and_runs_of_16(missing);
  if (takes.empty() && testing::data_is_optional()) GTEST_SKIP() << missing;
  ASSERT_FALSE(takes.empty()) << missing;
  const std::vector<std::string>& names = kWalksAndRunsOf16;
  const Decoupler model = shipped_model();
  const SplitSettings plain{{}, false, {}};
  auto file_of = [&](const std::vector<int>& on, const std::string& name) {
    std::vector<ClipSplit> s;
    std::vector<std::string> paths;
    for (const int k : on) s.push_back(split_whole_clip(model, takes[k], {}, plain, names[k]).value()), paths.push_back(names[k]);
    const ActorCalibration a = calibrate_actor(model, s, paths, ActivityFilter{}).value();
    const std::string path = testing::temp_path(name);
    EXPECT_TRUE(write_file_atomically(path, actor_yaml(a)).ok());
    const ActorCalibration read = read_actor(path).value();
    for (std::size_t t = 0; t < a.takes.size(); ++t) {
      EXPECT_GT(a.takes[t].speed, 0.0);
      EXPECT_NEAR(read.takes[t].speed, a.takes[t].speed, 1e-4) << "the file keeps each take's speed";
    }
    return path;
  };
  auto warning = [&](const std::string& actor, int k) {
    std::string said;
    const Result<ClipSplit> s =
        split_with_actor(model, takes[k], {}, actor, plain, names[k], [&](const std::string& line) { said += line; });
    EXPECT_TRUE(s.ok()) << s.message();
    return said;
  };
  const std::string walk = file_of({0}, "actor-walk.yaml"), both = file_of({0, 1}, "actor-walk-run.yaml");
  const std::string run_on_walk = warning(walk, 3);
  EXPECT_NE(run_on_walk.find("16_45 moves at "), std::string::npos) << run_on_walk;
  EXPECT_NE(run_on_walk.find("unlike every take"), std::string::npos) << run_on_walk;
  EXPECT_EQ(warning(walk, 2), "") << "a walk calibrated on a walk";
  EXPECT_EQ(warning(both, 3), "") << "a run calibrated on a walk and a run";
  EXPECT_EQ(warning(both, 2), "") << "a walk calibrated on a walk and a run";
}

// A person's model (runtime/adapt.h): adapted to one take of a made-up actor (constant offsets of
// up to 15 degrees on a CMU walk), it splits the same actor's other take nearer to neutral than
// the original take splits, and than a constant calibration does; it is an ordinary
// model file that checks against its own reference outputs, with only the output layer changed.
TEST(ActorAdaptation, AnotherTakeOfTheAdaptedPersonSplitsNearNeutral) {
  Result<std::pair<Clip, Clip>> walks = subject_02_walks();
  if (!walks.ok() && testing::data_is_optional()) GTEST_SKIP() << walks.message();
  ASSERT_TRUE(walks.ok()) << walks.message();
  const auto& [a, b] = walks.value();
  const Decoupler model = shipped_model();
  const std::vector<int> global = model.global_joints(a.skeleton);
  const Clip actor_a = with_actor(a, global), actor_b = with_actor(b, global);
  const ClipSplit take = split_whole_clip(model, actor_a, {}, SplitSettings{{}, false, {}}, "a").value();
  AdaptReport report;
  Result<ModelData> adapted = adapt_model(model, {&take}, AdaptSettings{}, model.model().storage, "adapted", "a", &report);
  ASSERT_TRUE(adapted.ok()) << adapted.message();
  EXPECT_EQ(report.frames, actor_a.num_frames);
  EXPECT_LT(report.after_deg, 0.5 * report.before_deg) << "the take's own B moves toward its O";
  const std::string bytes = encode_model(adapted.value(), model.model().storage);
  Result<Decoupler> person = Decoupler::from_bytes(bytes, "person.dcm");
  ASSERT_TRUE(person.ok()) << person.message();
  // The file keeps how fast the take moves (in the weights' float16), for the warnings of splits unlike it.
  ASSERT_EQ(person.value().adaptation_speeds().size(), 1u);
  EXPECT_NEAR(person.value().adaptation_speeds()[0], motion_speed(take_motion(take, model)), 1e-3);
  EXPECT_GT(person.value().adaptation_speeds()[0], 0.3) << "a walk";
  EXPECT_TRUE(model.adaptation_speeds().empty()) << "a trained model has none";
  EXPECT_LE(person.value().reference_error(), reference_tolerance(model.model().storage, Precision::kFloat32));
  const ModelData& before = model.model();
  ASSERT_EQ(adapted.value().tensors.size(), before.tensors.size() + 1) << "one tensor added: the takes' speeds";
  for (std::size_t t = 0; t < before.tensors.size(); ++t) {
    const bool output_layer = before.tensors[t].name.rfind(before.layers.back() + ".", 0) == 0;
    if (before.tensors[t].name == "reference.poses" || output_layer)
      EXPECT_NE(before.tensors[t].data, adapted.value().tensors[t].data) << before.tensors[t].name;
    else
      EXPECT_EQ(before.tensors[t].data, adapted.value().tensors[t].data) << before.tensors[t].name;
  }
  const double plain = mean_expression_deg(split_whole_clip(model, actor_b, {}, {}, "b").value());
  const double mine = mean_expression_deg(split_whole_clip(person.value(), actor_b, {}, {}, "b").value());
  const ActorCalibration actor = calibrate_actor(model, {take}, {"a"}, ActivityFilter{}).value();
  const double constant =
      mean_expression_deg(split_whole_clip(model, actor_b, {}, SplitSettings{{}, true, actor_constants(actor, model)}, "b").value());
  const double original = mean_expression_deg(split_whole_clip(model, b, {}, {}, "b").value());
  // Measured: 2.38 degrees plain, 1.45 the original take, 0.69 calibrated, 0.30 adapted (the
  // subject's own constant goes too, as a calibration of the original take would remove it).
  EXPECT_GT(plain, original + 0.5) << "the made-up actor's offsets fill E*";
  EXPECT_LT(mine, original);
  EXPECT_LT(mine, constant);
  // The same takes give the same file.
  EXPECT_EQ(
      encode_model(adapt_model(model, {&take}, AdaptSettings{}, model.model().storage, "adapted", "a").value(), model.model().storage),
      bytes);
}

// The hold on the weights: a very strong one leaves them as trained (the bias, the person's
// constant, still moves), and a strength that is not a finite positive number, or no frames, is a
// one-line error naming the source.
TEST(ActorAdaptation, TheStrengthHoldsTheWeightsAndBadSettingsAreRefused) {
  Result<std::pair<Clip, Clip>> walks = subject_02_walks();
  if (!walks.ok() && testing::data_is_optional()) GTEST_SKIP() << walks.message();
  ASSERT_TRUE(walks.ok()) << walks.message();
  const Decoupler model = shipped_model();
  const ClipSplit take = split_whole_clip(model, walks.value().first, {}, SplitSettings{{}, false, {}}, "a").value();
  AdaptReport held, loose;
  ASSERT_TRUE(adapt_model(model, {&take}, AdaptSettings{1e6}, WeightStorage::kFloat32, "", "a", &held).ok());
  ASSERT_TRUE(adapt_model(model, {&take}, AdaptSettings{1e-3}, WeightStorage::kFloat32, "", "a", &loose).ok());
  EXPECT_LT(held.weight_change, 1e-4);
  EXPECT_GT(loose.weight_change, 100 * held.weight_change);
  EXPECT_LT(loose.after_deg, held.after_deg);
  for (const double bad : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    Result<ModelData> r = adapt_model(model, {&take}, AdaptSettings{bad}, WeightStorage::kFloat32, "", "person.dcm");
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_EQ(r.message(), "person.dcm: error: the adaptation strength must be a finite number above 0");
  }
  Result<ModelData> none = adapt_model(model, {}, AdaptSettings{}, WeightStorage::kFloat32, "", "person.dcm");
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.message(), "person.dcm: error: no frames to adapt to");
}

// A mix may take each expression clip from its own performer's model (Python's Source, Blender's
// mix of two calibrated armatures): the layers combine joint by joint, E*_b B'_a with b split by
// the person's model, and a split by a model on another skeleton is refused with one line.
TEST(ActorAdaptation, AMixTakesAnExpressionClipSplitByItsPersonsModel) {
  Result<std::pair<Clip, Clip>> walks = subject_02_walks();
  if (!walks.ok() && testing::data_is_optional()) GTEST_SKIP() << walks.message();
  ASSERT_TRUE(walks.ok()) << walks.message();
  const auto [a, b] = match_timing(walks.value().first, walks.value().second, false, "b").value();  // trimmed to one length
  const Decoupler model = shipped_model();
  const SplitSettings unfixed{{}, false, {}};
  const ClipSplit take = split_whole_clip(model, b, {}, unfixed, "b").value();
  const Decoupler person =
      Decoupler::from_bytes(
          encode_model(adapt_model(model, {&take}, AdaptSettings{}, model.model().storage, "", "b").value(), model.model().storage),
          "person.dcm")
          .value();
  const ClipSplit sa = split_whole_clip(model, a, {}, unfixed, "a").value();
  const ClipSplit own = split_whole_clip(person, b, {}, unfixed, "b").value();
  const ClipSplit other = split_whole_clip(model, b, {}, unfixed, "b").value();
  const JointControl control = JointControl::all(a.num_joints(), model.global_joints(a.skeleton));
  Result<Clip> mixed = mix_splits(sa, {{&own, 1.0}}, control, false, "a");
  ASSERT_TRUE(mixed.ok()) << mixed.message();
  const int frames = a.num_frames;
  ASSERT_EQ(mixed.value().num_frames, frames);
  double worst = 0.0;
  for (int f = 0; f < frames; ++f)
    for (int j = 0; j < a.num_joints(); ++j) {
      if (!control.edited[j]) continue;
      const Quat want = own.layers.expression.rotation(f, j) * sa.layers.mechanics.rotation(f, j);
      worst = std::max(worst, angle_between(mixed.value().rotation(f, j), want));
    }
  EXPECT_LT(worst, 1e-9) << "E*_b B'_a, with b's E* from the person's model";
  EXPECT_GT(largest_difference(mixed.value(), mix_splits(sa, {{&other, 1.0}}, control, false, "a").value()), 1e-3)
      << "the person's model gives b another expression";
  ClipSplit renamed = own;
  renamed.layers.mechanics.skeleton.joints[3].name = "Knee";
  Result<Clip> refused = mix_splits(sa, {{&renamed, 1.0}}, control, false, "a");
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.message(), "a: error: an expression clip was split by a model on another skeleton than the mechanics clip's");
  Result<Clip> blended = blend_splits(sa, renamed, BlendWindows{}, false, "a");
  ASSERT_FALSE(blended.ok());
  EXPECT_EQ(blended.message(), "a: error: clip B was split by a model on another skeleton than clip A's");
}

// A take's speed is measured as a split measures a clip's: over every frame, also when the
// calibration samples a long take's frames for its means (kCalibrationFramesPerTake), so a split
// of the calibration take itself moves at exactly the take's speed.
TEST(ActorCalibration, ATakesSpeedIsTheSpeedASplitOfItMeasures) {
  synth::CorpusOptions options;
  options.seconds = 40.0;
  options.fps = 120.0;  // 4800 frames: the means take every second frame
  int walk = 0;         // the first walk of the corpus (the clips cycle through stands, turns, walks, ...)
  while (walk < 20 && synth::make_corpus_clip(options, walk).program != synth::MechanicsProgram::Walk) ++walk;
  ASSERT_LT(walk, 20) << "no walk in the corpus";
  const Clip take = synth::make_corpus_clip(options, walk).original;
  ASSERT_GT(take.num_frames, kCalibrationFramesPerTake);
  const Decoupler model = shipped_model();
  const ClipSplit split = split_whole_clip(model, take, {}, SplitSettings{{}, false, {}}, "long.bvh").value();
  const ActorCalibration a = calibrate_actor(model, {&split}, {"long.bvh"}, ActivityFilter{}).value();
  EXPECT_GT(a.takes[0].speed, 0.1);
  EXPECT_NEAR(a.takes[0].speed, motion_speed(take_motion(split, model)), 1e-12);
}

// Unlike means apart by both the ratio and the margin, from every take.
TEST(ActorCalibration, UnlikeEveryTakeNeedsTheRatioAndTheMarginFromEach) {
  ActorConstants actor;
  actor.offset = {Quat::Identity()};
  actor.take_speeds = {0.8};
  EXPECT_EQ(unlike_every_take(actor, 1.5, "clip"), "");  // within the ratio
  EXPECT_NE(unlike_every_take(actor, 1.7, "clip"), "");  // 2.1 times and 0.9 faster
  EXPECT_NE(unlike_every_take(actor, 0.3, "clip"), "");  // 2.7 times slower, by 0.5
  actor.take_speeds = {0.1};
  EXPECT_EQ(unlike_every_take(actor, 0.3, "clip"), "") << "three times, but within the margin: both stand";
  actor.take_speeds = {0.8, 2.0};
  EXPECT_EQ(unlike_every_take(actor, 3.5, "clip"), "") << "like the second take";
  EXPECT_NE(unlike_every_take(actor, 4.5, "clip").find("(0.80, 2.00)"), std::string::npos) << "names every take's speed";
  actor.take_speeds = {};
  EXPECT_EQ(unlike_every_take(actor, 4.0, "clip"), "") << "speeds not known";
  // A person's model, by the same rule; both warnings together where both apply.
  EXPECT_EQ(unlike_every_adaptation_take({0.8}, 1.5, "clip"), "");
  EXPECT_EQ(unlike_every_adaptation_take({}, 4.0, "clip"), "") << "a trained model";
  EXPECT_EQ(unlike_every_adaptation_take({0.8, 2.0}, 4.5, "run.bvh")
                .rfind("run.bvh moves at 4.50 actor heights a second, unlike every "
                       "take the model was adapted to (0.80, 2.00)",
                       0),
            0u);
  actor.take_speeds = {0.8};
  EXPECT_EQ(motion_warnings(actor, {0.7}, 2.5, "clip").size(), 2u);
  const std::vector<std::string> same = motion_warnings(actor, {0.8004}, 2.5, "clip");  // calibrated on the adaptation's take
  ASSERT_EQ(same.size(), 1u) << "one line when the calibration and the model were made on the same takes";
  EXPECT_NE(same[0].find("the model was adapted to"), std::string::npos);
  EXPECT_EQ(motion_warnings(ActorConstants{}, {0.7}, 2.5, "clip").size(), 1u) << "a person's model without a calibration";
  EXPECT_TRUE(motion_warnings(actor, {0.7}, 1.0, "clip").empty());
}

// The blend itself: a frame at a take's motion takes that take's constants, one between two takes
// at equal distance takes their mean, and a calibration without motion keys its one constant.
TEST(ActorCalibration, EachFrameTakesTheConstantsOfTheTakesItMovesLike) {
  const Quat a(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitX())), b(Eigen::AngleAxisd(-0.4, Eigen::Vector3d::UnitX()));
  ActorConstants actor;
  actor.offset = {Quat::Identity(), Quat::Identity()};
  actor.motion.columns = {1};
  actor.motion.scale = {0.5};
  actor.motion.centre = {{0.0}, {4.0}};  // 8 standard deviations apart
  actor.motion.offset = {{Quat::Identity(), a}, {Quat::Identity(), b}};
  std::vector<double> weights(2);
  std::vector<Quat> out(2);
  auto at = [&](float x) {
    const float features[2] = {123.0f, x};  // column 0 is not a motion feature: never read
    actor_at(actor, features, weights.data(), out.data());
    return out[1];
  };
  EXPECT_LT(angle_between(at(0.0f), a), 1e-9);
  EXPECT_LT(angle_between(at(4.0f), b), 1e-9);
  EXPECT_LT(angle_between(at(2.0f), Quat::Identity()), 1e-9);  // halfway: the mean of a and b
  EXPECT_LT(angle_between(at(1.0f), a), 0.4 * 1e-3);           // 2 sd from a, 6 from b: exp(-16) of b
  EXPECT_EQ(out[0].coeffs(), Quat::Identity().coeffs());
  actor.motion = {};
  EXPECT_EQ(at(4.0f).coeffs(), Quat::Identity().coeffs()) << "without keys, the overall constant";
}

TEST(FingerPosture, TheFingersConstantIsTheTakesOwnAndNothingElseMoves) {
  // CMU's finger channels are posture (experiments/generalisation/posture.md): a take of another
  // person is this one with other constant finger turns. With --finger-posture take (the default)
  // those leave E* alone; every other joint splits exactly as with --finger-posture model.
  const std::vector<std::string> clips = testing::real_clips("neutral");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  const Decoupler model = shipped_model();
  const Clip clip = read_bvh(clips.front()).value();
  const std::vector<int> fingers = finger_joints(clip.skeleton, model.global_joints(clip.skeleton));
  ASSERT_EQ(fingers.size(), 6u);
  Clip other = clip;
  for (const int j : fingers) {
    const Quat d(Eigen::AngleAxisd((10 + (3 * j) % 7) * kRadiansPerDegree, Eigen::Vector3d(1.0, 0.5 * j, -0.3).normalized()));
    for (int f = 0; f < other.num_frames; ++f) other.rotation(f, j) = (d * other.rotation(f, j)).normalized();
  }
  const SplitSettings take;
  EXPECT_TRUE(take.finger_posture_from_take) << "the default";
  SplitSettings predicted;
  predicted.finger_posture_from_take = false;
  const ClipSplit mine = split_whole_clip(model, clip, {}, take, "a").value();
  const ClipSplit theirs = split_whole_clip(model, other, {}, take, "b").value();
  const ClipSplit plain = split_whole_clip(model, other, {}, predicted, "b").value();
  const std::vector<JointActivity> a = activity_summary(mine.layers), b = activity_summary(theirs.layers),
                                   without = activity_summary(plain.layers);
  for (const int j : fingers) {
    EXPECT_LT(std::abs(a[j].mean_angle - b[j].mean_angle) * kDegreesPerRadian, 0.5) << clip.skeleton.joints[j].name;
    EXPECT_LT(b[j].mean_angle * kDegreesPerRadian, 1.0) << clip.skeleton.joints[j].name << ": the take's own posture is left in B'";
  }
  double finger_plain = 0.0;
  for (const int j : fingers) finger_plain = std::max(finger_plain, without[j].mean_angle * kDegreesPerRadian);
  EXPECT_GT(finger_plain, 5.0) << "without the option the turned fingers fill E*";
  for (int j = 0; j < clip.num_joints(); ++j) {
    if (std::find(fingers.begin(), fingers.end(), j) != fingers.end()) continue;
    EXPECT_EQ(b[j].mean_angle, without[j].mean_angle) << clip.skeleton.joints[j].name;
  }
  // The layers still compose to the input on every joint the model splits.
  const std::vector<int> global = model.global_joints(clip.skeleton);
  double composed = 0.0;
  for (std::size_t i = 0; i < other.rotations.size(); ++i)
    if (std::find(global.begin(), global.end(), static_cast<int>(i % other.num_joints())) == global.end())
      composed = std::max(composed, angle_between(theirs.layers.expression.rotations[i] * theirs.layers.mechanics.rotations[i],
                                                  theirs.mapped.clip.rotations[i]));
  EXPECT_LT(composed, 1e-9);
}

TEST(FingerPosture, EachFramesConstantIsTheMeanOfTheTakeSoFar) {
  // The running mean makes the offline split causal, so a stream gives the same layers: at frame
  // f a finger's constant is the mean of its raw residual over frames 0..f. Split the first f + 1
  // frames with that mean as an actor constant and the finger's E* at f is the same.
  const std::vector<std::string> clips = testing::real_clips("expressive");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  const Decoupler model = shipped_model();
  const Clip clip = read_bvh(clips.front()).value();
  const ClipSplit running = split_whole_clip(model, clip, {}, SplitSettings{}, "a").value();
  const std::vector<int> fingers = finger_joints(clip.skeleton, model.global_joints(clip.skeleton));
  ASSERT_FALSE(fingers.empty());
  const std::vector<int> global = model.global_joints(clip.skeleton);
  for (const int f : {0, 37, clip.num_frames - 1}) {
    std::vector<Quat> actor(clip.num_joints(), Quat::Identity());
    for (const int j : fingers) {
      std::vector<Quat> residuals;
      for (int k = 0; k <= f; ++k) residuals.push_back(raw_residual(clip.rotation(k, j), running.layers.network.rotation(k, j)));
      actor[j] = mean_rotation(residuals.data(), static_cast<int>(residuals.size()));
    }
    const ClipLayers fixed = split_clip(clip, running.layers.network.rotations, global, ActivityFilter{}, actor);
    for (const int j : fingers) {
      EXPECT_LT(angle_between(fixed.expression.rotation(f, j), running.layers.expression.rotation(f, j)), 1e-9)
          << "frame " << f << ", " << clip.skeleton.joints[j].name;
    }
    if (f == 0) {
      for (const int j : fingers)
        EXPECT_LT(quat_angle(running.layers.expression.rotation(0, j)), 1e-9) << "the first frame is its own mean";
    }
  }
}

}  // namespace
}  // namespace decouple
