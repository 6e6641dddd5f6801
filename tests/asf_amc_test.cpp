// CMU's ASF/AMC files: every trial of ../shared/mocap/asf-amc that ../shared/mocap also holds as a
// BVH conversion imports to the same joint positions, and malformed files get one-line errors.

#include "motion/asf_amc.h"
#include "core/file_io.h"
#include "core/tsv.h"
#include "motion/bvh.h"
#include "motion/kinematics.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

namespace decouple {
namespace {

// A two-bone ASF: the root, a thigh with three dofs and limits, a shin with one.
constexpr const char* kAsf = R"(:version 1.10
:name test
:units
  mass 1.0
  length 0.45
  angle deg
:root
   order TX TY TZ RX RY RZ
   axis XYZ
   position 0 0 0
   orientation 0 0 0
:bonedata
  begin
     id 1
     name lfemur
     direction 0 -1 0
     length 7
     axis 0 0 20  XYZ
    dof rx ry rz
    limits (-160.0 20.0)
           (-70.0 70.0)
           (-60.0 70.0)
  end
  begin
     id 2
     name ltibia
     direction 0 -1 0
     length 6
     axis 0 0 20  XYZ
    dof rx
    limits (-10.0 170.0)
  end
:hierarchy
  begin
    root lfemur
    lfemur ltibia
  end
)";

TEST(AsfAmc, ASmallSkeletonAndTwoFrames) {
  Result<AsfSkeleton> asf = parse_asf(kAsf, "t.asf");
  ASSERT_TRUE(asf.ok()) << asf.message();
  const Skeleton& s = asf.value().skeleton;
  ASSERT_EQ(s.size(), 3);
  EXPECT_EQ(s.joints[0].name, "Hips");
  EXPECT_EQ(s.joints[1].name, "LeftUpLeg");
  EXPECT_EQ(s.joints[2].name, "LeftLeg");
  EXPECT_NEAR(s.joints[2].offset.y(), -7 * 2.54 / 0.45, 1e-12);  // the thigh's length, in cm
  ASSERT_TRUE(s.joints[2].end_site.has_value());
  Result<Clip> clip =
      parse_amc(":FULLY-SPECIFIED\n:DEGREES\n1\nroot 1 2 3 0 0 0\nlfemur 0 0 0\nltibia 90\n2\nroot 1 2 3 0 90 0\nlfemur 0 0 0\nltibia 0\n",
                asf.value(), 120.0, "t.amc");
  ASSERT_TRUE(clip.ok()) << clip.message();
  EXPECT_EQ(clip.value().num_frames, 2);
  EXPECT_NEAR(clip.value().root_position(0).x(), 2.54 / 0.45, 1e-12);
  // The knee bends 90 degrees about the bone's own x axis (tilted 20 degrees about z).
  EXPECT_NEAR(quat_angle(clip.value().rotation(0, 2)), kPi / 2, 1e-12);
  EXPECT_NEAR(quat_angle(clip.value().rotation(1, 0)), kPi / 2, 1e-12);
}

// Issue 29: CR-only line ends (old Mac files) read as lines, and errors still name the right line.
TEST(AsfAmc, CrOnlyLineEndsAreLines) {
  std::string cr = kAsf;
  std::replace(cr.begin(), cr.end(), '\n', '\r');
  Result<AsfSkeleton> asf = parse_asf(cr, "cr.asf");
  ASSERT_TRUE(asf.ok()) << asf.message();
  EXPECT_EQ(asf.value().skeleton.size(), 3);
  Result<Clip> clip = parse_amc("1\rroot 1 2 3 0 0 0\rlfemur 0 0 0\rltibia 0\r2\rroot 1 2 3 0 0 0\r", asf.value(), 120.0, "cr.amc");
  ASSERT_FALSE(clip.ok());
  EXPECT_EQ(clip.message(), "cr.amc: error: frame 2 has no values for bone 'lfemur'");
}

TEST(AsfAmc, MalformedFilesNameTheLine) {
  auto asf_error = [](const std::string& text) {
    Result<AsfSkeleton> r = parse_asf(text, "t.asf");
    return r.ok() ? std::string() : r.message();
  };
  std::string bad = kAsf;
  EXPECT_EQ(asf_error(std::string(kAsf).replace(bad.find("dof rx\n"), 7, "dof tx\n")).rfind("t.asf:30: error: dof 'tx' is not one", 0), 0u);
  EXPECT_EQ(asf_error(std::string(kAsf).replace(bad.find("length 6"), 8, "length x")), "t.asf:28: error: expected a number, found 'x'");
  EXPECT_EQ(asf_error(std::string(kAsf).replace(bad.find("lfemur ltibia"), 13, "lfemur lknee")),
            "t.asf:36: error: hierarchy names the unknown bone 'lknee'");
  EXPECT_EQ(asf_error(std::string(kAsf).replace(bad.find("(-10.0 170.0)"), 13, "(-10.0)")),
            "t.asf:31: error: limits give 1 values, expected 2 for each of the 1 dofs");
  EXPECT_EQ(asf_error(std::string(kAsf).substr(0, bad.find(":hierarchy"))), "t.asf: error: no :hierarchy section");
  // Issue 29: dof names in any case, as the root's order is read.
  EXPECT_EQ(asf_error(std::string(kAsf).replace(bad.find("dof rx ry rz"), 12, "dof RX RY RZ")), "");

  Result<AsfSkeleton> asf = parse_asf(kAsf, "t.asf");
  ASSERT_TRUE(asf.ok());
  auto amc_error = [&](const std::string& text) {
    Result<Clip> r = parse_amc(text, asf.value(), 120.0, "t.amc");
    return r.ok() ? std::string() : r.message();
  };
  EXPECT_EQ(amc_error("1\nroot 1 2 3 0 0 0\nlfemur 0 0\nltibia 0\n"),
            "t.amc:3: error: 'lfemur' has 2 values, expected 3 (its dof line in the ASF)");
  EXPECT_EQ(amc_error("1\nroot 1 2 3 0 0 0\nlfemur 0 0 0\nlknee 0\n"), "t.amc:4: error: unknown bone 'lknee' (not in the ASF)");
  EXPECT_EQ(amc_error("1\nroot 1 2 3 0 0 0\nlfemur 0 0 0\n"), "t.amc: error: frame 1 has no values for bone 'ltibia'");
  EXPECT_EQ(amc_error("1\nroot 1 2 3 0 0 0\nlfemur 0 0 0\nltibia 0\n3\n"), "t.amc:5: error: frame 3 out of order (expected 2)");
  // A take may start at any frame number (CMU's 32_01 starts at 120), then counts up by one.
  EXPECT_EQ(amc_error("120\nroot 1 2 3 0 0 0\nlfemur 0 0 0\nltibia 0\n121\nroot 1 2 3 0 0 0\nlfemur 0 0 0\nltibia 0\n"), "");
  EXPECT_EQ(amc_error("120\nroot 1 2 3 0 0 0\nlfemur 0 0 0\n"), "t.amc: error: frame 120 has no values for bone 'ltibia'");
  // A line of one word that is not all digits is not a frame number (found by reading the code:
  // counting and reading disagreed on it, and the reader wrote past the frames it had made).
  EXPECT_EQ(amc_error("1\nroot 1 2 3 0 0 0\nlfemur 0 0 0\nltibia 0\n2x\nroot 1 2 3 0 0 0\n"),
            "t.amc:5: error: unknown bone '2x' (not in the ASF)");
  EXPECT_EQ(amc_error("root 1 2 3 0 0 0\n"),
            "t.amc:1: error: expected a frame number before 'root' (a frame starts with its number on a line of its own)");
  EXPECT_EQ(amc_error(":FULLY-SPECIFIED\n"), "t.amc: error: no frames (a frame starts with its number on a line of its own)");
  EXPECT_EQ(amc_error("HIERARCHY\nROOT Hips\n"), "t.amc:1: error: this is a BVH file (it starts with HIERARCHY); name it .bvh");
  // :RADIANS in the motion wins over the ASF's angle deg (the knee turns 1.5 radians, not degrees).
  Result<Clip> radians = parse_amc(":RADIANS\n1\nroot 1 2 3 0 0 0\nlfemur 0 0 0\nltibia 1.5\n", asf.value(), 120.0, "r.amc");
  ASSERT_TRUE(radians.ok()) << radians.message();
  EXPECT_NEAR(quat_angle(radians.value().rotation(0, 2)), 1.5, 1e-12);
  EXPECT_EQ(asf_error(std::string(kAsf).replace(bad.find("length 0.45"), 11, "length 1e-300")),
            "t.asf:5: error: length unit must be from 1e-6 to 1e6, found '1e-300'");
  // Issue 29: a number that overflows once scaled to centimetres, and frame numbers past 12 digits
  // (they were cut to 12).
  EXPECT_EQ(amc_error("1\nroot 1e308 2 3 0 0 0\nlfemur 0 0 0\nltibia 0\n"),
            "t.amc:2: error: root position '1e308' overflows once in centimetres");
  EXPECT_EQ(amc_error("1234567890123\nroot 1 2 3 0 0 0\n"), "t.amc:1: error: frame number '1234567890123' has more than 12 digits");
  EXPECT_EQ(amc_error("1\nroot 1 2 nan 0 0 0\nlfemur 0 0 0\nltibia 0\n"), "t.amc:2: error: expected a number, found 'nan'");
}

// Issue 29: 15 MB of bare frame numbers stop at the second line, as they are read (the reader used
// to count and allocate every frame first: 2.3 GB before the error known at line 2).
TEST(AsfAmc, AFileOfBareFrameNumbersStopsAtItsFirstFrame) {
  Result<AsfSkeleton> asf = parse_asf(kAsf, "t.asf");
  ASSERT_TRUE(asf.ok());
  std::string text;
  for (int f = 1; text.size() < 15u << 20; ++f) text += std::to_string(f) + "\n";
  Result<Clip> r = parse_amc(text, asf.value(), 120.0, "t.amc");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.message(), "t.amc:2: error: frame 1 has no values for bone 'root'");
}

