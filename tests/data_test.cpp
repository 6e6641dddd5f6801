// Strict YAML configs and data sets: key errors with lines and suggestions, globs, split, statistics
// on the training part only, the cache (and its staleness), T-pose trimming, the real data set.

#include "config/config_reader.h"
#include "core/file_io.h"
#include "data/config_readers.h"
#include "data/experiment.h"
#include "motion/bvh.h"
#include "synth/actor.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <set>

namespace decouple {
namespace {

Result<ConfigMap> parse(const std::string& yaml) { return ConfigMap::parse(yaml, "exp.yaml"); }

TEST(Config, UnknownKeyNamesLinePathAndNearestKey) {
  Result<ConfigMap> m = parse("data:\n  neutral:\n    frame_rat: 60\n");
  ASSERT_TRUE(m.ok());
  ConfigMap data = m.value().map("data");
  ConfigMap neutral = data.map("neutral");
  (void)neutral.number("frame_rate", 60, Range::closed(1, 1000));
  const Status st = m.value().finish();
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "exp.yaml:3: error: data.neutral.frame_rat: unknown key (did you mean 'frame_rate'?)");
}

TEST(Config, AKeyGivenTwiceIsAnErrorNotTheFirstSilently) {
  Result<ConfigMap> m = parse("network:\n  hidden: 300\n  hidden: 20\n");
  ASSERT_TRUE(m.ok());
  ConfigMap network = m.value().map("network");
  EXPECT_EQ(network.whole("hidden", 1, Range::closed(1, 4096)), 300);
  EXPECT_EQ(m.value().finish().message(), "exp.yaml:3: error: network.hidden: given twice (first on line 2)");
  Result<ConfigMap> top = parse("run: {seed: 1}\nnetwork: {hidden: 8}\nrun: {seed: 2}\n");
  ASSERT_TRUE(top.ok());
  (void)top.value().map("run").whole("seed", 0, Range::closed(0, 100));
  (void)top.value().map("network");
  EXPECT_EQ(top.value().finish().message(), "exp.yaml:3: error: run: given twice (first on line 1)");
}

TEST(Config, AListOrMappingAsAKeyIsAnErrorNotAnException) {
  // Found by fuzz_config: YAML's "? key" syntax allows non-scalar keys, and reading one as a
  // name threw out of finish().
  Result<ConfigMap> m = parse("features: {}\n? [a, b]\n: 5\n");
  ASSERT_TRUE(m.ok());
  (void)m.value().map("features");
  EXPECT_EQ(m.value().finish().message(), "exp.yaml:2: error: a key must be a plain name, not a list or a mapping");
  Result<ConfigMap> nested = parse("network:\n  ? {x: 1}\n  : 2\n");
  ASSERT_TRUE(nested.ok());
  (void)nested.value().map("network");
  EXPECT_EQ(nested.value().finish().message(), "exp.yaml:2: error: network: a key must be a plain name, not a list or a mapping");
}

TEST(Config, WrongTypeAndOutOfRangeNameTheKey) {
  Result<ConfigMap> m = parse("rate: fast\n");
  ASSERT_TRUE(m.ok());
  ConfigMap& c = m.value();
  (void)c.number("rate", 1, Range::closed(0, 10));
  EXPECT_EQ(c.finish().message(), "exp.yaml:1: error: rate: expected a number, found 'fast'");
  Result<ConfigMap> m2 = parse("count: 5000\n");
  (void)m2.value().whole("count", 1, Range::closed(0, 100));
  EXPECT_EQ(m2.value().finish().message(), "exp.yaml:1: error: count: must be in [0, 100], found 5000");
  Result<ConfigMap> m3 = parse("flag: maybe\n");
  (void)m3.value().boolean("flag", false);
  EXPECT_NE(m3.value().finish().message().find("flag: expected true or false"), std::string::npos);
  Result<ConfigMap> m4 = parse("mode: fancy\n");
  (void)m4.value().choice("mode", 0, {"clip", "frame"});
  EXPECT_EQ(m4.value().finish().message(), "exp.yaml:1: error: mode: must be one of clip, frame, found 'fancy'");
}

TEST(Config, InvalidYamlNamesTheLine) {
  Result<ConfigMap> m = parse("data:\n  neutral: [a, b\n");
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.message().rfind("exp.yaml:", 0), 0u) << m.message();
  EXPECT_NE(m.message().find("invalid YAML"), std::string::npos);
  EXPECT_FALSE(parse("- a\n- b\n").ok());  // not a mapping
}

