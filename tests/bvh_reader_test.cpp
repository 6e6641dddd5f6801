// The BVH reader on constructed input: what real exporters write, and one test per malformed case,
// each checking that the message names the file and the line.

#include "core/file_io.h"
#include "motion/bvh.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <charconv>
#include <cmath>
#include <cstring>
#include <random>

namespace decouple {
namespace {

using testing::small_bvh;

const std::string kFrame0 = "1 2 3 0 0 0 0 0 0 0 0 0";
const std::string kFrame1 = "4 5 6 90 0 0 0 30 0 0 0 -45";
constexpr int kFirstMotionLine = 24;  // line of the first motion line in small_bvh

// Parses `text` named "walk.bvh" and expects an error message beginning "walk.bvh:LINE: error: "
// and containing `fragment`.
void expect_error(const std::string& text, int line, const std::string& fragment) {
  Result<Clip> r = parse_bvh(text, "walk.bvh");
  ASSERT_FALSE(r.ok()) << "expected an error containing '" << fragment << "'";
  const std::string prefix = "walk.bvh:" + std::to_string(line) + ": error: ";
  EXPECT_EQ(r.message().rfind(prefix, 0), 0u) << r.message();
  EXPECT_NE(r.message().find(fragment), std::string::npos) << r.message();
  EXPECT_EQ(r.message().find('\n'), std::string::npos) << "one line only: " << r.message();
}

std::string replace_once(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return s.replace(at, from.size(), to);
}

TEST(BvhReader, ReadsSmallClip) {
  Result<Clip> r = parse_bvh(small_bvh({kFrame0, kFrame1}), "small.bvh");
  ASSERT_TRUE(r.ok()) << r.message();
  const Clip& c = r.value();
  EXPECT_EQ(c.num_joints(), 3);
  EXPECT_EQ(c.num_frames, 2);
  EXPECT_DOUBLE_EQ(c.frame_time, 0.0333333);
  EXPECT_EQ(c.skeleton.joints[2].name, "Head");
  EXPECT_EQ(c.skeleton.joints[2].parent, 1);
  ASSERT_TRUE(c.skeleton.joints[2].end_site.has_value());
  EXPECT_EQ(*c.skeleton.joints[2].end_site, Eigen::Vector3d(0, 5, 0));
  EXPECT_EQ(c.root_position(1), Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(c.local_translation(1, 1), Eigen::Vector3d(0, 10, 0));  // OFFSET: no position channels
  // Hips Zrotation 90: +X goes to +Y.
  EXPECT_LT((c.rotation(1, 0) * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-12);
  EXPECT_NEAR(quat_angle(c.rotation(1, 1)), 30 * kPi / 180, 1e-12);
  EXPECT_NEAR(quat_angle(c.rotation(1, 2)), 45 * kPi / 180, 1e-12);
}

// Any finite angle is a rotation: one of 1e15 + 90 degrees is that angle modulo a whole turn, and
// one of 3.2e84 (a fuzzed file's, which once read as NaN and wrote a file that could not be read
// back) is a unit quaternion that survives the writer.
TEST(BvhReader, HugeAnglesAreRotationsModuloWholeTurns) {
  Result<Clip> r = parse_bvh(small_bvh({"1 2 3 1000000000000090 0 0 0 0 3.2e84 0 0 -3.2e84"}), "huge.bvh");
  ASSERT_TRUE(r.ok()) << r.message();
  const Clip& c = r.value();
  const double want = std::remainder(1000000000000090.0, 360.0);  // exact: 10 degrees
  EXPECT_NEAR(quat_angle(c.rotation(0, 0)), std::abs(want) * kPi / 180, 1e-12);
  for (int j = 0; j < c.num_joints(); ++j) {
    const Quat q = c.rotation(0, j);
    EXPECT_TRUE(std::isfinite(q.w()) && std::isfinite(q.x()) && std::isfinite(q.y()) && std::isfinite(q.z())) << j;
    EXPECT_NEAR(q.norm(), 1.0, 1e-12) << j;
  }
  Result<Clip> again = parse_bvh(format_bvh(c), "written.bvh");
  ASSERT_TRUE(again.ok()) << again.message();
  for (int j = 0; j < c.num_joints(); ++j) EXPECT_LT(quat_angle(again.value().rotation(0, j) * c.rotation(0, j).conjugate()), 1e-4) << j;
}

TEST(BvhReader, AcceptsCrlfTabsScientificNotationAndPlusSigns) {
  std::string text = small_bvh({"1e0\t+2.0E+00  3 9e1 0 0 0 0 0 0 0 0", kFrame1});
  std::string crlf;
  for (char c : text) {
    if (c == '\n') crlf += '\r';
    crlf += c;
  }
  Result<Clip> r = parse_bvh(crlf, "crlf.bvh");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r.value().root_position(0), Eigen::Vector3d(1, 2, 3));
  EXPECT_NEAR(quat_angle(r.value().rotation(0, 0)), kPi / 2, 1e-12);
}

// Issue 29: a root declared JOINT (as some exporters write it, and Blender reads) is the root.
TEST(BvhReader, ARootDeclaredJointIsTheRoot) {
  const std::string text = small_bvh({kFrame0, kFrame1});
  Result<Clip> root = parse_bvh(text, "root.bvh");
  Result<Clip> joint = parse_bvh(replace_once(text, "ROOT ", "JOINT "), "joint.bvh");
  ASSERT_TRUE(root.ok()) << root.message();
  ASSERT_TRUE(joint.ok()) << joint.message();
  EXPECT_TRUE(joint.value().skeleton.same_hierarchy(root.value().skeleton));
  EXPECT_EQ(joint.value().rotations.size(), root.value().rotations.size());
  for (std::size_t i = 0; i < root.value().rotations.size(); ++i)
    EXPECT_EQ(joint.value().rotations[i].coeffs(), root.value().rotations[i].coeffs());
  // Written back, it is a ROOT again.
  EXPECT_NE(format_bvh(joint.value()).find("ROOT "), std::string::npos);
}

TEST(BvhReader, AcceptsBlankLinesAndMissingFinalNewline) {
  std::string text = small_bvh({kFrame0, "", kFrame1});
  text.pop_back();  // no newline after the last frame
  Result<Clip> r = parse_bvh(replace_once(text, "Frames: 3", "Frames: 2"), "blank.bvh");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r.value().num_frames, 2);
}

TEST(BvhReader, ReadsVeryLongLines) {
  // 2000 joints, 200 chains of 10 below the root: one motion line of about 18,000 values.
  const int n = 2000;
  std::string text = "HIERARCHY\nROOT J0\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n";
  int open = 0;  // joints of the current chain not yet closed
  for (int j = 1; j < n; ++j) {
    text += "JOINT J" + std::to_string(j) + "\n{\nOFFSET 0 1 0\nCHANNELS 3 Xrotation Yrotation Zrotation\n";
    if (++open == 10 || j == n - 1) {
      text += "End Site\n{\nOFFSET 0 1 0\n}\n";
      for (; open > 0; --open) text += "}\n";
    }
  }
  text += "}\n";
  text += "MOTION\nFrames: 2\nFrame Time: 0.01\n";
  for (int f = 0; f < 2; ++f) {
    std::string line;
    for (int v = 0; v < 6 + 3 * (n - 1); ++v) line += (v ? " " : "") + std::to_string(0.5 * f);
    text += line + "\n";
  }
  Result<Clip> r = parse_bvh(text, "long.bvh");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r.value().num_joints(), n);
  EXPECT_EQ(r.value().root_position(1), Eigen::Vector3d(0.5, 0.5, 0.5));
}

TEST(BvhReader, PositionChannelsOnAJointReplaceItsOffset) {
  std::string text =
      replace_once(small_bvh({"0 0 0 0 0 0 7 8 9 0 0 0 0 0 0"}), "\t\tCHANNELS 3 Zrotation Yrotation Xrotation\n\t\tJOINT Head",
                   "\t\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n\t\tJOINT Head");
  Result<Clip> r = parse_bvh(text, "positions.bvh");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r.value().local_translation(0, 1), Eigen::Vector3d(7, 8, 9));
  EXPECT_EQ(r.value().num_translated, 2);
}

