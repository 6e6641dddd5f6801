// The synthetic corpus: skeleton layout, actors, determinism, planted feet, joint limits,
// smoothness, and the ground truth (O = E_true * B_true, E only on the gesture joints).

#include "core/file_io.h"
#include "core/tsv.h"
#include "motion/bvh.h"
#include "motion/kinematics.h"
#include "motion/rest_pose.h"
#include "synth/corpus.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace decouple::synth {
namespace {

// A small corpus covering every program once as neutral clips, plus expressive clips; written
// once for the whole suite.
CorpusOptions small_options() {
  CorpusOptions o;
  o.seed = 7;
  o.neutral = static_cast<int>(all_mechanics_programs().size());
  o.expressive = 12;
  o.seconds = 6.0;
  o.fps = 60.0;
  o.actors = 5;
  return o;
}

struct ManifestRow {
  std::map<std::string, std::string> field;
  const std::string& operator[](const std::string& k) const { return field.at(k); }
};

std::vector<ManifestRow> read_manifest(const std::string& dir) {
  Result<TsvTable> t = read_tsv(dir + "/MANIFEST.tsv");
  EXPECT_TRUE(t.ok()) << t.message();
  std::vector<ManifestRow> rows;
  if (!t) return rows;
  for (std::size_t r = 0; r < t.value().rows.size(); ++r) {
    ManifestRow row;
    for (const std::string& column : t.value().columns) row.field[column] = t.value().cell(r, column);
    rows.push_back(row);
  }
  return rows;
}

std::vector<std::array<int, 2>> read_contacts(const std::string& path) {
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  std::vector<std::array<int, 2>> out;
  while (std::getline(in, line)) {
    int f, l, r;
    char c1, c2;
    std::istringstream s(line);
    s >> f >> c1 >> l >> c2 >> r;
    out.push_back({l, r});
  }
  return out;
}

const std::string& corpus_dir() {
  static const std::string dir = [] {
    const std::string d = decouple::testing::temp_path("synth_corpus");
    const Status st = write_corpus(small_options(), d);
    EXPECT_TRUE(st.ok()) << st.message();
    return d;
  }();
  return dir;
}

Clip read(const std::string& path) {
  Result<Clip> r = read_bvh(path);
  EXPECT_TRUE(r.ok()) << r.message();
  return r.ok() ? r.value() : Clip{};
}

TEST(SynthActor, SkeletonHasTheCmuLayout) {
  const Skeleton s = make_cmu_skeleton(ActorShape{});
  ASSERT_TRUE(s.validate().ok()) << s.validate().message();
  const std::vector<std::string> names = {
      "Hips",          "LHipJoint",    "LeftUpLeg",    "LeftLeg",     "LeftFoot",        "LeftToeBase",     "RHipJoint",      "RightUpLeg",
      "RightLeg",      "RightFoot",    "RightToeBase", "LowerBack",   "Spine",           "Spine1",          "Neck",           "Neck1",
      "Head",          "LeftShoulder", "LeftArm",      "LeftForeArm", "LeftHand",        "LeftFingerBase",  "LeftHandIndex1", "LThumb",
      "RightShoulder", "RightArm",     "RightForeArm", "RightHand",   "RightFingerBase", "RightHandIndex1", "RThumb"};
  ASSERT_EQ(s.size(), static_cast<int>(names.size()));
  for (int j = 0; j < s.size(); ++j) EXPECT_EQ(s.joints[j].name, names[j]);
  EXPECT_EQ(s.channel_count(), 96);
  EXPECT_EQ(s.end_site_count(), 7);
}

TEST(SynthActor, SameHierarchyAsTheRealCmuClips) {
  const auto clips = decouple::testing::real_clips("neutral");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  Result<Clip> real = read_bvh(clips.front());
  ASSERT_TRUE(real.ok()) << real.message();
  const Skeleton s = make_cmu_skeleton(ActorShape{});
  EXPECT_TRUE(s.same_hierarchy(real.value().skeleton)) << s.hierarchy_differences(real.value().skeleton);
}

TEST(SynthActor, ActorsSpanTheHeightRangeAndStandUpright) {
  const std::vector<ActorShape> actors = make_actors(3, 8);
  double lo = 1e9, hi = 0;
  for (const ActorShape& a : actors) {
    const Skeleton s = make_cmu_skeleton(a);
    const double h = standing_height(s);
    lo = std::min(lo, h);
    hi = std::max(hi, h);
    EXPECT_NEAR(h, a.stature_cm, 0.05 * a.stature_cm);
    const RestPoseFacts rest = rest_pose_facts(s);
    EXPECT_TRUE(rest.upright);
    EXPECT_LT(rest.height, h);  // CMU's rest pose splays the legs
  }
  EXPECT_LT(lo, 160.0);
  EXPECT_GT(hi, 185.0);
  EXPECT_GE(lo, 140.0);
  EXPECT_LE(hi, 200.0);
}

TEST(SynthCorpus, SameSeedGivesByteIdenticalFilesAndAnotherSeedDoesNot) {
  CorpusOptions o = small_options();
  o.neutral = 3;
  o.expressive = 2;
  o.seconds = 2.0;
  const std::string a = decouple::testing::temp_path("det_a"), b = decouple::testing::temp_path("det_b"),
                    c = decouple::testing::temp_path("det_c");
  ASSERT_TRUE(write_corpus(o, a).ok());
  ASSERT_TRUE(write_corpus(o, b).ok());
  o.seed += 1;
  ASSERT_TRUE(write_corpus(o, c).ok());
  int files = 0, differing_from_c = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(a)) {
    if (!e.is_regular_file()) continue;
    const auto rel = std::filesystem::relative(e.path(), a);
    Result<std::string> x = read_file(e.path().string()), y = read_file((b / rel).string());
    ASSERT_TRUE(x.ok() && y.ok()) << rel;
    EXPECT_EQ(x.value(), y.value()) << rel;
    ++files;
    Result<std::string> z = read_file((c / rel).string());
    if (!z.ok() || z.value() != x.value()) ++differing_from_c;
  }
  EXPECT_EQ(files, 1 + 5 + 5 + 2 * 2);  // manifest, clips, contacts, truth pairs
  EXPECT_GT(differing_from_c, files / 2);
}

