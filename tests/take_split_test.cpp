// The streaming split of long takes (runtime/take_split.h) against the whole-clip split, and the
// BVH file reader it reads with.

#include "runtime/take_split.h"
#include "core/file_io.h"
#include "features/clip_features.h"
#include "motion/bvh.h"
#include "runtime/clip_split.h"
#include "runtime/decoupler.h"
#include "runtime/foot_fix.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

namespace decouple {
namespace {

// The numbers after MOTION's "Frame Time:" line of a BVH text, and the header before them.
struct BvhNumbers {
  std::string header;
  std::vector<double> values;
};
BvhNumbers numbers_of(const std::string& text) {
  BvhNumbers out;
  const std::size_t time = text.find("Frame Time:");
  const std::size_t start = text.find('\n', time) + 1;
  out.header = text.substr(0, start);
  std::istringstream in(text.substr(start));
  for (double v; in >> v;) out.values.push_back(v);
  return out;
}

// Two files of the split hold the same numbers: the same header and every value within `tolerance`
// (the files round to 6 decimals, so a value a hair from a rounding boundary may differ by one).
void expect_same_numbers(const std::string& streamed, const std::string& whole, double tolerance, const std::string& what) {
  SCOPED_TRACE(what);
  const BvhNumbers a = numbers_of(read_file(streamed).value()), b = numbers_of(whole);
  EXPECT_EQ(a.header, b.header);
  ASSERT_EQ(a.values.size(), b.values.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < a.values.size(); ++i) worst = std::max(worst, std::abs(a.values[i] - b.values[i]));
  EXPECT_LE(worst, tolerance);
}

TEST(TakeSplit, EqualsTheWholeClipSplitOnRealClips) {
  const std::vector<std::string> clips = testing::real_clips("expressive");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  Result<Decoupler> d = Decoupler::load(std::string(DECOUPLE_SOURCE_DIR) + "/models/cmu-neutral-300.dcm");
  ASSERT_TRUE(d.ok()) << d.message();
  for (std::size_t i = 0; i < std::min<std::size_t>(3, clips.size()); ++i) {
    SCOPED_TRACE(clips[i]);
    // The whole-clip split, as `decouple split` runs it on a clip it holds (the fingers' posture
    // from the take so far, the default of both).
    const Clip clip = read_bvh(clips[i]).value();
    const ClipSplit whole = split_whole_clip(d.value(), clip, {}, SplitSettings{}, clips[i]).value();
    const ClipLayers& l = whole.layers;
    const Clip& fixed = whole.mechanics;
    // The streaming split.
    Result<BvhFileReader> take = BvhFileReader::open(clips[i]);
    ASSERT_TRUE(take.ok()) << take.message();
    TakeSplitFiles files;
    files.mechanics = testing::temp_path("m.bvh");
    files.expression = testing::temp_path("e.bvh");
    files.network = testing::temp_path("n.bvh");
    files.frame_activity = testing::temp_path("a.csv");
    Result<TakeSplit> s = split_take(d.value(), take.value(), {}, files);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_EQ(s.value().frames, clip.num_frames);
    EXPECT_EQ(s.value().floor_height, estimate_floor_height(clip, d.value().model().features));
    // One unit of the sixth decimal: the layers agree far below what the files can show.
    expect_same_numbers(files.mechanics, format_bvh(fixed), 1.01e-6, "mechanics");
    expect_same_numbers(files.expression, format_bvh(l.expression), 1.01e-6, "expression");
    expect_same_numbers(files.network, format_bvh(l.network), 1.01e-6, "network");
    const std::vector<JointActivity> want = activity_summary(l);
    ASSERT_EQ(s.value().activity.size(), want.size());
    for (std::size_t j = 0; j < want.size(); ++j) {
      EXPECT_EQ(s.value().activity[j].joint, want[j].joint);
      EXPECT_NEAR(s.value().activity[j].mean, want[j].mean, 1e-9);
      EXPECT_NEAR(s.value().activity[j].max, want[j].max, 1e-6);
      EXPECT_NEAR(s.value().activity[j].mean_angle, want[j].mean_angle, 1e-9);
    }
    // The per-frame activity: a row per frame after the header.
    const std::string csv = read_file(files.frame_activity).value();
    EXPECT_EQ(static_cast<int>(std::count(csv.begin(), csv.end(), '\n')), clip.num_frames + 1);
  }
}

TEST(TakeSplit, RefusesAnotherRigSoTheCommandMapsItWhole) {
  const std::vector<std::string> clips = testing::real_clips("expressive");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  Result<Decoupler> d = Decoupler::load(std::string(DECOUPLE_SOURCE_DIR) + "/models/cmu-neutral-300.dcm");
  ASSERT_TRUE(d.ok()) << d.message();
  const std::string path = testing::temp_path("other.bvh");
  ASSERT_TRUE(write_file_atomically(path, testing::small_bvh({"0 0 0 0 0 0 0 0 0 0 0 0"})).ok());
  Result<BvhFileReader> take = BvhFileReader::open(path);
  ASSERT_TRUE(take.ok()) << take.message();
  const Status applies = take_split_applies(d.value(), take.value().header(), path);
  ASSERT_FALSE(applies.ok());
  EXPECT_NE(applies.message().find("not the model's"), std::string::npos) << applies.message();
}

// The file reader accepts and refuses what read_bvh does, with its messages (a file with several
// faults may be refused for another of them: the reader meets them from the top), and a second pass
// (rewind) reads the same frames.
TEST(BvhFileReader, ReadsWhatReadBvhReadsWithItsMessages) {
  const std::string zero = "0 0 0 0 0 0 0 0 0 0 0 0";  // small_bvh's 12 channels
  const std::vector<std::vector<std::string>> cases = {
      {zero, "", "1 2 3 10 20 30 5 6 7 -8 9 4"},  // a blank line between frames
      {zero},                                     // one line short of the declared two
      {zero, zero, zero},                         // one line too many
      {zero, "0 0 0 x 0 0 0 0 0 0 0 0"},          // not a number
      {zero, "0 0 0 0 0 0 0 0 0 0 0"},            // a value missing
  };
  for (std::size_t c = 0; c < cases.size(); ++c) {
    SCOPED_TRACE(c);
    const std::string path = testing::temp_path("r" + std::to_string(c) + ".bvh");
    ASSERT_TRUE(write_file_atomically(path, testing::small_bvh(cases[c], 2)).ok());
    Result<Clip> whole = read_bvh(path);
    Result<BvhFileReader> r = BvhFileReader::open(path);
    ASSERT_TRUE(r.ok()) << r.message();
    const Skeleton& s = r.value().header().skeleton;
    std::vector<Quat> q(s.size());
    std::vector<Eigen::Vector3d> t(std::max(1, s.translated_joint_count()));
    for (int pass = 0; pass < 2; ++pass) {
      std::vector<Quat> read;
      Status status = Status::success();
      for (bool got = true; got;) {
        status = r.value().next(q.data(), t.data(), got);
        if (!status.ok()) break;
        if (got) read.insert(read.end(), q.begin(), q.end());
      }
      if (whole.ok()) {
        ASSERT_TRUE(status.ok()) << status.message();
        ASSERT_EQ(read.size(), whole.value().rotations.size());
        for (std::size_t i = 0; i < read.size(); ++i) EXPECT_EQ(read[i].coeffs(), whole.value().rotations[i].coeffs());
      } else {
        ASSERT_FALSE(status.ok());
        EXPECT_EQ(status.message(), whole.message());
      }
      ASSERT_TRUE(r.value().rewind().ok());
    }
  }
}

TEST(BvhFileReader, HeaderErrorsAreReadBvhs) {
  const std::string path = testing::temp_path("bad.bvh");
  ASSERT_TRUE(write_file_atomically(path, "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n").ok());
  Result<BvhFileReader> r = BvhFileReader::open(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.message(), read_bvh(path).message());
  Result<BvhFileReader> missing = BvhFileReader::open(testing::temp_path("none.bvh"));
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.message().find("cannot open"), std::string::npos) << missing.message();
}

}  // namespace
}  // namespace decouple
