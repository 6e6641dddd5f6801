// The runtime's one pipeline: the whole-clip split (runtime/clip_split.h) against the steps it is
// made of, and the live session (runtime/live_session.h) against the whole-clip split, on the
// model's skeleton and on another rig.

#include "motion/bvh.h"
#include "runtime/clip_split.h"
#include "runtime/foot_fix.h"
#include "runtime/live_session.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <cmath>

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
  Result<ClipSplit> s = split_whole_clip(model, clip, {}, {}, clips.front());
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
  Result<ClipSplit> unfixed = split_whole_clip(model, clip, {}, SplitSettings{{}, false}, clips.front());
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

}  // namespace
}  // namespace decouple
