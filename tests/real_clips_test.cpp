// Every real clip in DECOUPLE_DATA_DIR (../shared/mocap): reading, round trip, kinematics,
// resampling. These run (not skip) wherever the folder exists; CI sets DECOUPLE_REQUIRE_DATA.

#include "core/file_io.h"
#include "motion/bvh.h"
#include "motion/kinematics.h"
#include "motion/resample.h"
#include "motion/rest_pose.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

namespace decouple {
namespace {

using testing::real_clips;

std::string short_name(const std::string& path) { return std::filesystem::relative(path, testing::data_dir()).string(); }

TEST(RealClips, AllReadAndMatchTheManifest) {
  const auto clips = real_clips();
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  // MANIFEST.tsv columns: file set source_repo source_path original_fps frames joints description
  std::map<std::string, std::pair<int, int>> manifest;  // file -> (frames, joints)
  for (const std::string sub : {"", "bandai/"}) {
    std::ifstream in(testing::data_dir() + "/" + sub + "MANIFEST.tsv");
    std::string line;
    std::getline(in, line);
    while (std::getline(in, line)) {
      std::istringstream fields(line);
      std::string file, set, repo, source, fps, frames, joints;
      std::getline(fields, file, '\t');
      std::getline(fields, set, '\t');
      std::getline(fields, repo, '\t');
      std::getline(fields, source, '\t');
      std::getline(fields, fps, '\t');
      std::getline(fields, frames, '\t');
      std::getline(fields, joints, '\t');
      if (!file.empty()) manifest[sub + file] = {std::stoi(frames), std::stoi(joints)};
    }
  }
  int checked = 0;
  for (const std::string& path : clips) {
    Result<Clip> r = read_bvh(path);
    ASSERT_TRUE(r.ok()) << r.message();
    auto it = manifest.find(short_name(path));
    if (it == manifest.end()) continue;
    EXPECT_EQ(r.value().num_frames, it->second.first) << path;
    EXPECT_EQ(r.value().num_joints(), it->second.second) << path;
    ++checked;
  }
  EXPECT_GE(checked, 60) << "manifest rows matched";
}

TEST(RealClips, RoundTripReproducesRotationsAndPositions) {
  const auto clips = real_clips();
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  for (const std::string& path : clips) {
    Result<Clip> a = read_bvh(path);
    ASSERT_TRUE(a.ok()) << a.message();
    const std::string out = testing::temp_path("roundtrip.bvh");
    ASSERT_TRUE(write_bvh(a.value(), out).ok());
    Result<Clip> b = read_bvh(out);
    ASSERT_TRUE(b.ok()) << b.message();
    std::filesystem::remove(out);
    const Clip &x = a.value(), &y = b.value();
    ASSERT_TRUE(x.skeleton.same_hierarchy(y.skeleton)) << path;
    ASSERT_EQ(x.num_frames, y.num_frames);
    EXPECT_EQ(x.frame_time, y.frame_time) << path;
    const testing::ClipDifference d = testing::compare_clips(x, y);
    EXPECT_LT(d.max_angle_deg, 1e-4) << path << " (degrees)";
    EXPECT_LT(d.max_translation, 1e-5) << path << " (file units)";
  }
}

TEST(RealClips, BoneLengthsStayConstantUnderKinematics) {
  // The global distance from each joint to its parent must equal its local translation's length
  // in every frame, and below the hips (where the root motion lives) stay constant and equal the
  // OFFSET: for the Bandai clips this proves position channels replace (not add to) offsets.
  const auto clips = real_clips();
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  for (const std::string& path : clips) {
    Result<Clip> r = read_bvh(path);
    ASSERT_TRUE(r.ok()) << r.message();
    const Clip& c = r.value();
    const GlobalPoses g = forward_kinematics(c);
    const int hips = find_hips_joint(c.skeleton);
    for (int j = 1; j < c.num_joints(); ++j) {
      const int parent = c.skeleton.joints[j].parent;
      const double rest = c.skeleton.joints[j].offset.norm();
      double lo = 1e300, hi = -1e300;
      for (int f = 0; f < c.num_frames; ++f) {
        const double len = (g.position(f, j) - g.position(f, parent)).norm();
        ASSERT_NEAR(len, c.local_translation(f, j).norm(), 1e-9) << path << " joint " << j << " frame " << f;
        lo = std::min(lo, len);
        hi = std::max(hi, len);
      }
      if (j <= hips) continue;
      EXPECT_LT(hi - lo, 1e-6) << path << " joint " << c.skeleton.joints[j].name;
      EXPECT_NEAR(hi, rest, 1e-3) << path << " joint " << c.skeleton.joints[j].name;
    }
  }
}

TEST(RealClips, FeetReachTheFloorAndHeadStaysAboveHips) {
  // Kinematics with the right channel order puts the lowest toe near y = 0 (CMU: within a few
  // cm; the floor is not exactly at 0 in every capture) and the head above the hips.
  const auto clips = real_clips();
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  for (const std::string& path : clips) {
    Result<Clip> r = read_bvh(path);
    ASSERT_TRUE(r.ok()) << r.message();
    const Clip& c = r.value();
    const GlobalPoses g = forward_kinematics(c);
    int head = c.skeleton.find("Head");
    const int hips = find_hips_joint(c.skeleton);
    ASSERT_GE(head, 0) << path;
    double lowest = 1e300;
    int head_above = 0;
    for (int f = 0; f < c.num_frames; ++f) {
      for (int j = 0; j < c.num_joints(); ++j) lowest = std::min(lowest, g.position(f, j).y());
      head_above += g.position(f, head).y() > g.position(f, hips).y() ? 1 : 0;
    }
    EXPECT_GT(lowest, -15.0) << path;
    EXPECT_LT(lowest, 15.0) << path;
    EXPECT_GT(head_above, 0.5 * c.num_frames) << path;
  }
}

TEST(RealClips, RestPoseFactsOfTheCmuSkeleton) {
  const auto clips = real_clips("neutral");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  for (const std::string& path : clips) {
    Result<Clip> r = read_bvh(path);
    ASSERT_TRUE(r.ok()) << r.message();
    const RestPoseFacts f = rest_pose_facts(r.value().skeleton);
    EXPECT_TRUE(f.upright) << path;
    EXPECT_EQ(r.value().skeleton.joints[f.hips_joint].name, "Hips");
    EXPECT_GT(f.height, 140.0) << path;  // centimetres
    EXPECT_LT(f.height, 210.0) << path;
    EXPECT_GT(f.hips_height, 0.4 * f.height) << path;
    EXPECT_LT(f.hips_height, 0.65 * f.height) << path;
  }
}

TEST(RealClips, BandaiRestPoseIsReportedNotUpright) {
  const auto clips = real_clips("bandai");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  Result<Clip> r = read_bvh(clips.front());
  ASSERT_TRUE(r.ok()) << r.message();
  const RestPoseFacts f = rest_pose_facts(r.value().skeleton);
  EXPECT_FALSE(f.upright);
  EXPECT_EQ(r.value().skeleton.joints[f.hips_joint].name, "Hips");
}

TEST(RealClips, ResampleTo60And30Hz) {
  const auto clips = real_clips("neutral");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  Result<Clip> r = read_bvh(clips.front());
  ASSERT_TRUE(r.ok()) << r.message();
  const Clip& c = r.value();
  ASSERT_NEAR(c.frame_rate(), 120.0, 1e-3);
  Result<Clip> h = resample(c, 60.0);
  ASSERT_TRUE(h.ok());
  EXPECT_EQ(h.value().num_frames, (c.num_frames - 1) / 2 + 1);
  for (int i = 0; i < h.value().num_frames; ++i)
    for (int j = 0; j < c.num_joints(); ++j)
      ASSERT_LT(angle_between(h.value().rotation(i, j), c.rotation(2 * i, j)), 1e-6) << i << " " << j;
  Result<Clip> q = resample(c, 30.0);
  ASSERT_TRUE(q.ok());
  EXPECT_EQ(q.value().num_frames, (c.num_frames - 1) / 4 + 1);
  EXPECT_LT((q.value().root_position(1) - c.root_position(4)).norm(), 1e-6);
}

}  // namespace
}  // namespace decouple