TEST(Config, SetOverridesAnyKey) {
  Result<ConfigMap> m = parse("data:\n  split: {by: clip}\n");
  ASSERT_TRUE(m.value().apply_override("data.split.by=frame").ok());
  ASSERT_TRUE(m.value().apply_override("features.contact_speed=0.5").ok());
  EXPECT_FALSE(m.value().apply_override("novalue").ok());
  EXPECT_FALSE(m.value().apply_override("data.split.by.deeper=1").ok());
  ConfigMap root = m.value();
  EXPECT_EQ(root.map("data").map("split").text("by", "clip"), "frame");
  FeatureSettings features;
  ConfigMap features_map = root.map("features");
  read_settings(features_map, features);
  EXPECT_DOUBLE_EQ(features.contact_speed, 0.5);
}

TEST(Config, VariablesExpandWithDefaults) {
  ::setenv("DECOUPLE_TEST_VAR", "/x", 1);
  EXPECT_EQ(expand_variables("${DECOUPLE_TEST_VAR}/a"), "/x/a");
  EXPECT_EQ(expand_variables("${DECOUPLE_TEST_UNSET:-rel}/a"), "rel/a");
  EXPECT_EQ(expand_variables("plain"), "plain");
}

TEST(Config, EditDistance) {
  EXPECT_EQ(edit_distance("frame_rat", "frame_rate"), 1);
  EXPECT_EQ(edit_distance("", "abc"), 3);
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3);
}

// A folder of small synthetic BVH clips to use as "files on disk".
std::string clip_folder(int clips) {
  const std::string dir = testing::temp_path("clips");
  std::filesystem::create_directories(dir);
  synth::CorpusOptions o;
  o.neutral = clips;
  o.expressive = 0;
  o.seconds = 2.0;
  o.fps = 60.0;
  for (int i = 0; i < clips; ++i) {
    const synth::CorpusClip c = synth::make_corpus_clip(o, i);
    EXPECT_TRUE(write_bvh(c.original, dir + "/" + c.name + ".bvh").ok());
  }
  return dir;
}

std::string write_config(const std::string& yaml) {
  const std::string path = testing::temp_path("exp.yaml");
  EXPECT_TRUE(write_file_atomically(path, yaml).ok());
  return path;
}

Result<DataConfig> data_config(const std::string& path) {
  Result<ConfigMap> m = ConfigMap::load_file(path);
  if (!m) return Error{m.message()};
  DataConfig d;
  ConfigMap data = m.value().map("data");
  read_settings(data, d);
  DECOUPLE_RETURN_IF_ERROR(m.value().finish());
  DECOUPLE_RETURN_IF_ERROR(resolve_data_config(m.value().map("data"), d));
  return d;
}

TEST(DataConfig, GlobsResolveRelativeToTheConfigAndMissingOnesAreErrors) {
  const std::string dir = clip_folder(3);
  const std::string cfg =
      write_config("data:\n  root: " + dir + "\n  neutral:\n    clips: ['*.bvh']\n  unlabeled:\n    clips: ['synth_00[01]*.bvh']\n");
  Result<DataConfig> d = data_config(cfg);
  ASSERT_TRUE(d.ok()) << d.message();
  EXPECT_EQ(d.value().neutral.files.size(), 3u);
  EXPECT_EQ(d.value().unlabeled.files.size(), 2u);
  EXPECT_DOUBLE_EQ(d.value().unlabeled.frame_rate, 30.0);

  const std::string bad = write_config("data:\n  root: " + dir + "\n  neutral:\n    clips: ['nothing/*.bvh']\n");
  Result<DataConfig> e = data_config(bad);
  ASSERT_FALSE(e.ok());
  EXPECT_NE(e.message().find(":4: error: data.neutral.clips: 'nothing/*.bvh' matches no file"), std::string::npos) << e.message();
  const std::string typo =
      write_config("data:\n  neutral:\n    synthetic: {seed: 1}\n    frame_rte: 60\n  unlabeled:\n    synthetic: {}\n");
  Result<DataConfig> t = data_config(typo);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.message().find("data.neutral.frame_rte: unknown key (did you mean 'frame_rate'?)"), std::string::npos) << t.message();
}