TEST(SynthCorpus, ManifestListsEveryClipWithItsFiles) {
  const auto rows = read_manifest(corpus_dir());
  const CorpusOptions o = small_options();
  ASSERT_EQ(rows.size(), static_cast<std::size_t>(o.neutral + o.expressive));
  std::set<std::string> programs;
  for (const ManifestRow& r : rows) {
    programs.insert(r["program"]);
    EXPECT_TRUE(std::filesystem::exists(corpus_dir() + "/" + r["file"])) << r["file"];
    EXPECT_TRUE(std::filesystem::exists(corpus_dir() + "/" + r["contacts"])) << r["contacts"];
    if (r["set"] == "expressive") {
      EXPECT_NE(r["gestures"], "-");
      EXPECT_TRUE(std::filesystem::exists(corpus_dir() + "/" + r["mechanics"]));
      EXPECT_TRUE(std::filesystem::exists(corpus_dir() + "/" + r["expression"]));
    } else {
      EXPECT_EQ(r["set"], "neutral");
      EXPECT_EQ(r["gestures"], "-");
    }
  }
  EXPECT_EQ(programs.size(), all_mechanics_programs().size());
  // The typed reader the tools use agrees with it.
  Result<std::vector<CorpusEntry>> entries = read_corpus_manifest(corpus_dir());
  ASSERT_TRUE(entries.ok()) << entries.message();
  ASSERT_EQ(entries.value().size(), rows.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(entries.value()[i].file, rows[i]["file"]);
    EXPECT_EQ(entries.value()[i].expressive, rows[i]["set"] == "expressive");
    EXPECT_EQ(entries.value()[i].expression, rows[i]["expression"] == "-" ? "" : rows[i]["expression"]);
  }
  EXPECT_NE(read_corpus_manifest(corpus_dir() + "/neutral").message().find("MANIFEST.tsv: error: cannot open"), std::string::npos);
}

