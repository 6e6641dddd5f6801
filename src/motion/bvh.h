#pragma once
// BVH reading and writing.
//
// Reading accepts what real exporters write: any rotation order per joint, position channels on any
// joint (on a non-root joint they give its local translation in place of the OFFSET), End Sites,
// CRLF or LF line ends, tabs, scientific notation, lines of any length. Angles in files are degrees;
// the clip holds unit quaternions (core/quaternion.h). Every error is one line naming the source
// and line, compiler style: "walk.bvh:12: error: expected CHANNELS, found 'OFSET'".
//
// Writing uses each joint's own channel order, writes angles continuous over time (no 360-degree
// jumps), and replaces the target file atomically.

#include "core/result.h"
#include "motion/clip.h"

#include <string>
#include <string_view>

namespace decouple {

/// Reads the BVH file at `path`. Errors name `path` and the line.
Result<Clip> read_bvh(const std::string& path);

/// Parses BVH text. `source_name` is what error messages call the text (usually its path).
Result<Clip> parse_bvh(std::string_view text, std::string_view source_name);

/// What a BVH header declares: the skeleton, the frame count and the frame time (seconds).
struct BvhHeader {
  Skeleton skeleton;
  int frames = 0;
  double frame_time = 0.0;
};

/// Parses only HIERARCHY through "Frame Time:" (for live streams, whose frames arrive later), with
/// the same checks and messages as parse_bvh.
Result<BvhHeader> parse_bvh_header(std::string_view text, std::string_view source_name);

/// Parses one whole BVH number token ("-12.5", "+3", "1.5e-3", also "nan"/"inf", which callers
/// reject as non-finite). The result is bit-identical to std::from_chars; plain decimals of up to
/// 15 significant digits take a faster exact path. False when the token is not a number.
bool parse_bvh_number(std::string_view token, double& out);

/// The clip as BVH text: HIERARCHY in depth-first order (the order it was read in), MOTION with
/// one line per frame, angles in degrees with 6 decimals (well within 1e-4 degrees), positions with
/// 6 decimals, frame time in its shortest exact form.
std::string format_bvh(const Clip& clip);

/// format_bvh written to `path` through a temporary file renamed into place.
Status write_bvh(const Clip& clip, const std::string& path);

/// Streaming input: MOTION lines of `skeleton`, one at a time, with the same number rules and
/// messages as read_bvh. Keeps its buffers, so parsing a frame does not allocate.
class BvhLineReader {
 public:
  explicit BvhLineReader(const Skeleton& skeleton);
  /// One line into local rotations [joints] and translations [joints with position channels, in
  /// Clip slot order]. The error names `source` and `line_number`.
  Status parse(std::string_view line, Quat* rotations, Eigen::Vector3d* translations, const std::string& source, int line_number);

 private:
  Skeleton skeleton_;
  std::vector<int> slots_;
  std::vector<double> values_;
};

/// Streaming output: a BVH header, then one MOTION line per frame, with the same channel orders and
/// Euler continuity as format_bvh (it keeps the previous frame's angles).
class BvhFrameWriter {
 public:
  explicit BvhFrameWriter(const Skeleton& skeleton);
  /// "HIERARCHY ... Frame Time: t\n".
  std::string header(int frames, double frame_time) const;
  /// One frame's values and a newline.
  std::string line(const Quat* rotations, const Eigen::Vector3d* translations);

 private:
  Skeleton skeleton_;
  std::vector<int> slots_, order_;
  std::vector<Eigen::Vector3d> previous_;
  bool first_ = true;
};

}  // namespace decouple