SetSpec synthetic_spec(int neutral, double rate) {
  SetSpec s;
  s.name = "neutral";
  s.frame_rate = rate;
  SyntheticSource src;
  src.options.neutral = neutral;
  src.options.expressive = 2;
  src.options.seconds = 3.0;
  src.options.fps = 60.0;
  src.take = Take::kAll;
  s.synthetic = src;
  return s;
}

TEST(DataSet, SyntheticSourceSplitByClipKeepsClipsWhole) {
  const SetSpec spec = synthetic_spec(8, 60.0);
  SplitSpec split;
  Result<PreparedSet> r = prepare_set(spec, FeatureSettings{}, split, "");
  ASSERT_TRUE(r.ok()) << r.message();
  const PreparedSet& s = r.value();
  EXPECT_EQ(s.clips.size(), 10u);
  EXPECT_EQ(s.frames, 10 * 180);
  EXPECT_EQ(s.pose_dim(), 120);
  EXPECT_EQ(s.feature_dim(), 19);
  EXPECT_EQ(s.poses.size(), static_cast<std::size_t>(s.frames) * 120);
  int test_clips = 0;
  for (const auto& c : s.clips) {
    const int test = std::count(s.is_test.begin() + c.first_frame, s.is_test.begin() + c.first_frame + c.frames, 1);
    EXPECT_TRUE(test == 0 || test == c.frames) << c.source;
    test_clips += test > 0;
  }
  EXPECT_EQ(test_clips, 3);  // 30% of 10 clips
  // Deterministic, and the seed matters.
  Result<PreparedSet> again = prepare_set(spec, FeatureSettings{}, split, "");
  EXPECT_EQ(again.value().is_test, s.is_test);
  split.seed = 99;
  Result<PreparedSet> other = prepare_set(spec, FeatureSettings{}, split, "");
  EXPECT_NE(other.value().is_test, s.is_test);
}

TEST(DataSet, MirrorAddsEachClipsMirrorImageOnItsClipsSide) {
  SetSpec spec = synthetic_spec(6, 30.0);
  Result<PreparedSet> plain = prepare_set(spec, FeatureSettings{}, SplitSpec{}, "");
  spec.mirror = true;
  Result<PreparedSet> both = prepare_set(spec, FeatureSettings{}, SplitSpec{}, "");
  ASSERT_TRUE(plain.ok() && both.ok()) << plain.message() << both.message();
  const PreparedSet& p = plain.value();
  const PreparedSet& b = both.value();
  ASSERT_EQ(b.clips.size(), 2 * p.clips.size());
  EXPECT_EQ(b.frames, 2 * p.frames);
  EXPECT_NE(b.key, p.key);  // a cached set without mirror images is not reused
  std::map<std::string, int> side;
  for (const auto& c : b.clips) {
    const int test = b.is_test[c.first_frame];
    const auto [it, fresh] = side.emplace(clip_file(c.source), test);
    EXPECT_TRUE(fresh || it->second == test) << c.source << " is not on its clip's side";
  }
  EXPECT_EQ(b.clips[p.clips.size()].source, p.clips[0].source + "#mirrored");
  EXPECT_EQ(clip_subject(b.clips[p.clips.size()].source), clip_subject(p.clips[0].source));
  // The mirror image is another motion: its pose rows differ from its clip's.
  const std::size_t row = b.pose_names.size();
  const std::vector<float> first(b.poses.begin(), b.poses.begin() + row);
  const std::size_t at = static_cast<std::size_t>(b.clips[p.clips.size()].first_frame) * row;
  const std::vector<float> image(b.poses.begin() + at, b.poses.begin() + at + row);
  EXPECT_NE(first, image);
}