TEST(SynthCorpus, FeetStayPlantedDuringPlannedStanceAsWrittenAndReadBack) {
  for (const ManifestRow& r : read_manifest(corpus_dir())) {
    const Clip c = read(corpus_dir() + "/" + r["file"]);
    const auto contacts = read_contacts(corpus_dir() + "/" + r["contacts"]);
    ASSERT_EQ(static_cast<int>(contacts.size()), c.num_frames);
    const GlobalPoses g = forward_kinematics(c);
    const int toe[2] = {c.skeleton.find("LeftToeBase"), c.skeleton.find("RightToeBase")};
    double worst = 0.0, swing_travel = 0.0;
    int stance_frames = 0;
    for (int k = 0; k < 2; ++k)
      for (int f = 0; f + 1 < c.num_frames; ++f) {
        const double step = (g.position(f + 1, toe[k]) - g.position(f, toe[k])).norm();
        if (contacts[f][k] && contacts[f + 1][k]) {
          worst = std::max(worst, step / c.frame_time);
          ++stance_frames;
        } else {
          swing_travel += step;
        }
        EXPECT_GE(g.position(f, toe[k]).y(), 0.0) << r["file"] << " frame " << f;  // never under the floor
      }
    EXPECT_LT(worst, 0.5) << r["file"] << ": ball of the foot moved (cm/s) during planned stance";
    EXPECT_GT(stance_frames, 0) << r["file"];
    const bool steps = r["program"] != "idle" && r["program"] != "squat" &&
                       !(r["program"] == "tiptoe" && r["params"].find("walk_speed=0.0000") != std::string::npos);
    if (steps) {
      EXPECT_GT(swing_travel, 50.0) << r["file"] << ": feet should travel in swing";
    }
  }
}

// Anatomical limits on local joint rotations (degrees, relative to the CMU rest pose: arms out,
// legs 20 degrees apart). Knees and elbows are checked as hinge angles separately.
const std::map<std::string, double>& rotation_limits() {
  static const std::map<std::string, double> limits = {
      {"LHipJoint", 0.0},      {"RHipJoint", 0.0},       {"LeftUpLeg", 120.0},    {"RightUpLeg", 120.0},    {"LeftFoot", 60.0},
      {"RightFoot", 60.0},     {"LeftToeBase", 60.0},    {"RightToeBase", 60.0},  {"LowerBack", 35.0},      {"Spine", 35.0},
      {"Spine1", 35.0},        {"Neck", 50.0},           {"Neck1", 50.0},         {"Head", 60.0},           {"LeftShoulder", 30.0},
      {"RightShoulder", 30.0}, {"LeftArm", 170.0},       {"RightArm", 170.0},     {"LeftHand", 45.0},       {"RightHand", 45.0},
      {"LeftFingerBase", 0.0}, {"RightFingerBase", 0.0}, {"LeftHandIndex1", 0.0}, {"RightHandIndex1", 0.0}, {"LThumb", 0.0},
      {"RThumb", 0.0}};
  return limits;
}

TEST(SynthCorpus, JointsStayWithinHumanLimits) {
  for (const ManifestRow& r : read_manifest(corpus_dir())) {
    const Clip c = read(corpus_dir() + "/" + r["file"]);
    const GlobalPoses g = forward_kinematics(c);
    for (int f = 0; f < c.num_frames; ++f) {
      for (const auto& [name, limit] : rotation_limits()) {
        const double deg = quat_angle(c.rotation(f, c.skeleton.find(name))) * kDegreesPerRadian;
        ASSERT_LE(deg, limit + 1e-3) << r["file"] << " frame " << f << " joint " << name;
      }
      // Knees: 0..150 degrees of flexion, bending forwards (the knee ahead of the hip-ankle line).
      for (const char* side : {"Left", "Right"}) {
        const Eigen::Vector3d hip = g.position(f, c.skeleton.find(std::string(side) + "UpLeg"));
        const Eigen::Vector3d knee = g.position(f, c.skeleton.find(std::string(side) + "Leg"));
        const Eigen::Vector3d ankle = g.position(f, c.skeleton.find(std::string(side) + "Foot"));
        const double flexion =
            std::acos(std::clamp((knee - hip).normalized().dot((ankle - knee).normalized()), -1.0, 1.0)) * kDegreesPerRadian;
        ASSERT_LE(flexion, 150.0) << r["file"] << " frame " << f << " " << side << " knee";
        if (flexion > 10.0) {
          const Quat foot = g.rotation(f, c.skeleton.find(std::string(side) + "Foot"));
          const Eigen::Vector3d forward = foot * Eigen::Vector3d::UnitZ();
          const Eigen::Vector3d mid = 0.5 * (hip + ankle);
          ASSERT_GT((knee - mid).dot(forward), 0.0) << r["file"] << " frame " << f << " " << side << " knee bends backwards";
        }
        const Eigen::Vector3d shoulder = g.position(f, c.skeleton.find(std::string(side) + "ForeArm"));
        const Eigen::Vector3d wrist = g.position(f, c.skeleton.find(std::string(side) + "Hand"));
        const Eigen::Vector3d arm = g.position(f, c.skeleton.find(std::string(side) + "Arm"));
        const double elbow =
            std::acos(std::clamp((shoulder - arm).normalized().dot((wrist - shoulder).normalized()), -1.0, 1.0)) * kDegreesPerRadian;
        ASSERT_LE(elbow, 150.0) << r["file"] << " frame " << f << " " << side << " elbow";
      }
    }
  }
}

