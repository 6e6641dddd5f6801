#include "motion/resample.h"
#include "motion/bvh.h"
#include "test_support.h"

#include <gtest/gtest.h>

namespace decouple {
namespace {

// 121 frames at 120 Hz: root moves 1 unit per frame along X, Hips turns 1 degree per frame.
Clip ramp_clip() {
  std::vector<std::string> lines;
  for (int f = 0; f <= 120; ++f) lines.push_back(std::to_string(f) + " 0 0 " + std::to_string(f) + " 0 0 0 0 0 0 0 0");
  Result<Clip> r = parse_bvh(testing::small_bvh(lines, -1, "0.0083333333333333332"), "ramp.bvh");
  EXPECT_TRUE(r.ok()) << r.message();
  return r.value();
}

TEST(Resample, FitLengthCutsOrLoops) {
  const Clip c = ramp_clip();
  const Clip cut = fit_length(c, 10);
  ASSERT_EQ(cut.num_frames, 10);
  EXPECT_EQ(cut.root_position(9), c.root_position(9));
  const Clip looped = fit_length(c, 250);
  ASSERT_EQ(looped.num_frames, 250);
  EXPECT_EQ(looped.root_position(121), c.root_position(0));
  EXPECT_EQ(looped.rotation(249, 0).coeffs(), c.rotation(249 % 121, 0).coeffs());
}

TEST(Resample, MatchTimingTakesTheFirstClipsRateAndTheShorterLength) {
  const Clip a = ramp_clip();  // 121 frames at 120 Hz
  Result<Clip> b60 = resample(a, 60.0);
  ASSERT_TRUE(b60.ok());
  Result<std::pair<Clip, Clip>> m = match_timing(a, fit_length(b60.value(), 30), false, "b.bvh");
  ASSERT_TRUE(m.ok()) << m.message();
  EXPECT_DOUBLE_EQ(m.value().second.frame_time, a.frame_time);
  EXPECT_EQ(m.value().first.num_frames, m.value().second.num_frames);
  EXPECT_LT(m.value().first.num_frames, 121);
  Result<std::pair<Clip, Clip>> looped = match_timing(a, fit_length(b60.value(), 30), true, "b.bvh");
  ASSERT_TRUE(looped.ok());
  EXPECT_EQ(looped.value().second.num_frames, 121);
}

TEST(Resample, HalfRateKeepsEveryOtherFrameExactly) {
  const Clip c = ramp_clip();
  Result<Clip> r = resample(c, 60.0);
  ASSERT_TRUE(r.ok());
  const Clip& h = r.value();
  EXPECT_EQ(h.num_frames, 61);
  EXPECT_DOUBLE_EQ(h.frame_time, 1.0 / 60.0);
  for (int i = 0; i < h.num_frames; ++i) {
    EXPECT_EQ(h.root_position(i), c.root_position(2 * i));
    EXPECT_EQ(h.rotation(i, 0).coeffs(), c.rotation(2 * i, 0).coeffs());
  }
}

TEST(Resample, QuarterRate) {
  Result<Clip> r = resample(ramp_clip(), 30.0);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.value().num_frames, 31);
  EXPECT_NEAR(r.value().root_position(30).x(), 120.0, 1e-9);
}

TEST(Resample, ArbitraryRatioInterpolates) {
  // 120 -> 50 Hz: output frame 1 is at input frame 2.4.
  Result<Clip> r = resample(ramp_clip(), 50.0);
  ASSERT_TRUE(r.ok());
  const Clip& c = r.value();
  EXPECT_EQ(c.num_frames, 51);
  EXPECT_NEAR(c.root_position(1).x(), 2.4, 1e-9);
  EXPECT_NEAR(quat_angle(c.rotation(1, 0)) * 180.0 / M_PI, 2.4, 1e-9);  // slerp: uniform angle
  EXPECT_NEAR(c.root_position(50).x(), 120.0, 1e-9);
}

TEST(Resample, UpsamplingAndBadRates) {
  Result<Clip> r = resample(ramp_clip(), 240.0);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r.value().num_frames, 241);
  EXPECT_NEAR(r.value().root_position(3).x(), 1.5, 1e-9);
  EXPECT_FALSE(resample(ramp_clip(), 0.0).ok());
  EXPECT_FALSE(resample(ramp_clip(), -30.0).ok());
  EXPECT_FALSE(resample(ramp_clip(), std::nan("")).ok());
}

TEST(Resample, OutputLengthIsBoundedBeforeAllocating) {
  // 121 frames a minute apart (two hours) at 1000 Hz would be 7.2 million frames of 3 joints:
  // allowed; the same at 10 kHz (216 million joint-frames) is refused with the numbers.
  std::vector<std::string> lines(121, "0 0 0 0 0 0 0 0 0 0 0 0");
  Result<Clip> slow = parse_bvh(testing::small_bvh(lines, -1, "60"), "slow.bvh");
  ASSERT_TRUE(slow.ok()) << slow.message();
  Result<Clip> big = resample(slow.value(), 10000.0);
  ASSERT_FALSE(big.ok());
  EXPECT_EQ(big.message(),
            "resample: error: 121 frames at 0.0166667 Hz resampled to 10000 Hz would be 7.2e+07 frames of 3 joints, more than the "
            "limit of 67108864 joint-frames");
}

}  // namespace
}  // namespace decouple
