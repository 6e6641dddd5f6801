// Dynamics features on constructed motion with known answers, the footstep detector on the
// synthetic corpus, pose vectors, and offline == streaming on every real clip.

#include "features/clip_features.h"
#include "motion/bvh.h"
#include "synth/actor.h"
#include "synth/corpus.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <set>

#include <cstring>
#include <map>

namespace decouple {
namespace {

// A CMU-layout actor standing in the rest pose, its toes on y = 0.
struct Standing {
  Skeleton skeleton = synth::make_cmu_skeleton(synth::ActorShape{});
  FeatureSettings settings;
  ActorScale scale = rest_actor_scale(skeleton, settings).value();
  double root_height = scale.hips_height;  // the rest pose's lowest point (the toes) on the floor

  Clip clip(int frames, double fps) const {
    Clip c = Clip::make(skeleton, frames, 1.0 / fps);
    for (int f = 0; f < frames; ++f) c.set_local_translation(f, 0, Eigen::Vector3d(0, root_height, 0));
    return c;
  }
  FeatureExtractor extractor(const FeatureSettings& s, double fps) const {
    return FeatureExtractor::create(s, skeleton, 1.0 / fps, 0.0, scale).value();
  }
};

// Runs `clip` through `x` and returns the features, [frames][dimension].
std::vector<std::vector<float>> run(FeatureExtractor& x, const Clip& clip) {
  std::vector<std::vector<float>> out(clip.num_frames, std::vector<float>(x.dimension()));
  for (int f = 0; f < clip.num_frames; ++f)
    x.push(&clip.rotations[static_cast<std::size_t>(f) * clip.num_joints()],
           clip.translations.data() + static_cast<std::size_t>(f) * clip.num_translated, out[f].data());
  return out;
}

int index_of(const FeatureSettings& s, const std::string& name) {
  const auto names = s.names();
  const auto it = std::find(names.begin(), names.end(), name);
  EXPECT_NE(it, names.end()) << name;
  return static_cast<int>(it - names.begin());
}

TEST(FeatureSettings, NamesAndDimensionFollowTheSwitches) {
  FeatureSettings s;
  EXPECT_EQ(s.dimension(), 19);
  EXPECT_EQ(s.names().front(), "hips_velocity.x");
  EXPECT_EQ(s.names().back(), "thigh_right.z");
  // Every name once, the axes in order (GCC 12.2 with -march=native's own tuning miscompiled
  // this loop into x, z, z on Intel server CPUs; CMakeLists.txt builds with -mtune=generic).
  const std::vector<std::string> names = s.names();
  EXPECT_EQ(std::vector<std::string>(names.begin(), names.begin() + 6),
            (std::vector<std::string>{"hips_velocity.x", "hips_velocity.y", "hips_velocity.z", "hips_velocity_average.x",
                                      "hips_velocity_average.y", "hips_velocity_average.z"}));
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()).size(), names.size());
  s.thigh_orientation = false;
  s.air_time = false;
  EXPECT_EQ(s.dimension(), 9);
  FeatureSettings none;
  none.hips_velocity = none.hips_velocity_average = none.footsteps = none.air_time = none.hips_height = none.thigh_orientation = false;
  EXPECT_FALSE(none.validate().ok());
  FeatureSettings bad;
  bad.contact_speed = -1;
  EXPECT_NE(bad.validate().message().find("features.contact_speed"), std::string::npos);
}

TEST(Features, ContactScoringAgainstPlannedContacts) {
  const synth::CorpusClip c = synth::make_corpus_clip(synth::CorpusOptions{}, 0);
  Result<ClipFeatures> f = extract_clip_features(c.original, FeatureSettings{});
  ASSERT_TRUE(f.ok()) << f.message();
  std::string csv = "frame,left,right\n";
  for (int i = 0; i < c.original.num_frames; ++i)
    csv +=
        std::to_string(i) + "," + std::to_string(c.mechanics.contact[2 * i]) + "," + std::to_string(c.mechanics.contact[2 * i + 1]) + "\n";
  Result<ContactAgreement> score = score_contacts(f.value(), FeatureSettings{}, csv, "c.csv");
  ASSERT_TRUE(score.ok()) << score.message();
  EXPECT_EQ(score.value().total, 2L * c.original.num_frames);
  EXPECT_GT(score.value().agree, score.value().total * 9 / 10);
  const auto down = contact_fractions(f.value(), FeatureSettings{});
  ASSERT_TRUE(down.has_value());
  EXPECT_GT((*down)[0], 0.2);
  EXPECT_EQ(score_contacts(f.value(), FeatureSettings{}, "frame,left,right\n0;1;1\n", "c.csv").message(),
            "c.csv:2: error: expected frame,left,right");
  FeatureSettings no_feet;
  no_feet.footsteps = false;
  EXPECT_FALSE(contact_fractions(f.value(), no_feet).has_value());
}