// Issue 29: bones whose parents form a loop cannot be reached from the root; they were dropped
// without a word.
TEST(AsfAmc, ALoopOfParentsIsNamed) {
  const std::string three = std::string(kAsf).replace(std::string(kAsf).find(":hierarchy"), std::string::npos,
                                                      ":hierarchy\n  begin\n    root\n    lfemur ltibia\n    ltibia lfemur\n  end\n");
  Result<AsfSkeleton> r = parse_asf(three, "t.asf");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.message(),
            "t.asf:13: error: bone 'lfemur' cannot be reached from the root: its parents form a loop (lfemur -> ltibia -> lfemur)");
}

// Issue 29: HDM05 names its skeletons HDM_ACTOR.asf; a folder of several actors finds each clip's
// own by the longest leading part of the clip's name.
TEST(AsfAmc, TheAsfOfAClipIsTheLongestPartOfItsName) {
  const std::string dir = testing::temp_path("asf-beside");
  std::filesystem::create_directories(dir);
  for (const char* name : {"HDM_bd.asf", "HDM_bk.asf", "07.asf", "HDM_bk_jog_001_120.amc", "07_01.amc"})
    ASSERT_TRUE(write_file_atomically(dir + "/" + name, kAsf).ok());
  Result<std::string> hdm = asf_beside(dir + "/HDM_bk_jog_001_120.amc");
  ASSERT_TRUE(hdm.ok()) << hdm.message();
  EXPECT_EQ(std::filesystem::path(hdm.value()).filename(), "HDM_bk.asf");
  Result<std::string> cmu = asf_beside(dir + "/07_01.amc");
  ASSERT_TRUE(cmu.ok()) << cmu.message();
  EXPECT_EQ(std::filesystem::path(cmu.value()).filename(), "07.asf");
  EXPECT_FALSE(asf_beside(dir + "/HDM_xx_jog_001_120.amc").ok());  // three ASFs, none its own
}