TEST(DataSet, ProportionCopiesAreOtherBodiesOnTheirClipsSide) {
  SetSpec spec = synthetic_spec(4, 30.0);
  Result<PreparedSet> plain = prepare_set(spec, FeatureSettings{}, SplitSpec{}, "");
  spec.mirror = true;
  spec.proportion_copies = 2;
  spec.proportion_spread = 0.2;
  Result<PreparedSet> more = prepare_set(spec, FeatureSettings{}, SplitSpec{}, "");
  ASSERT_TRUE(plain.ok() && more.ok()) << plain.message() << more.message();
  const std::size_t n = plain.value().clips.size();
  const PreparedSet& m = more.value();
  ASSERT_EQ(m.clips.size(), n * 2 * 3);  // each clip and its mirror image, each on three bodies
  std::set<std::string> names;
  std::map<std::string, int> side;
  for (const auto& c : m.clips) {
    names.insert(c.source);
    const auto [it, fresh] = side.emplace(clip_file(c.source), m.is_test[c.first_frame]);
    EXPECT_TRUE(fresh || it->second == m.is_test[c.first_frame]) << c.source;
  }
  const std::string first = plain.value().clips[0].source;
  for (const std::string& copy : {first + "#proportions1", first + "#proportions2", first + "#mirrored#proportions1"})
    EXPECT_EQ(names.count(copy), 1u) << copy;
  // Another body: same angles (pose rows), other features (positions and speeds).
  const auto& copy = *std::find_if(m.clips.begin(), m.clips.end(), [&](const auto& c) { return c.source == first + "#proportions1"; });
  const std::size_t pose = m.pose_names.size(), feature = m.feature_names.size();
  EXPECT_TRUE(std::equal(m.poses.begin(), m.poses.begin() + pose, m.poses.begin() + copy.first_frame * pose));
  EXPECT_FALSE(std::equal(m.features.begin(), m.features.begin() + feature, m.features.begin() + copy.first_frame * feature));
  EXPECT_NE(copy.actor_height, m.clips[0].actor_height);
}

// data.neutral.tempo_change: the same poses at other speeds, resampled to the set's rate.
TEST(DataSet, TempoCopiesAreTheClipPlayedFasterAndSlower) {
  SetSpec spec = synthetic_spec(4, 30.0);
  Result<PreparedSet> plain = prepare_set(spec, FeatureSettings{}, SplitSpec{}, "");
  spec.tempo_change = 0.25;
  Result<PreparedSet> more = prepare_set(spec, FeatureSettings{}, SplitSpec{}, "");
  ASSERT_TRUE(plain.ok() && more.ok()) << plain.message() << more.message();
  const PreparedSet& p = plain.value();
  const PreparedSet& m = more.value();
  ASSERT_EQ(m.clips.size(), 3 * p.clips.size());
  EXPECT_NE(m.key, p.key);
  std::map<std::string, const PreparedSet::ClipEntry*> by_name;
  for (const auto& c : m.clips) by_name[c.source] = &c;
  for (const auto& c : m.clips)
    EXPECT_EQ(m.is_test[c.first_frame], m.is_test[by_name.at(clip_file(c.source))->first_frame])
        << c.source << " is not on its clip's side";
  const std::string first = p.clips[0].source;
  ASSERT_TRUE(by_name.count(first + "#faster") && by_name.count(first + "#slower"));
  const PreparedSet::ClipEntry& original = *by_name[first];
  const PreparedSet::ClipEntry& faster = *by_name[first + "#faster"];
  const PreparedSet::ClipEntry& slower = *by_name[first + "#slower"];
  EXPECT_NEAR(faster.frames, original.frames / 1.25, 1.0);
  EXPECT_NEAR(slower.frames, original.frames * 1.25, 1.0);
  EXPECT_DOUBLE_EQ(faster.frame_rate, original.frame_rate);  // resampled to the set's rate
  // The hips' mean speed (the first three features, per actor height) scales with the tempo.
  const std::size_t d = m.feature_names.size();
  auto speed = [&](const PreparedSet::ClipEntry& c) {
    double sum = 0.0;
    for (int f = c.first_frame + 1; f < c.first_frame + c.frames; ++f) {
      const float* v = m.features.data() + static_cast<std::size_t>(f) * d;
      sum += std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    }
    return sum / (c.frames - 1);
  };
  EXPECT_NEAR(speed(faster) / speed(original), 1.25, 0.05);
  EXPECT_NEAR(speed(slower) / speed(original), 1 / 1.25, 0.05);
}

