#pragma once
// Helpers shared by the test suites: where the real clips are, temporary paths, small BVH texts.

#include "motion/clip.h"

#include <string>
#include <vector>

namespace decouple::testing {

/// Largest differences between two clips of the same layout: the angle between corresponding
/// rotations (degrees) and any translation or OFFSET coordinate (file units).
struct ClipDifference {
  double max_angle_deg = 0.0;
  double max_translation = 0.0;
};
ClipDifference compare_clips(const Clip& a, const Clip& b);

/// The folder of real clips: $DECOUPLE_DATA_DIR, else the configured default; "" when neither
/// names an existing folder.
std::string data_dir();

/// Every *.bvh below data_dir() (recursively) but those in other-rigs/, sorted; `subfolder`
/// restricts to e.g. "neutral".
std::vector<std::string> real_clips(const std::string& subfolder = "");

/// True when real clips may be absent: false when DECOUPLE_REQUIRE_DATA is set (CI sets it), so
/// a missing data folder fails there instead of skipping.
bool data_is_optional();

/// A fresh path in a per-process temporary folder (the file does not exist yet). The folder is
/// removed when the process ends with every test passed; after a failure, or with
/// DECOUPLE_KEEP_TEST_FILES set, it stays and its path is printed.
std::string temp_path(const std::string& name);

/// A two-joint-chain BVH (Hips with 6 channels -> Chest -> Head with End Site) with the given
/// motion lines (each "x y z rz ry rx rz ry rx rz ry rx") and "Frames:" count.
std::string small_bvh(const std::vector<std::string>& motion_lines, int declared_frames = -1, const std::string& frame_time = "0.0333333");

}  // namespace decouple::testing

/// Skips (or, with DECOUPLE_REQUIRE_DATA, fails) the current test when there are no real clips.
#define DECOUPLE_REQUIRE_REAL_CLIPS(clips)                                                                                                 \
  do {                                                                                                                                     \
    if ((clips).empty()) {                                                                                                                 \
      if (::decouple::testing::data_is_optional()) GTEST_SKIP() << "no real clips found: set DECOUPLE_DATA_DIR (default ../shared/mocap)"; \
      FAIL() << "DECOUPLE_REQUIRE_DATA is set but no real clips were found in '" << ::decouple::testing::data_dir() << "'";                \
    }                                                                                                                                      \
  } while (false)
