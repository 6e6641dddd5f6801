#pragma once
// How far apart two takes of one skeleton are, joint by joint: what `decouple compare` prints
// (a conversion against its source, a float16 model's layers against the float32 ones).

#include "core/result.h"
#include "motion/clip.h"

#include <string>
#include <vector>

namespace decouple {

/// One joint's differences over all frames.
struct JointDifference {
  std::string joint;
  double mean_angle_deg = 0, max_angle_deg = 0;  ///< between the local rotations
  double max_distance = 0;                       ///< between the global positions, file units
};

/// Per joint of `a`, in skeleton order, then a last row "all joints". Error (naming `source_b`)
/// when the clips differ in joint names, parents or frame count (channel orders may differ).
Result<std::vector<JointDifference>> compare_clips(const Clip& a, const Clip& b, const std::string& source_b);

}  // namespace decouple
