#include "test_support.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include <unistd.h>

namespace fs = std::filesystem;

namespace decouple::testing {

std::string data_dir() {
  const char* env = std::getenv("DECOUPLE_DATA_DIR");
  std::string dir = env && *env ? env : DECOUPLE_DEFAULT_DATA_DIR;
  std::error_code ec;
  return !dir.empty() && fs::is_directory(dir, ec) ? dir : "";
}

std::vector<std::string> real_clips(const std::string& subfolder) {
  std::vector<std::string> out;
  const std::string dir = data_dir();
  if (dir.empty()) return out;
  const fs::path root = subfolder.empty() ? fs::path(dir) : fs::path(dir) / subfolder;
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return out;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    // other-rigs/ holds captures on rigs the model's skeleton is not (Mixamo, SFU, MocapBank),
    // for skeleton mapping; the tests of the CMU-shaped reader and features skip them.
    if (entry.is_regular_file() && entry.path().extension() == ".bvh" && entry.path().string().find("/other-rigs/") == std::string::npos)
      out.push_back(entry.path().string());
  }
  std::sort(out.begin(), out.end());
  return out;
}

ClipDifference compare_clips(const Clip& a, const Clip& b) {
  ClipDifference d;
  for (int f = 0; f < a.num_frames; ++f)
    for (int j = 0; j < a.num_joints(); ++j) {
      d.max_angle_deg = std::max(d.max_angle_deg, angle_between(a.rotation(f, j), b.rotation(f, j)) * 180.0 / M_PI);
      d.max_translation = std::max(d.max_translation, (a.local_translation(f, j) - b.local_translation(f, j)).cwiseAbs().maxCoeff());
    }
  for (int j = 0; j < a.num_joints(); ++j)
    d.max_translation = std::max(d.max_translation, (a.skeleton.joints[j].offset - b.skeleton.joints[j].offset).cwiseAbs().maxCoeff());
  return d;
}

bool data_is_optional() {
  const char* env = std::getenv("DECOUPLE_REQUIRE_DATA");
  return !(env && *env && std::string(env) != "0");
}

namespace {

// The per-process folder of temp_path. It is removed when the process ends with every test
// passed (CTest runs each test in its own process, so thousands of runs would pile up in /tmp);
// after a failure it stays, for a look at what the test wrote, and its path is printed.
struct TestFolder {
  fs::path path = fs::temp_directory_path() / ("decouple_tests_" + std::to_string(::getpid()));
  TestFolder() { fs::create_directories(path); }
  ~TestFolder() {
    std::error_code ec;
    const ::testing::UnitTest* run = ::testing::UnitTest::GetInstance();
    if (run->Failed() || std::getenv("DECOUPLE_KEEP_TEST_FILES")) {
      std::fprintf(stderr, "test files kept in %s\n", path.c_str());
      return;
    }
    fs::remove_all(path, ec);
  }
};

}  // namespace

std::string temp_path(const std::string& name) {
  static const TestFolder folder;
  static int counter = 0;
  return (folder.path / (std::to_string(counter++) + "_" + name)).string();
}

std::string small_bvh(const std::vector<std::string>& motion_lines, int declared_frames, const std::string& frame_time) {
  std::string s =
      "HIERARCHY\n"
      "ROOT Hips\n"
      "{\n"
      "\tOFFSET 0 0 0\n"
      "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n"
      "\tJOINT Chest\n"
      "\t{\n"
      "\t\tOFFSET 0 10 0\n"
      "\t\tCHANNELS 3 Zrotation Yrotation Xrotation\n"
      "\t\tJOINT Head\n"
      "\t\t{\n"
      "\t\t\tOFFSET 0 20 0\n"
      "\t\t\tCHANNELS 3 Zrotation Yrotation Xrotation\n"
      "\t\t\tEnd Site\n"
      "\t\t\t{\n"
      "\t\t\t\tOFFSET 0 5 0\n"
      "\t\t\t}\n"
      "\t\t}\n"
      "\t}\n"
      "}\n"
      "MOTION\n";
  s += "Frames: " + std::to_string(declared_frames < 0 ? static_cast<int>(motion_lines.size()) : declared_frames) + "\n";
  s += "Frame Time: " + frame_time + "\n";
  for (const std::string& line : motion_lines) s += line + "\n";
  return s;
}

}  // namespace decouple::testing