TEST(BvhReader, JointNamesMayHaveSpacesAndBracesOnTheSameLine) {
  std::string text = replace_once(small_bvh({kFrame0}), "JOINT Chest\n\t{", "JOINT Upper Chest {");
  Result<Clip> r = parse_bvh(text, "spaces.bvh");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(r.value().skeleton.joints[1].name, "Upper Chest");
}

// ---- malformed input: one test each -----------------------------------------------------------

TEST(BvhReaderErrors, MisspelledKeyword) {
  expect_error(replace_once(small_bvh({kFrame0}), "\t\tOFFSET 0 10 0\n\t\tCHANNELS", "\t\tOFFSET 0 10 0\n\t\tOFSET"), 9,
               "expected CHANNELS, found 'OFSET'");
}

TEST(BvhReaderErrors, MissingOffset) {
  expect_error(replace_once(small_bvh({kFrame0}), "\t\tOFFSET 0 10 0\n", ""), 8, "expected OFFSET in joint 'Chest'");
}

TEST(BvhReaderErrors, NotABvhFile) { expect_error("hello world\n", 1, "expected HIERARCHY, found 'hello'"); }

TEST(BvhReaderErrors, EmptyFile) { expect_error("", 1, "empty file"); }

TEST(BvhReaderErrors, TruncatedInHierarchy) {
  const std::string full = small_bvh({kFrame0});
  expect_error(full.substr(0, full.find("\t\t\tEnd Site")), 14, "unexpected end of file: missing '}' for joint 'Head'");
}