TEST(SynthCorpus, MotionIsSmoothWithoutPops) {
  // At 60 Hz no local joint rotation turns more than 15 degrees between frames (900 deg/s, past
  // the fastest arm swings here); a sign flip or a pop would be tens of degrees.
  for (const ManifestRow& r : read_manifest(corpus_dir())) {
    const Clip c = read(corpus_dir() + "/" + r["file"]);
    double worst = 0.0;
    std::string where;
    for (int f = 1; f < c.num_frames; ++f)
      for (int j = 0; j < c.num_joints(); ++j) {
        const double d = angle_between(c.rotation(f - 1, j), c.rotation(f, j)) * kDegreesPerRadian;
        if (d > worst) {
          worst = d;
          where = c.skeleton.joints[j].name + " frame " + std::to_string(f);
        }
      }
    EXPECT_LT(worst, 15.0) << r["file"] << " at " << where;
  }
}

TEST(SynthCorpus, HeadStaysLevelInNeutralClips) {
  for (const ManifestRow& r : read_manifest(corpus_dir())) {
    if (r["set"] != "neutral") continue;
    const Clip c = read(corpus_dir() + "/" + r["file"]);
    const GlobalPoses g = forward_kinematics(c);
    const int head = c.skeleton.find("Head");
    for (int f = 0; f < c.num_frames; ++f) {
      const Eigen::Vector3d up = g.rotation(f, head) * Eigen::Vector3d::UnitY();
      ASSERT_GT(up.y(), std::cos(5.0 / kDegreesPerRadian)) << r["file"] << " frame " << f;
    }
  }
}

TEST(SynthCorpus, WalkAndRunSpeedsFollowTheirParameters) {
  for (const ManifestRow& r : read_manifest(corpus_dir())) {
    if (r["set"] != "neutral" || (r["program"] != "walk" && r["program"] != "run")) continue;
    const Clip c = read(corpus_dir() + "/" + r["file"]);
    const std::string& params = r["params"];
    const double speed = std::stod(params.substr(params.find("speed=") + 6));
    const Eigen::Vector3d d = c.root_position(c.num_frames - 1) - c.root_position(0);
    // Path length over time, in m/s; the heading wanders a little, so allow 10%.
    double length = 0.0;
    for (int f = 1; f < c.num_frames; ++f) {
      Eigen::Vector3d step = c.root_position(f) - c.root_position(f - 1);
      step.y() = 0.0;
      length += step.norm();
    }
    (void)d;
    EXPECT_NEAR(length / 100.0 / c.duration(), speed, 0.1 * speed + 0.05) << r["file"];
  }
}

// Heading-frame forward coordinate of joint j relative to the hips at frame f.
double forward_of_hips(const Clip& c, const GlobalPoses& g, int f, int j) {
  const Eigen::Vector3d d = g.position(f, j) - g.position(f, 0);
  Eigen::Vector3d facing = g.rotation(f, 0) * Eigen::Vector3d::UnitZ();
  facing.y() = 0.0;
  (void)c;
  return d.dot(facing.normalized());
}