TEST(Features, HipsVelocityAtAKnownSpeedDividedByHeight) {
  const Standing st;
  const double fps = 60.0, speed = 150.0;  // cm/s along +X, facing +Z
  Clip c = st.clip(90, fps);
  for (int f = 0; f < c.num_frames; ++f) c.set_local_translation(f, 0, Eigen::Vector3d(speed * f / fps, st.root_height, 0));
  FeatureExtractor x = st.extractor(st.settings, fps);
  const auto v = run(x, c);
  const int vx = index_of(st.settings, "hips_velocity.x"), ax = index_of(st.settings, "hips_velocity_average.x");
  EXPECT_EQ(v[0][vx], 0.0f);  // no history yet
  for (int f = 1; f < c.num_frames; ++f) {
    EXPECT_NEAR(v[f][vx], speed / st.scale.height, 1e-5) << f;
    EXPECT_NEAR(v[f][vx + 1], 0.0, 1e-6);
    EXPECT_NEAR(v[f][vx + 2], 0.0, 1e-6);
    EXPECT_NEAR(v[f][ax], speed / st.scale.height, 1e-5) << f;
  }
}

TEST(Features, NinetyDegreeTurnGivesTheSameHeadingFrameVelocity) {
  const Standing st;
  const double fps = 60.0, speed = 120.0;
  Clip a = st.clip(60, fps), b = st.clip(60, fps);
  const Quat turn = quat_from_axis_angle(Axis::Y, kPi / 2);  // facing +X
  for (int f = 0; f < 60; ++f) {
    const Eigen::Vector3d step(speed * f / fps, 0, 0);
    a.set_local_translation(f, 0, step + Eigen::Vector3d(0, st.root_height, 0));
    b.set_local_translation(f, 0, turn * step + Eigen::Vector3d(0, st.root_height, 0));
    b.rotation(f, 0) = turn;
  }
  FeatureExtractor xa = st.extractor(st.settings, fps), xb = st.extractor(st.settings, fps);
  const auto fa = run(xa, a), fb = run(xb, b);
  for (int f = 0; f < 60; ++f)
    for (int d = 0; d < xa.dimension(); ++d) ASSERT_NEAR(fa[f][d], fb[f][d], 1e-5) << "frame " << f << " " << st.settings.names()[d];

  FeatureSettings world = st.settings;
  world.heading_frame = false;
  FeatureExtractor xw = st.extractor(world, fps);
  const auto fw = run(xw, b);
  const int vx = index_of(world, "hips_velocity.x");
  EXPECT_NEAR(fw[30][vx], 0.0, 1e-5);
  EXPECT_NEAR(fw[30][vx + 2], -speed / st.scale.height, 1e-5);  // +X turned by 90 degrees about Y is -Z
}

TEST(Features, AverageWindowIsInSeconds) {
  const Standing st;
  for (double fps : {60.0, 30.0}) {
    const int window = static_cast<int>(std::lround(fps / 3.0));  // 20 at 60 Hz, 10 at 30 Hz
    Clip c = st.clip(100, fps);
    const double speed = 90.0;
    for (int f = 0; f < 100; ++f) c.set_local_translation(f, 0, Eigen::Vector3d(f <= 50 ? 0.0 : speed * (f - 50) / fps, st.root_height, 0));
    FeatureExtractor x = st.extractor(st.settings, fps);
    const auto v = run(x, c);
    const int ax = index_of(st.settings, "hips_velocity_average.x");
    const double full = speed / st.scale.height;
    EXPECT_NEAR(v[50 + window / 2][ax], 0.5 * full, 1e-5) << fps;
    EXPECT_NEAR(v[50 + window][ax], full, 1e-5) << fps;
    EXPECT_LT(v[50 + window - 1][ax], full - 1e-3) << fps;
  }
}