TEST(DataSet, SplitByFrameTakesExactlyThirtyPercent) {
  Result<PreparedSet> r = prepare_set(synthetic_spec(3, 30.0), FeatureSettings{}, SplitSpec{0.3, SplitBy::kFrame, 4}, "");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r.value().frames, 5 * 90);  // resampled 60 -> 30 Hz
  EXPECT_EQ(r.value().test_frames(), static_cast<int>(std::lround(0.3 * r.value().frames)));
}

TEST(DataSet, StatisticsComeFromTheTrainingPartOnly) {
  Result<PreparedSet> r = prepare_set(synthetic_spec(5, 60.0), FeatureSettings{}, SplitSpec{}, "");
  ASSERT_TRUE(r.ok());
  const PreparedSet& s = r.value();
  const int d = s.feature_dim();
  int differs_from_all_frames = 0;
  for (int k = 0; k < d; ++k) {
    double sum = 0, all = 0;
    int n = 0;
    for (int f = 0; f < s.frames; ++f) {
      all += s.features[f * d + k];
      if (s.is_test[f]) continue;
      sum += s.features[f * d + k];
      ++n;
    }
    EXPECT_NEAR(s.feature_stats.mean[k], sum / n, 1e-4) << k;
    differs_from_all_frames += std::abs(all / s.frames - sum / n) > 1e-3;
  }
  EXPECT_GT(differs_from_all_frames, 0) << "the test part must not enter the statistics";
  // LHipJoint never rotates: its w is constant, so its std is set to 1 rather than 0.
  EXPECT_FLOAT_EQ(s.pose_stats.stddev[0], 1.0f);
  EXPECT_FLOAT_EQ(s.pose_stats.mean[0], 1.0f);
}

TEST(DataSet, CacheIsUsedWhenValidAndNeverWhenStale) {
  const std::string dir = clip_folder(3);
  const std::string cache = testing::temp_path("cache");
  SetSpec spec;
  spec.name = "neutral";
  for (const auto& e : std::filesystem::directory_iterator(dir)) spec.files.push_back(e.path().string());
  std::sort(spec.files.begin(), spec.files.end());
  const FeatureSettings features;
  Result<PreparedSet> first = prepare_set(spec, features, SplitSpec{}, cache);
  ASSERT_TRUE(first.ok()) << first.message();
  EXPECT_FALSE(first.value().from_cache);
  Result<PreparedSet> second = prepare_set(spec, features, SplitSpec{}, cache);
  ASSERT_TRUE(second.ok());
  EXPECT_TRUE(second.value().from_cache);
  EXPECT_EQ(second.value().poses, first.value().poses);
  EXPECT_EQ(second.value().features, first.value().features);
  EXPECT_EQ(second.value().is_test, first.value().is_test);
  ASSERT_EQ(second.value().clips.size(), 3u);
  EXPECT_EQ(second.value().clips[1].source, first.value().clips[1].source);

  // A changed setting or a changed clip byte gives another key: no cache hit.
  FeatureSettings other = features;
  other.contact_speed = 0.3;
  EXPECT_FALSE(prepare_set(spec, other, SplitSpec{}, cache).value().from_cache);
  Result<std::string> text = read_file(spec.files[0]);
  std::string edited = text.value();
  const auto at = edited.find("Frame Time:");
  const auto line = edited.find('\n', at) + 1;
  edited[edited.find(' ', line) - 1] = edited[edited.find(' ', line) - 1] == '1' ? '2' : '1';  // one digit of frame 0
  ASSERT_TRUE(write_file_atomically(spec.files[0], edited).ok());
  Result<PreparedSet> changed = prepare_set(spec, features, SplitSpec{}, cache);
  ASSERT_TRUE(changed.ok()) << changed.message();
  EXPECT_FALSE(changed.value().from_cache);
  EXPECT_NE(changed.value().key, first.value().key);

  // A damaged cache file is ignored and rebuilt, never trusted.
  for (const auto& e : std::filesystem::directory_iterator(cache)) {
    Result<std::string> bytes = read_file(e.path().string());
    ASSERT_TRUE(write_file_atomically(e.path().string(), bytes.value().substr(0, bytes.value().size() / 2)).ok());
  }
  Result<PreparedSet> rebuilt = prepare_set(spec, features, SplitSpec{}, cache);
  ASSERT_TRUE(rebuilt.ok()) << rebuilt.message();
  EXPECT_FALSE(rebuilt.value().from_cache);
  EXPECT_EQ(rebuilt.value().poses, changed.value().poses);
}