TEST(AsfAmc, EveryConvertedTrialHasTheJointPositionsOfItsBvh) {
  // ../shared/mocap holds 66 CMU trials both as ASF/AMC and as BVH conversions (SOURCES.md): the
  // import must put every joint where the conversion does, in every frame.
  const std::string root = testing::data_dir();
  if (root.empty() || !std::filesystem::exists(root + "/asf-amc/MANIFEST.tsv")) {
    if (testing::data_is_optional()) GTEST_SKIP() << "no ../shared/mocap/asf-amc";
    FAIL() << "DECOUPLE_REQUIRE_DATA is set but " << root << "/asf-amc is missing";
  }
  Result<TsvTable> manifest = read_tsv(root + "/asf-amc/MANIFEST.tsv");
  ASSERT_TRUE(manifest.ok()) << manifest.message();
  int compared = 0;
  double worst = 0.0;
  for (std::size_t r = 0; r < manifest.value().rows.size(); ++r) {
    const std::string set = manifest.value().cell(r, "set");
    if (set.rfind("existing-", 0) != 0) continue;
    const std::string amc = root + "/asf-amc/" + manifest.value().cell(r, "file");
    const std::string name = std::filesystem::path(amc).stem().string();
    const std::string bvh = root + "/" + set.substr(9) + "/" + name + ".bvh";
    Result<Clip> a = read_clip(amc);
    ASSERT_TRUE(a.ok()) << a.message();
    Result<Clip> b = read_bvh(bvh);
    ASSERT_TRUE(b.ok()) << b.message();
    ASSERT_TRUE(a.value().skeleton.same_hierarchy(b.value().skeleton))
        << name << ": " << a.value().skeleton.hierarchy_differences(b.value().skeleton);
    ASSERT_EQ(a.value().num_frames, b.value().num_frames) << name;
    const GlobalPoses ga = forward_kinematics(a.value()), gb = forward_kinematics(b.value());
    double clip_worst = 0.0;
    for (int f = 0; f < a.value().num_frames; ++f)
      for (int j = 0; j < a.value().num_joints(); ++j) clip_worst = std::max(clip_worst, (ga.position(f, j) - gb.position(f, j)).norm());
    EXPECT_LT(clip_worst, 0.01) << name << " (cm)";
    worst = std::max(worst, clip_worst);
    ++compared;
  }
  EXPECT_EQ(compared, 66);
  std::printf("%d trials: largest joint position difference from the BVH conversion %.2e cm\n", compared, worst);
}

}  // namespace
}  // namespace decouple