TEST(Features, FootPlacedAndLiftedAtKnownFrames) {
  // The left thigh swings 60 degrees forward over frames 30..49 (the foot leaves the floor), then
  // comes back at frame 50.
  const Standing st;
  const double fps = 60.0, dt = 1.0 / fps;
  Clip c = st.clip(90, fps);
  const int thigh = st.skeleton.find("LeftUpLeg");
  for (int f = 30; f < 50; ++f) c.rotation(f, thigh) = quat_from_axis_angle(Axis::X, -kPi / 3);
  FeatureExtractor x = st.extractor(st.settings, fps);
  const auto v = run(x, c);
  const int left = index_of(st.settings, "contact.left"), right = left + 1;
  const int air = index_of(st.settings, "air_time.left");
  for (int f = 0; f < 90; ++f) {
    // The filter needs two frames to change state: contact ends at 31, returns at 52 (at 50 the
    // foot still moves fast; 51 is the first frame at rest).
    const float expected = (f >= 31 && f <= 51) ? 0.0f : 1.0f;
    EXPECT_EQ(v[f][left], expected) << "frame " << f;
    EXPECT_EQ(v[f][right], 1.0f) << "frame " << f;
  }
  EXPECT_NEAR(v[31][air], dt, 1e-6);
  EXPECT_NEAR(v[40][air], 10 * dt, 1e-6);
  EXPECT_EQ(v[52][air], 0.0f);
  EXPECT_EQ(v[20][air + 1], 0.0f);
}

TEST(Features, AirTimeIsCapped) {
  const Standing st;
  FeatureSettings s = st.settings;
  s.air_time_cap_s = 0.25;
  Clip c = st.clip(60, 60.0);
  for (int f = 0; f < 60; ++f) c.set_local_translation(f, 0, Eigen::Vector3d(0, st.root_height + 50.0, 0));  // floating
  FeatureExtractor x = st.extractor(s, 60.0);
  const auto v = run(x, c);
  EXPECT_FLOAT_EQ(v[59][index_of(s, "air_time.left")], 0.25f);
  EXPECT_EQ(v[59][index_of(s, "contact.left")], 0.0f);
}

TEST(Features, CrouchToAKnownHeight) {
  const Standing st;
  Clip c = st.clip(3, 60.0);
  c.set_local_translation(1, 0, Eigen::Vector3d(0, 0.5 * st.scale.hips_height, 0));
  c.set_local_translation(2, 0, Eigen::Vector3d(0, 1.1 * st.scale.hips_height, 0));  // tiptoe
  FeatureExtractor x = st.extractor(st.settings, 60.0);
  const auto v = run(x, c);
  const int h = index_of(st.settings, "hips_height");
  EXPECT_NEAR(v[0][h], 1.0, 1e-6);
  EXPECT_NEAR(v[1][h], 0.5, 1e-6);
  EXPECT_NEAR(v[2][h], 1.1, 1e-6);
}

TEST(Features, ThighOrientationInTheHeadingFrame) {
  const Standing st;
  Clip c = st.clip(2, 60.0);
  const Quat flex = quat_from_axis_angle(Axis::X, -0.5);
  const Quat turn = quat_from_axis_angle(Axis::Y, 1.2);
  c.rotation(0, st.skeleton.find("LeftUpLeg")) = flex;
  c.rotation(1, 0) = turn;  // the whole body turned: same heading-frame thigh
  c.rotation(1, st.skeleton.find("LeftUpLeg")) = flex;
  FeatureExtractor x = st.extractor(st.settings, 60.0);
  const auto v = run(x, c);
  const int t = index_of(st.settings, "thigh_left.w");
  for (int f = 0; f < 2; ++f) {
    EXPECT_NEAR(v[f][t], flex.w(), 1e-6);
    EXPECT_NEAR(v[f][t + 1], flex.x(), 1e-6);
    EXPECT_NEAR(v[f][t + 2], 0.0, 1e-6);
    EXPECT_NEAR(v[f][t + 4], 1.0, 1e-6);  // right thigh at rest
  }
}

TEST(Features, FloorIsEstimatedPerClip) {
  const Standing st;
  Clip c = st.clip(100, 60.0);
  Clip raised = c;
  for (int f = 0; f < 100; ++f) raised.set_local_translation(f, 0, c.root_position(f) + Eigen::Vector3d(0, 7.0, 0));
  const double floor = estimate_floor_height(c, st.settings), floor_raised = estimate_floor_height(raised, st.settings);
  EXPECT_NEAR(floor_raised - floor, 7.0, 1e-9);
  Result<ClipFeatures> a = extract_clip_features(c, st.settings), b = extract_clip_features(raised, st.settings);
  ASSERT_TRUE(a.ok() && b.ok());
  for (std::size_t i = 0; i < a.value().values.size(); ++i) ASSERT_NEAR(a.value().values[i], b.value().values[i], 1e-5);
}