TEST(BvhReaderErrors, TruncatedMotion) {
  expect_error(small_bvh({kFrame0, kFrame1}, 5), kFirstMotionLine + 1, "file ends after 2 of the 5 frames");
}

TEST(BvhReaderErrors, TruncatedMidLine) {
  std::string text = small_bvh({kFrame0, kFrame1});
  text = text.substr(0, text.size() - 8);  // cut inside the last line
  expect_error(text, kFirstMotionLine + 1, "motion line has 9 values, expected 12");
}

TEST(BvhReaderErrors, MoreFramesThanDeclared) {
  expect_error(small_bvh({kFrame0, kFrame1, kFrame0}, 2), kFirstMotionLine + 2, "more motion lines than the 2");
}

TEST(BvhReaderErrors, TooFewValuesOnALine) {
  expect_error(small_bvh({kFrame0, "1 2 3 0 0 0 0 0 0 0 0"}), kFirstMotionLine + 1, "motion line has 11 values, expected 12");
}

TEST(BvhReaderErrors, TooManyValuesOnALine) {
  expect_error(small_bvh({kFrame0 + " 0"}), kFirstMotionLine, "too many values on a motion line: expected 12");
}

TEST(BvhReaderErrors, NanValue) {
  expect_error(small_bvh({kFrame0, "1 2 3 nan 0 0 0 0 0 0 0 0"}), kFirstMotionLine + 1, "non-finite value 'nan' (value 4)");
}

TEST(BvhReaderErrors, InfValue) {
  expect_error(small_bvh({"1 2 -inf 0 0 0 0 0 0 0 0 0"}), kFirstMotionLine, "non-finite value '-inf' (value 3)");
}

TEST(BvhReaderErrors, OverflowingValue) {
  expect_error(small_bvh({"1 2 1e999 0 0 0 0 0 0 0 0 0"}), kFirstMotionLine, "expected a number, found '1e999'");
}

TEST(BvhReaderErrors, NonNumericValue) {
  expect_error(small_bvh({"1 2 3 0 0 abc 0 0 0 0 0 0"}), kFirstMotionLine, "expected a number, found 'abc' (value 6)");
}