TEST(SynthCorpus, ArmsSwingAgainstTheLegsAndTheTrunkLeansWithSpeed) {
  std::map<std::string, double> lean;  // mean forward tilt of the thorax, degrees, per program
  for (const ManifestRow& r : read_manifest(corpus_dir())) {
    if (r["set"] != "neutral") continue;
    const Clip c = read(corpus_dir() + "/" + r["file"]);
    const GlobalPoses g = forward_kinematics(c);
    double tilt = 0.0;
    for (int f = 0; f < c.num_frames; ++f) {
      const Eigen::Vector3d up = g.rotation(f, c.skeleton.find("Spine1")) * Eigen::Vector3d::UnitY();
      Eigen::Vector3d facing = g.rotation(f, 0) * Eigen::Vector3d::UnitZ();
      facing.y() = 0.0;
      tilt += std::asin(std::clamp(up.dot(facing.normalized()), -1.0, 1.0)) * kDegreesPerRadian / c.num_frames;
    }
    lean[r["program"]] = tilt;
    if (r["program"] != "walk" && r["program"] != "run") continue;
    // The left hand is forward when the left foot is back: negative correlation.
    const int hand = c.skeleton.find("LeftHand"), foot = c.skeleton.find("LeftFoot");
    double sh = 0, sf = 0, shh = 0, sff = 0, shf = 0;
    const int n = c.num_frames;
    for (int f = 0; f < n; ++f) {
      const double h = forward_of_hips(c, g, f, hand), x = forward_of_hips(c, g, f, foot);
      sh += h;
      sf += x;
      shh += h * h;
      sff += x * x;
      shf += h * x;
    }
    const double cov = shf / n - sh / n * sf / n;
    const double corr = cov / std::sqrt((shh / n - sh * sh / n / n) * (sff / n - sf * sf / n / n));
    EXPECT_LT(corr, -0.5) << r["file"];
  }
  EXPECT_GT(lean["run"], lean["walk"] + 2.0);
  EXPECT_GT(lean["walk"], lean["backward"]);
}

TEST(SynthTruth, ExpressionTimesMechanicsGivesTheClip) {
  int checked = 0;
  for (const ManifestRow& r : read_manifest(corpus_dir())) {
    if (r["set"] != "expressive") continue;
    const Clip o = read(corpus_dir() + "/" + r["file"]);
    const Clip b = read(corpus_dir() + "/" + r["mechanics"]);
    const Clip e = read(corpus_dir() + "/" + r["expression"]);
    ASSERT_EQ(o.num_frames, b.num_frames);
    ASSERT_EQ(o.num_frames, e.num_frames);
    double worst = 0.0;
    for (int f = 0; f < o.num_frames; ++f) {
      EXPECT_LT((e.root_position(f) - o.root_position(f)).norm(), 1e-5);
      EXPECT_LT(angle_between(e.rotation(f, 0), o.rotation(f, 0)), 1e-5);
      for (int j = 1; j < o.num_joints(); ++j)
        worst = std::max(worst, angle_between(e.rotation(f, j) * b.rotation(f, j), o.rotation(f, j)));
    }
    EXPECT_LT(worst, 1e-5) << r["file"] << " (radians)";
    ++checked;
  }
  EXPECT_EQ(checked, small_options().expressive);
}

TEST(SynthTruth, ExpressiveClipsDifferFromMechanicsOnlyOnGestureJoints) {
  for (const ManifestRow& r : read_manifest(corpus_dir())) {
    if (r["set"] != "expressive") continue;
    const Clip o = read(corpus_dir() + "/" + r["file"]);
    const Clip b = read(corpus_dir() + "/" + r["mechanics"]);
    std::set<std::string> allowed;
    std::istringstream list(r["gesture_joints"]);
    std::string name;
    while (std::getline(list, name, ',')) allowed.insert(name);
    std::set<std::string> moved;
    for (int j = 0; j < o.num_joints(); ++j) {
      double worst = 0.0;
      for (int f = 0; f < o.num_frames; ++f) worst = std::max(worst, angle_between(o.rotation(f, j), b.rotation(f, j)));
      if (worst > 1e-6) moved.insert(o.skeleton.joints[j].name);
    }
    for (const std::string& j : moved) EXPECT_TRUE(allowed.count(j)) << r["file"] << ": " << j << " moved by E";
    EXPECT_FALSE(moved.empty()) << r["file"] << ": the gestures changed nothing";
    EXPECT_EQ(o.root_position(0), b.root_position(0));
  }
}

TEST(SynthCorpus, OptionsAreValidated) {
  CorpusOptions o;
  o.fps = 0;
  EXPECT_NE(o.validate().message().find("--fps"), std::string::npos);
  o = CorpusOptions{};
  o.neutral = 0;
  o.expressive = 0;
  EXPECT_FALSE(o.validate().ok());
  o = CorpusOptions{};
  o.actors = 0;
  EXPECT_NE(o.validate().message().find("--actors"), std::string::npos);
  const Status st = write_corpus(CorpusOptions{}, "/proc/forbidden/corpus");
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("/proc/forbidden/corpus"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace decouple::synth
