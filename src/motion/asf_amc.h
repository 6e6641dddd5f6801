#pragma once
// CMU's native motion capture format: an ASF file (the skeleton of one subject) and AMC files (its
// motion), read into a Clip on the same skeleton the BVH conversions in ../shared/mocap use.
//
// What the ASF states is followed: `:units` (length: file units are 1/length inches, CMU's 0.45;
// angle: deg or rad), the root's `order`, `axis`, `position` and `orientation`, and per bone its
// `direction`, `length`, `axis` (angles and their order), `dof` (any subset, in any order) and
// `limits` (read and checked for form; values outside them are kept, as captured). A bone's local
// rotation is C * M * C^-1, with C its `axis` rotation and M its dof rotations applied in the
// order the dof line lists them (the first listed acts first). Joints sit at the start of their
// bone, so a joint's OFFSET is its parent bone's direction times length; a bone with no children
// ends in an End Site. Lengths come out in centimetres, Y up as CMU captured.
//
// Joint names: CMU's bone names become the MotionBuilder-style names of the BVH conversions
// (root -> Hips, lfemur -> LeftUpLeg, ...; SOURCES.md lists them); other names are kept. Every
// joint but the root gets Z Y X rotation channels, the root X Y Z position channels too, so an
// imported clip writes the same BVH layout as those conversions.
//
// Errors are one line naming the file and line, as the BVH reader's: "02.asf:17: error: ...".

#include "core/result.h"
#include "motion/clip.h"

#include <string>
#include <string_view>

namespace decouple {

/// An ASF skeleton, ready to read AMC motion against.
struct AsfSkeleton {
  Skeleton skeleton;  ///< joints in depth-first order of the ASF hierarchy, lengths in cm
  /// Per joint: its rotation about its bone axis C (local frame of the ASF bone), and which
  /// rotation each AMC value of its dof line is (0 = x, 1 = y, 2 = z), in AMC order.
  std::vector<Quat> axis;
  std::vector<std::vector<int>> dof_axes;
  /// The root's AMC values: which is a translation (0..2 = x, y, z) or a rotation (3..5).
  std::vector<int> root_order;
  std::vector<std::string> bone_names;  ///< the ASF name of each joint ("root" for joint 0)
  double length_to_cm = 2.54 / 0.45;    ///< file length units to centimetres
  double angle_to_radians = kRadiansPerDegree;
};

/// Parses ASF text; `source` names it in messages.
Result<AsfSkeleton> parse_asf(std::string_view text, const std::string& source);
/// Reads the ASF file at `path`.
Result<AsfSkeleton> read_asf(const std::string& path);

/// Parses AMC text on `skeleton` at `frame_rate` Hz (AMC files carry none; CMU captured at 120).
Result<Clip> parse_amc(std::string_view text, const AsfSkeleton& skeleton, double frame_rate, const std::string& source);
/// Reads the AMC file at `path`.
Result<Clip> read_amc(const std::string& path, const AsfSkeleton& skeleton, double frame_rate);

/// The ASF an AMC file goes with when none is given: beside it, the longest leading part of its
/// name before a '_' with `.asf` (`SS.asf` for CMU's `SS_TT.amc`, `HDM_bd.asf` for HDM05's
/// `HDM_bd_jog..._001_120.amc`), else the only .asf file in the folder; error naming what was
/// looked for otherwise.
Result<std::string> asf_beside(const std::string& amc_path);

/// How read_clip reads files that are not BVH.
struct ClipReadOptions {
  std::string asf;                ///< the ASF of an .amc clip; "" = asf_beside
  double amc_frame_rate = 120.0;  ///< Hz of an .amc clip
};

/// True when `path` names an AMC file (extension .amc, any case).
bool is_amc_path(const std::string& path);

/// Any clip file the tools take: BVH, or AMC with its ASF (by the file name's extension,
/// case-insensitive).
Result<Clip> read_clip(const std::string& path, const ClipReadOptions& options = {});

}  // namespace decouple