TEST(DataSet, TPoseFirstFrameIsTrimmedOnAuto) {
  const std::string dir = testing::temp_path("tpose");
  std::filesystem::create_directories(dir);
  synth::CorpusOptions o;
  o.neutral = 2;  // walk (index 1) has no T-pose; give it one at frame 0
  o.expressive = 0;
  o.seconds = 2.0;
  synth::CorpusClip c = synth::make_corpus_clip(o, 1);
  for (int j = 1; j < c.original.num_joints(); ++j) c.original.rotation(0, j) = Quat::Identity();
  ASSERT_TRUE(write_bvh(c.original, dir + "/t.bvh").ok());
  SetSpec spec;
  spec.name = "neutral";
  spec.files = {dir + "/t.bvh"};
  EXPECT_EQ(prepare_set(spec, FeatureSettings{}, SplitSpec{}, "").value().frames, c.original.num_frames - 1);
  spec.trim_tpose = TrimTpose::kNever;
  EXPECT_EQ(prepare_set(spec, FeatureSettings{}, SplitSpec{}, "").value().frames, c.original.num_frames);
}

TEST(DataSet, AmcGlobsGiveTheDataOfTheirBvhConversions) {
  const std::string root = testing::data_dir();
  if (root.empty() || !std::filesystem::exists(root + "/asf-amc/02/02.asf")) {
    if (testing::data_is_optional()) GTEST_SKIP() << "no ../shared/mocap/asf-amc";
    FAIL() << "DECOUPLE_REQUIRE_DATA is set but " << root << "/asf-amc is missing";
  }
  SetSpec amc, bvh;
  amc.name = bvh.name = "neutral";
  amc.files = {root + "/asf-amc/02/02_01.amc", root + "/asf-amc/02/02_02.amc"};
  bvh.files = {root + "/neutral/02_01.bvh", root + "/neutral/02_02.bvh"};
  const std::string cache = testing::temp_path("amc_cache");
  Result<PreparedSet> a = prepare_set(amc, FeatureSettings{}, SplitSpec{}, cache);
  ASSERT_TRUE(a.ok()) << a.message();
  Result<PreparedSet> b = prepare_set(bvh, FeatureSettings{}, SplitSpec{}, "");
  ASSERT_TRUE(b.ok()) << b.message();
  ASSERT_EQ(a.value().frames, b.value().frames);  // both resampled from 120 to 60 Hz
  EXPECT_EQ(a.value().pose_names, b.value().pose_names);
  float worst = 0;
  for (std::size_t i = 0; i < a.value().poses.size(); ++i) worst = std::max(worst, std::abs(a.value().poses[i] - b.value().poses[i]));
  EXPECT_LT(worst, 1e-4f) << "largest pose-vector difference";
  // The AMC frame rate is part of the cache key: another rate is not served the 120 Hz arrays.
  amc.amc_frame_rate = 60.0;
  Result<PreparedSet> c = prepare_set(amc, FeatureSettings{}, SplitSpec{}, cache);
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_FALSE(c.value().from_cache);
  // At 60 Hz the clips need no resampling to the set's 60 Hz: every AMC frame is a row.
  int amc_frames = 0;
  for (const std::string& f : bvh.files) amc_frames += read_bvh(f).value().num_frames;
  EXPECT_EQ(c.value().frames, amc_frames);
}