TEST(ContactFilter, RemovesOneFrameFlickers) {
  ContactFilter filter(2);
  const std::vector<int> raw = {1, 1, 0, 1, 1, 0, 0, 0, 1, 0, 0, 1, 1, 1};
  const std::vector<int> want = {1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 1, 1};
  for (std::size_t i = 0; i < raw.size(); ++i) EXPECT_EQ(filter.update(raw[i]), want[i] != 0) << i;
}

TEST(Features, MissingJointsAndLyingRestPoseAreClearErrors) {
  Standing st;
  FeatureSettings s;
  s.joints.left_toe = "LeftToe";
  Result<FeatureExtractor> x = FeatureExtractor::create(s, st.skeleton, 1.0 / 60, 0.0, st.scale);
  ASSERT_FALSE(x.ok());
  EXPECT_NE(x.message().find("'LeftToe' (features.joints.left_toe)"), std::string::npos) << x.message();
  Skeleton lying = st.skeleton;
  for (Joint& j : lying.joints) j.offset = Eigen::Vector3d(j.offset.norm(), 0, 0);
  EXPECT_FALSE(rest_actor_scale(lying, s).ok());
}

TEST(FootstepDetector, AccuracyOnTheSyntheticCorpusAbove95Percent) {
  synth::CorpusOptions o;  // the default corpus: 40 neutral + 20 expressive clips of 10 s at 60 Hz
  const FeatureSettings s;
  const int left = index_of(s, "contact.left");
  std::map<std::string, std::pair<long, long>> per_program;
  long agree = 0, total = 0;
  for (int i = 0; i < o.neutral + o.expressive; ++i) {
    const synth::CorpusClip c = synth::make_corpus_clip(o, i);
    Result<ClipFeatures> f = extract_clip_features(c.original, s);
    ASSERT_TRUE(f.ok()) << f.message();
    auto& p = per_program[std::string(synth::program_name(c.program))];
    for (int fr = 0; fr < f.value().frames; ++fr)
      for (int k = 0; k < 2; ++k) {
        const bool ok = (f.value().values[static_cast<std::size_t>(fr) * f.value().dimension + left + k] > 0.5f) ==
                        (c.mechanics.contact[2 * fr + k] != 0);
        agree += ok;
        p.first += ok;
        ++total;
        ++p.second;
      }
  }
  const double accuracy = static_cast<double>(agree) / total;
  std::printf("footstep accuracy on the synthetic corpus: %.2f%% of %ld foot-frames\n", 100.0 * accuracy, total);
  for (const auto& [program, counts] : per_program) std::printf("  %-10s %.2f%%\n", program.c_str(), 100.0 * counts.first / counts.second);
  EXPECT_GT(accuracy, 0.95);
}

TEST(PoseVectors, LayoutSkipsHipsAndUsesTheCanonicalHemisphere) {
  const Standing st;
  Clip c = st.clip(2, 60.0);
  c.rotation(0, 3) = Quat(-quat_from_axis_angle(Axis::Z, 0.3).coeffs());  // the negative twin
  c.rotation(1, 3) = quat_from_axis_angle(Axis::Z, 0.3);
  const PoseLayout layout = PoseLayout::for_skeleton(c.skeleton);
  EXPECT_EQ(layout.joints.size(), 30u);
  EXPECT_EQ(layout.joints.front(), "LHipJoint");
  EXPECT_EQ(layout.names()[0], "LHipJoint.w");
  EXPECT_EQ(layout.dimension(), 120);
  const std::vector<float> p = pose_vectors(c, layout);
  const int at = 4 * 2;  // joint 3 is the third entry of the layout
  for (int k = 0; k < 4; ++k) EXPECT_EQ(p[at + k], p[120 + at + k]);
  EXPECT_GT(p[at], 0.0f);
  EXPECT_FLOAT_EQ(p[0], 1.0f);  // identity is (1, 0, 0, 0)
}