TEST(BvhReaderErrors, NanInOffset) {
  expect_error(replace_once(small_bvh({kFrame0}), "OFFSET 0 20 0", "OFFSET 0 nan 0"), 12, "non-finite value in OFFSET");
}

TEST(BvhReaderErrors, DuplicateJointNames) {
  expect_error(replace_once(small_bvh({kFrame0}), "JOINT Head", "JOINT Chest"), 10,
               "duplicate joint name 'Chest' (first defined at line 6)");
}

TEST(BvhReaderErrors, UnknownChannel) {
  expect_error(replace_once(small_bvh({kFrame0}), "CHANNELS 3 Zrotation Yrotation Xrotation\n\t\tJOINT",
                            "CHANNELS 3 Zrotation Yrotation Wrotation\n\t\tJOINT"),
               9, "unknown channel 'Wrotation'");
}

TEST(BvhReaderErrors, ChannelCountLargerThanNamesGiven) {
  expect_error(replace_once(small_bvh({kFrame0}), "CHANNELS 3 Zrotation Yrotation Xrotation\n\t\tJOINT",
                            "CHANNELS 4 Zrotation Yrotation Xrotation\n\t\tJOINT"),
               10, "unknown channel 'JOINT'");
}

TEST(BvhReaderErrors, RepeatedRotationAxis) {
  expect_error(replace_once(small_bvh({kFrame0}), "CHANNELS 3 Zrotation Yrotation Xrotation\n\t\tJOINT",
                            "CHANNELS 3 Zrotation Zrotation Xrotation\n\t\tJOINT"),
               9, "unsupported rotation channel set");
}

TEST(BvhReaderErrors, BadFrameCount) {
  expect_error(replace_once(small_bvh({kFrame0}), "Frames: 1", "Frames: many"), 22, "expected a whole number of frames");
  expect_error(replace_once(small_bvh({kFrame0}), "Frames: 1", "Frames: -3"), 22, "Frames: must be at least 1");
}

TEST(BvhReaderErrors, ZeroFramesInAFile) { expect_error(small_bvh({}, 0), 22, "Frames: must be at least 1, found 0"); }

TEST(BvhReader, HeaderAloneForLiveStreams) {
  // A live capture announces its header first, possibly with 0 frames; the frames follow one by one.
  std::string text = small_bvh({}, 0);
  Result<BvhHeader> h = parse_bvh_header(text, "live");
  ASSERT_TRUE(h.ok()) << h.message();
  EXPECT_EQ(h.value().frames, 0);
  EXPECT_DOUBLE_EQ(h.value().frame_time, 0.0333333);
  EXPECT_EQ(h.value().skeleton.size(), 3);
  BvhLineReader reader(h.value().skeleton);
  Quat rotations[3];
  Eigen::Vector3d translations[1];
  ASSERT_TRUE(reader.parse("4 5 6 90 0 0 0 30 0 0 0 -45", rotations, translations, "live", 25).ok());
  EXPECT_EQ(translations[0], Eigen::Vector3d(4, 5, 6));
  EXPECT_NEAR(quat_angle(rotations[1]), 30 * kPi / 180, 1e-12);
  const Status bad = reader.parse("4 5 6", rotations, translations, "live", 26);
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.message(), "live:26: error: motion line has 3 values, expected 12 (the channels the HIERARCHY declares)");
  EXPECT_FALSE(parse_bvh_header("HIERARCHY\nROOT\n", "live").ok());
}