// Issue 29: HDM05's actors (HDM_ACTOR.asf beside their clips) as a data set: each clip finds its own
// ASF, or the set's data.SET.asf gives one for all, as a config would.
TEST(DataSet, Hdm05ClipsFindTheirActorsSkeletonOrTheSetsAsf) {
  const std::string root = testing::data_dir();
  if (root.empty() || !std::filesystem::exists(root + "/hdm05/bd/HDM_bd.asf")) {
    if (testing::data_is_optional()) GTEST_SKIP() << "no ../shared/mocap/hdm05";
    FAIL() << "DECOUPLE_REQUIRE_DATA is set but " << root << "/hdm05 is missing";
  }
  SetSpec spec;
  spec.name = "neutral";
  spec.files = {root + "/hdm05/bd/HDM_bd_jogLeftCircle4StepsRstart_001_120.amc"};
  Result<PreparedSet> own = prepare_set(spec, FeatureSettings{}, SplitSpec{}, "");
  ASSERT_TRUE(own.ok()) << own.message();
  spec.asf = root + "/hdm05/bd/HDM_bd.asf";
  Result<PreparedSet> given = prepare_set(spec, FeatureSettings{}, SplitSpec{}, "");
  ASSERT_TRUE(given.ok()) << given.message();
  EXPECT_EQ(own.value().poses, given.value().poses);
}

TEST(DataSet, ClipsOnAnotherSkeletonAreRefusedByName) {
  const auto bandai = testing::real_clips("bandai");
  DECOUPLE_REQUIRE_REAL_CLIPS(bandai);
  const std::string dir = clip_folder(1);
  SetSpec spec;
  spec.name = "neutral";
  spec.files = {bandai.front(), std::filesystem::directory_iterator(dir)->path().string()};
  std::sort(spec.files.begin(), spec.files.end());
  Result<PreparedSet> r = prepare_set(spec, FeatureSettings{}, SplitSpec{}, "");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("skeleton differs"), std::string::npos) << r.message();
}

TEST(DataSet, TheRealCmuSetPrepares) {
  const auto clips = testing::real_clips("neutral");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  SetSpec spec;
  spec.name = "neutral";
  spec.files = clips;
  spec.frame_rate = 60.0;
  Result<PreparedSet> r = prepare_set(spec, FeatureSettings{}, SplitSpec{}, "");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r.value().clips.size(), clips.size());
  int expected = 0;
  for (const std::string& path : clips) expected += (read_bvh(path).value().num_frames - 1) / 2 + 1;  // 120 -> 60 Hz
  EXPECT_EQ(r.value().frames, expected);
  for (float v : r.value().features) ASSERT_TRUE(std::isfinite(v));
  for (float v : r.value().poses) ASSERT_TRUE(std::isfinite(v));
}

}  // namespace
}  // namespace decouple