// Joint maps for the two skeletons in ../shared/mocap.
FeatureSettings settings_for(const Skeleton& s) {
  FeatureSettings f;
  if (s.find("UpperLeg_L") >= 0) {  // Bandai Namco
    f.joints = {"Hips", "Head", "UpperLeg_L", "UpperLeg_R", "Foot_L", "Foot_R", "Toes_L", "Toes_R"};
  }
  return f;
}

TEST(RealClipFeatures, OfflineEqualsStreamingToTheBitOnEveryClip) {
  const auto clips = testing::real_clips();
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  for (const std::string& path : clips) {
    Result<Clip> r = read_bvh(path);
    ASSERT_TRUE(r.ok()) << r.message();
    const Clip& clip = r.value();
    const FeatureSettings s = settings_for(clip.skeleton);
    Result<ClipFeatures> offline = extract_clip_features(clip, s);
    ASSERT_TRUE(offline.ok()) << path << ": " << offline.message();
    // A live feed: each frame copied into the caller's own small buffers before it is pushed.
    Result<FeatureExtractor> x =
        FeatureExtractor::create(s, clip.skeleton, clip.frame_time, offline.value().floor_height, offline.value().scale);
    ASSERT_TRUE(x.ok()) << x.message();
    std::vector<Quat> rotations(clip.num_joints());
    std::vector<Eigen::Vector3d> translations(std::max(1, clip.num_translated));
    std::vector<float> live(x.value().dimension());
    for (int f = 0; f < clip.num_frames; ++f) {
      for (int j = 0; j < clip.num_joints(); ++j) rotations[j] = clip.rotation(f, j);
      for (int t = 0; t < clip.num_translated; ++t)
        translations[t] = clip.translations[static_cast<std::size_t>(f) * clip.num_translated + t];
      x.value().push(rotations.data(), translations.data(), live.data());
      ASSERT_EQ(std::memcmp(live.data(), &offline.value().values[static_cast<std::size_t>(f) * live.size()], live.size() * sizeof(float)),
                0)
          << path << " frame " << f;
    }
  }
}

TEST(RealClipFeatures, AClipWithoutEndSitesMeasuresAsTall) {
  // glTF has no End Sites and Blender's exporters drop the BVH's: the same clip read from a .glb
  // must normalise its features by about the same height, or every layer of its split moves.
  const auto clips = testing::real_clips("neutral");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  for (const std::string& path : clips) {
    Result<Clip> r = read_bvh(path);
    ASSERT_TRUE(r.ok()) << r.message();
    Clip bare = r.value();
    for (Joint& j : bare.skeleton.joints) j.end_site.reset();
    const FeatureSettings s;
    const double with = rest_actor_scale(r.value().skeleton, s).value().height;
    const ActorScale without = rest_actor_scale(bare.skeleton, s).value();
    EXPECT_NEAR(without.height / with, 1.0, 0.01) << path;
    EXPECT_EQ(without.hips_height, rest_actor_scale(r.value().skeleton, s).value().hips_height) << path;
    Result<ActorScale> measured = estimate_actor_scale(bare, s, estimate_floor_height(bare, s));
    ASSERT_TRUE(measured.ok()) << measured.message();
    EXPECT_EQ(measured.value().height, without.height) << path;
  }
}

TEST(RealClipFeatures, WalkingClipsLookLikeWalking) {
  const auto clips = testing::real_clips("neutral");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  Result<Clip> r = read_bvh(clips.front());  // 02_01: a forward walk
  ASSERT_TRUE(r.ok());
  const FeatureSettings s;
  Result<ClipFeatures> f = extract_clip_features(r.value(), s);
  ASSERT_TRUE(f.ok()) << f.message();
  const int d = f.value().dimension, left = index_of(s, "contact.left"), h = index_of(s, "hips_height");
  const int vz = index_of(s, "hips_velocity_average.z");
  double down = 0, height = 0, forward = 0;
  const int n = f.value().frames;
  for (int i = 0; i < n; ++i) {
    down += 0.5 * (f.value().values[i * d + left] + f.value().values[i * d + left + 1]) / n;
    height += f.value().values[i * d + h] / n;
    forward += f.value().values[i * d + vz] / n;
  }
  EXPECT_GT(down, 0.45);  // walking: each foot down ~60% of the time
  EXPECT_LT(down, 0.8);
  EXPECT_NEAR(height, 1.0, 0.1);
  EXPECT_GT(forward * f.value().scale.height / 100.0, 0.8);  // m/s, forward in the heading frame
}

}  // namespace
}  // namespace decouple