TEST(BvhReader, OnlyJointsReadsTheirPrefixOfALineAndLeavesTheRest) {
  // The streaming split's first pass wants the legs only: the values up to the last of the wanted
  // joints' channels are read, the rest of the line neither parsed nor checked.
  Result<BvhHeader> h = parse_bvh_header(small_bvh({}, 0), "take");
  ASSERT_TRUE(h.ok()) << h.message();
  BvhLineReader reader(h.value().skeleton);
  reader.only_joints({1});
  Quat rotations[3] = {Quat::Identity(), Quat::Identity(), quat_from_axis_angle(Axis::Y, 0.25)};
  Eigen::Vector3d translations[1];
  ASSERT_TRUE(reader.parse("4 5 6 90 0 0 0 30 0 not numbers", rotations, translations, "take", 25).ok());
  EXPECT_EQ(translations[0], Eigen::Vector3d(4, 5, 6));
  EXPECT_NEAR(quat_angle(rotations[1]), 30 * kPi / 180, 1e-12);
  EXPECT_NEAR(quat_angle(rotations[2]), 0.25, 1e-15);  // left as it was
  // A fault inside the prefix is told as the whole line's.
  const Status short_line = reader.parse("4 5 6", rotations, translations, "take", 26);
  EXPECT_EQ(short_line.message(), "take:26: error: motion line has 3 values, expected 12 (the channels the HIERARCHY declares)");
  // Every joint again: the whole line is checked.
  reader.only_joints({});
  const Status tail = reader.parse("4 5 6 90 0 0 0 30 0 not numbers", rotations, translations, "take", 27);
  EXPECT_EQ(tail.message(), "take:27: error: expected a number, found 'not' (value 10)");
  ASSERT_TRUE(reader.parse("4 5 6 90 0 0 0 30 0 0 0 -45", rotations, translations, "take", 28).ok());
  EXPECT_NEAR(quat_angle(rotations[2]), 45 * kPi / 180, 1e-12);
}

TEST(BvhReaderErrors, BadFrameTime) {
  expect_error(small_bvh({kFrame0}, -1, "0"), 23, "Frame Time must be positive");
  expect_error(small_bvh({kFrame0}, -1, "fast"), 23, "expected a number after 'Frame Time:'");
  // Damaged frame times that once made resampling allocate gigabytes, or `info` print "inf s".
  expect_error(small_bvh({kFrame0}, -1, "1000"), 23, "Frame Time '1000' s is outside 0.00001 to 60 s");
  expect_error(small_bvh({kFrame0}, -1, "1e308"), 23, "Frame Time '1e308' s is outside 0.00001 to 60 s");
  expect_error(small_bvh({kFrame0}, -1, "1e-9"), 23, "Frame Time '1e-9' s is outside 0.00001 to 60 s");
  EXPECT_TRUE(parse_bvh(small_bvh({kFrame0}, -1, "60"), "slow.bvh").ok());
}

TEST(BvhReaderErrors, NestingIsBoundedSoTheRecursionCannotOverflowTheStack) {
  // Real rigs nest under 30 deep; 256 keeps the reader's recursion well inside any thread's stack
  // (a 2,048-deep chain overflowed 8 MB under AddressSanitizer's larger frames).
  auto chain = [](int depth) {
    std::string text = "HIERARCHY\nROOT J0\n{\nOFFSET 0 0 0\nCHANNELS 3 Xposition Yposition Zposition\n";
    for (int j = 1; j < depth; ++j) text += "JOINT J" + std::to_string(j) + "\n{\nOFFSET 0 1 0\nCHANNELS 0\n";
    text += "End Site\n{\nOFFSET 0 1 0\n}\n";
    for (int j = 0; j < depth; ++j) text += "}\n";
    return text + "MOTION\nFrames: 1\nFrame Time: 0.01\n0 0 0\n";
  };
  Result<Clip> ok = parse_bvh(chain(256), "deep.bvh");
  EXPECT_TRUE(ok.ok()) << ok.message();
  Result<Clip> deep = parse_bvh(chain(257), "deeper.bvh");
  ASSERT_FALSE(deep.ok());
  EXPECT_NE(deep.message().find("joints nested more than 256 deep"), std::string::npos) << deep.message();
  Result<Clip> hostile = parse_bvh(chain(100000), "hostile.bvh");
  EXPECT_FALSE(hostile.ok());
}