namespace decouple {
namespace {

// A set of clips of several subjects, 10 frames each, for the split's bookkeeping alone.
PreparedSet clips_of_subjects(const std::vector<std::string>& sources) {
  PreparedSet set;
  set.pose_names = {"p"};
  set.feature_names = {"f"};
  for (const std::string& s : sources) {
    set.clips.push_back({s, set.frames, 10, 60.0, 170.0, 0.0});
    set.frames += 10;
  }
  set.poses.assign(set.frames, 0.5f);
  set.features.assign(set.frames, 0.25f);
  return set;
}

TEST(Split, BySubjectKeepsEverySubjectOnOneSideAndFoldsCoverEachSubjectOnce) {
  const std::vector<std::string> sources = {"neutral/02_01.bvh", "neutral/02_02.bvh", "asf-amc/07/07_07.amc", "neutral/07_01.bvh",
                                            "neutral/08_01.bvh", "neutral/16_11.bvh", "neutral/16_12.bvh",    "neutral/35_01.bvh"};
  EXPECT_EQ(clip_subject("asf-amc/07/07_07.amc"), "07");
  EXPECT_EQ(clip_subject("synthetic:walk"), "synthetic:walk");
  std::map<std::string, int> times_tested;
  for (int fold = 0; fold < 3; ++fold) {
    PreparedSet set = clips_of_subjects(sources);
    SplitSpec split;
    split.by = SplitBy::kSubject;
    split.folds = 3;
    split.fold = fold;
    split_and_normalize(set, split);
    std::map<std::string, std::set<int>> sides;
    for (const auto& c : set.clips) sides[clip_subject(c.source)].insert(set.is_test[c.first_frame]);
    for (const auto& [subject, side] : sides) {
      EXPECT_EQ(side.size(), 1u) << subject << " is on both sides in fold " << fold;
      if (*side.begin()) ++times_tested[subject];
    }
  }
  EXPECT_EQ(times_tested.size(), 5u);                                        // every subject is tested ...
  for (const auto& [subject, n] : times_tested) EXPECT_EQ(n, 1) << subject;  // ... in exactly one fold
}

TEST(Split, TestSubjectsAreExactlyTheTestPart) {
  const std::vector<std::string> sources = {"neutral/02_01.bvh", "neutral/02_02.bvh", "neutral/07_01.bvh", "neutral/08_01.bvh"};
  PreparedSet set = clips_of_subjects(sources);
  SplitSpec split;
  split.by = SplitBy::kSubject;
  split.folds = 2;  // unused with test_subjects
  split.test_subjects = {"02", "08"};
  split_and_normalize(set, split);
  for (const auto& c : set.clips) {
    const std::string subject = clip_subject(c.source);
    EXPECT_EQ(set.is_test[c.first_frame], subject == "02" || subject == "08") << c.source;
  }
}

TEST(Split, AnAmcClipIsItsAsfsPerson) {
  // HDM05's three actors share the name part before the first '_' ("HDM"): their ASF tells them apart.
  const std::string root = testing::data_dir();
  if (root.empty() || !std::filesystem::exists(root + "/hdm05/bd/HDM_bd.asf")) {
    if (testing::data_is_optional()) GTEST_SKIP() << "no hdm05 clips";
    FAIL() << "DECOUPLE_REQUIRE_DATA is set but " << root << "/hdm05 is missing";
  }
  EXPECT_EQ(clip_subject(root + "/hdm05/bd/HDM_bd_jogLeftCircle4StepsRstart_001_120.amc"), "HDM_bd");
  EXPECT_EQ(clip_subject(root + "/asf-amc/07/07_07.amc"), "07");
}

TEST(Split, FoldsAreCheckedWhenTheConfigIsRead) {
  const std::string base = "data:\n  split: {by: subject, folds: ";
  for (const auto& [text, message] : std::vector<std::pair<std::string, std::string>>{
           {base + "1}\n", "data.split.folds: must be 0 (one split by test_fraction) or at least 2, found 1"},
           {base + "4, fold: 4}\n", "data.split.fold: must be below folds (4), found 4"}}) {
    Result<ConfigMap> m = ConfigMap::parse(text, "folds.yaml");
    ASSERT_TRUE(m.ok()) << m.message();
    Result<ExperimentConfig> c = read_experiment(m.value());
    ASSERT_FALSE(c.ok());
    EXPECT_NE(c.message().find(message), std::string::npos) << c.message();
  }
}

}  // namespace
}  // namespace decouple
