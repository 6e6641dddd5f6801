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

#include <cstdio>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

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
  std::size_t motion_offset = 0;  ///< bytes from the start of the text to the first motion line
  int motion_line = 0;            ///< that line's number (1-based)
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

/// format_bvh written to `path` through a temporary file renamed into place. A name whose
/// extension is another format's (.glb, .fbx, .amc, .json, ...) is refused: BVH text under it
/// would be a broken file of that format.
Status write_bvh(const Clip& clip, const std::string& path);

/// Streaming input: MOTION lines of `skeleton`, one at a time, with the same number rules and
/// messages as read_bvh. Keeps its buffers, so parsing a frame does not allocate.
class FrameDecoder;  // a line's values -> rotations and translations (bvh.cpp)

class BvhLineReader {
 public:
  explicit BvhLineReader(const Skeleton& skeleton);
  ~BvhLineReader();
  BvhLineReader(BvhLineReader&&) noexcept;
  BvhLineReader& operator=(BvhLineReader&&) noexcept;
  /// One line into local rotations [joints] and translations [joints with position channels, in
  /// Clip slot order]. The error names `source` and `line_number`.
  Status parse(std::string_view line, Quat* rotations, Eigen::Vector3d* translations, const std::string& source, int line_number);
  /// From now on reads only what `joints` need: the values up to the last of their channels on a
  /// line. The rest of a line is neither parsed nor checked, and the joints after are left as they
  /// were in `rotations` and `translations`. For a first pass that wants a few joints of every
  /// frame (the floor); a later full pass checks every value. Empty: every joint again.
  void only_joints(const std::vector<int>& joints);

 private:
  std::unique_ptr<FrameDecoder> decoder_;
  std::vector<double> values_;
  int values_read_ = 0, joints_read_ = 0;  // the prefix of a line read: its values, the joints they cover
};

/// A BVH file read one frame at a time, for takes too long to hold whole: memory is one read
/// buffer and one line, whatever the take's length. The header is parsed when opened; frames follow
/// with read_bvh's checks and messages (numbers, channel counts, the declared frame count when the
/// lines run out or exceed it), so a pass to the end accepts exactly the files read_bvh accepts.
/// (A file with several faults may be refused for another one: read_bvh counts the lines first.)
class BvhFileReader {
 public:
  /// Opens `path` and parses its header (at most 64 MiB). Errors name `path` and the line.
  static Result<BvhFileReader> open(const std::string& path);

  const BvhHeader& header() const { return header_; }
  const std::string& path() const { return path_; }
  /// The next frame into `rotations` [joints] and `translations` [joints with position channels,
  /// Clip slot order]; `got` false (with success) after the last one, once the count is checked.
  Status next(Quat* rotations, Eigen::Vector3d* translations, bool& got);
  /// Back to the first frame, for another pass.
  Status rewind();
  /// BvhLineReader::only_joints for the frames that follow.
  void only_joints(const std::vector<int>& joints) { line_reader_.only_joints(joints); }

 private:
  BvhFileReader(std::string path, BvhHeader header);
  // The next line of the file in `line`; false at its end. Refuses lines over 16 MiB.
  Status next_line(std::string_view& line, bool& got);

  std::string path_;
  BvhHeader header_;
  BvhLineReader line_reader_;
  std::shared_ptr<std::FILE> file_;
  std::vector<char> buffer_;
  std::size_t begin_ = 0, end_ = 0;  // unread bytes of buffer_
  bool eof_ = false;
  int line_ = 0, frames_read_ = 0;
};

class BvhLineWriter;  // how a motion line is written, and its scratch space (bvh.cpp)

/// Streaming output: a BVH header, then one MOTION line per frame, with the same channel orders and
/// Euler continuity as format_bvh (it keeps the previous frame's angles).
class BvhFrameWriter {
 public:
  explicit BvhFrameWriter(const Skeleton& skeleton);
  ~BvhFrameWriter();
  BvhFrameWriter(BvhFrameWriter&&) noexcept;
  BvhFrameWriter& operator=(BvhFrameWriter&&) noexcept;
  /// "HIERARCHY ... Frame Time: t\n".
  std::string header(int frames, double frame_time) const;
  /// One frame's values and a newline.
  std::string line(const Quat* rotations, const Eigen::Vector3d* translations);
  /// The same appended to `out` (no allocation once `out` has grown to a line).
  void append_line(std::string& out, const Quat* rotations, const Eigen::Vector3d* translations);

 private:
  Skeleton skeleton_;
  std::unique_ptr<BvhLineWriter> writer_;
};

}  // namespace decouple