TEST(BvhReaderErrors, NamesThatWouldNotReadBackAreRefused) {
  // Found by fuzz_bvh's round trip: "JOINT Arm\x0e{\t{" read as a joint named "Arm\x0e{", which
  // the writer then wrote as "JOINT Arm\x0e{" and the reader took apart differently.
  const std::string good = small_bvh({kFrame0});
  const std::string joint = good.substr(good.find("JOINT ") + 6, good.find('\n', good.find("JOINT ")) - good.find("JOINT ") - 6);
  expect_error(replace_once(good, "JOINT " + joint, "JOINT " + joint + "\x0e{\t{"), 6,
               "JOINT name '" + joint + "\\x0e{' holds a control character (a missing line break, or a damaged file?)");
  expect_error(replace_once(good, "JOINT " + joint, "JOINT " + joint + "{\t{"), 6, "JOINT name '" + joint + "{' holds a brace");
  expect_error(replace_once(good, "JOINT " + joint, "JOINT " + joint + std::string(1, '\0') + "x"), 6, "holds a control character");
  // Spaces and tabs inside a name are fine and survive the round trip (3ds Max: "Bip01 L Thigh").
  Result<Clip> spaced = parse_bvh(replace_once(good, "JOINT " + joint, "JOINT Bip01 L\tThigh"), "spaced.bvh");
  ASSERT_TRUE(spaced.ok()) << spaced.message();
  Result<Clip> back = parse_bvh(format_bvh(spaced.value()), "back.bvh");
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(back.value().skeleton.joints[1].name, "Bip01 L\tThigh");
}

TEST(BvhReaderErrors, OverlongJointNamesAreRefusedAndCutInTheMessage) {
  // A file with CR-only line ends reads as one line: the "name" after ROOT is the whole file.
  std::string cr_only = small_bvh({kFrame0});
  for (char& c : cr_only)
    if (c == '\n') c = '\r';
  Result<Clip> r = parse_bvh(cr_only, "mac.bvh");
  ASSERT_FALSE(r.ok());
  EXPECT_LT(r.message().size(), 200u) << r.message();
  EXPECT_NE(r.message().find("ROOT name 'Hips\\x0d"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("...' is longer than 256 characters"), std::string::npos) << r.message();
}

TEST(BvhReaderErrors, MissingMotionSection) {
  const std::string full = small_bvh({kFrame0});
  expect_error(full.substr(0, full.find("MOTION")), 21, "expected MOTION after the hierarchy, found end of file");
}

TEST(BvhReaderErrors, SecondRoot) {
  const std::string full = small_bvh({kFrame0});
  const std::string hierarchy = full.substr(full.find("ROOT"), full.find("MOTION") - full.find("ROOT"));
  expect_error(replace_once(full, "MOTION", replace_once(hierarchy, "ROOT Hips", "ROOT Hips2") + "MOTION"), 21, "second ROOT 'Hips2'");
}

TEST(BvhReaderErrors, MissingFileNamesThePath) {
  Result<Clip> r = read_bvh("/nonexistent/walk.bvh");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.message().rfind("/nonexistent/walk.bvh: error: cannot open", 0), 0u) << r.message();
}

TEST(BvhReaderErrors, ReadErrorsNameThePathGiven) {
  const std::string path = testing::temp_path("broken.bvh");
  ASSERT_TRUE(write_file_atomically(path, small_bvh({kFrame0}, 3)).ok());
  Result<Clip> r = read_bvh(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.message().rfind(path + ":" + std::to_string(kFirstMotionLine) + ": error: ", 0), 0u) << r.message();
}

}  // namespace
}  // namespace decouple

namespace decouple {
namespace {

TEST(BvhNumbers, FastPathIsBitIdenticalToFromChars) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> mag(-8, 8);
  std::uniform_int_distribution<int> prec(0, 17), sign(0, 1), style(0, 2);
  for (int i = 0; i < 200000; ++i) {
    const double v = (sign(rng) ? -1 : 1) * std::pow(10.0, mag(rng));
    char buf[64];
    const int p = prec(rng);
    const int s = style(rng);
    std::snprintf(buf, sizeof buf, s == 0 ? "%.*f" : s == 1 ? "%.*e" : "%.*g", p, v);
    double ours = 0, reference = 0;
    ASSERT_TRUE(parse_bvh_number(buf, ours)) << buf;
    std::from_chars(buf, buf + std::strlen(buf), reference);
    ASSERT_EQ(std::memcmp(&ours, &reference, sizeof(double)), 0) << buf;
  }
  for (const char* token : {"0", "-0", "0.000", "5.", ".5", "-.25", "+7", "1e22", "1e-22", "123456789012345", "1234567890123456789",
                            "0.00000000000000000001", "1E+3"}) {
    double ours = 0, reference = 0;
    ASSERT_TRUE(parse_bvh_number(token, ours)) << token;
    const char* b = token[0] == '+' ? token + 1 : token;
    std::from_chars(b, b + std::strlen(b), reference);
    EXPECT_EQ(std::memcmp(&ours, &reference, sizeof(double)), 0) << token;
  }
  double x;
  for (const char* bad : {"", "-", "+", "e5", "1e", "1.2.3", "12a", "--1", "0x10", "1e+"}) EXPECT_FALSE(parse_bvh_number(bad, x)) << bad;
  EXPECT_TRUE(parse_bvh_number("nan", x));
  EXPECT_TRUE(std::isnan(x));
}

// Random edits of a valid file (bytes replaced, inserted, deleted; drawn from the characters that
// matter to the grammar): each must give a clip that passes validation or a one-line error naming
// the file, never a crash or a hang.
TEST(BvhReaderErrors, RandomEditsGiveAClipOrAOneLineError) {
  const std::string good = testing::small_bvh({"1 2 3 10 20 30 1 2 3 4 5 6", "1.5 2 3 11 21 31 1 2 3 4 5 6", "2 2 3 12 22 32 1 2 3 4 5 6"});
  const std::string alphabet = std::string("0123456789.-+eE \t\n\r{}:#ROTJINEHFMXYZxyzaefgnOFFSETCHANNELSEnd Site\xff") + '\0';
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> edits(1, 4), kind(0, 2);
  std::uniform_int_distribution<std::size_t> pick(0, alphabet.size() - 1);
  int parsed = 0, refused = 0;
  for (int trial = 0; trial < 5000; ++trial) {
    std::string text = good;
    for (int e = edits(rng); e > 0 && !text.empty(); --e) {
      const std::size_t at = std::uniform_int_distribution<std::size_t>(0, text.size() - 1)(rng);
      const char c = alphabet[pick(rng)];
      switch (kind(rng)) {
        case 0:
          text[at] = c;
          break;
        case 1:
          text.insert(text.begin() + static_cast<std::ptrdiff_t>(at), c);
          break;
        default:
          text.erase(at, 1);
          break;
      }
    }
    Result<Clip> r = parse_bvh(text, "fuzz.bvh");
    if (r.ok()) {
      ++parsed;
      ASSERT_TRUE(r.value().skeleton.validate().ok()) << text;
      ASSERT_EQ(r.value().rotations.size(), static_cast<std::size_t>(r.value().num_frames) * r.value().num_joints());
      for (const Quat& q : r.value().rotations) ASSERT_NEAR(q.norm(), 1.0, 1e-9) << text;
      ASSERT_TRUE(r.value().frame_time > 0.0 && std::isfinite(r.value().frame_time));
    } else {
      ++refused;
      ASSERT_EQ(r.message().rfind("fuzz.bvh", 0), 0u) << r.message();
      ASSERT_NE(r.message().find("error: "), std::string::npos) << r.message();
      ASSERT_EQ(r.message().find('\n'), std::string::npos) << r.message();
    }
  }
  // Both outcomes are exercised (most edits break the file; edits inside numbers often do not).
  EXPECT_GT(parsed, 100);
  EXPECT_GT(refused, 1000);
}

}  // namespace
}  // namespace decouple
