#pragma once
// Whole-file reads with a size cap, and safe writes. Every output the project writes goes through
// write_file_atomically, so an interrupted or failed write never leaves a half-written file in
// place of what the user had, and every write error (a full disk, a broken pipe) is reported.

#include "core/result.h"

#include <cstddef>
#include <iosfwd>
#include <string>
#include <string_view>
#include <vector>

namespace decouple {

/// The largest input read_file accepts unless told otherwise: 1 GiB. A 20-minute 120 Hz BVH take
/// is about 25 MB, so this is far above any real clip, and it keeps /dev/zero or a huge sparse
/// file from exhausting memory before the parser could complain.
inline constexpr std::size_t kMaxInputBytes = std::size_t{1} << 30;

/// The bytes of the file at `path`, at most `max_bytes` of them. Regular files larger than that are
/// refused before anything is read (their size is in the message); pipes and devices are read in
/// chunks and refused as soon as they pass the cap. A folder is refused as a folder. Errors name
/// the path and the system's reason.
Result<std::string> read_file(const std::string& path, std::size_t max_bytes = kMaxInputBytes);

/// The extension of `path` in lower case, with its dot (".glb" for "Hero.GLB"; "" for none): how
/// every reader and writer tells a file's format.
std::string lowercase_extension(const std::string& path);

/// Writes `content` to `path` without ever leaving a half-written file there:
/// - a regular file (or a new one) is written to a temporary file beside it (same folder, so the
///   rename cannot cross file systems), flushed to disk, and renamed over it, keeping the old
///   file's permissions; on any failure the temporary file is removed and `path` is untouched;
/// - a symbolic link is followed, so the file it points to is replaced as above and the link stays;
/// - `-`, `/dev/stdout`, `/dev/stderr`, `/dev/fd/N` and `/proc/self/fd/N` are written to that
///   descriptor of this process as it is (a pipe, a terminal, a file opened for `>>` appends);
/// - a device node, pipe or socket (`/dev/null`, a FIFO) is written in place, as it is: renaming
///   over it would replace the system's node with a plain file;
/// - a folder is refused.
/// Write errors (ENOSPC, EPIPE, ...) are reported with the path and the system's reason.
Status write_file_atomically(const std::string& path, std::string_view content);

/// Whether write_file_atomically(`path`) writes this process's standard output (`-`,
/// `/dev/stdout`, `/dev/fd/1`, `/proc/self/fd/1`): a command's own report then goes to stderr.
bool is_standard_output(const std::string& path);

/// Temporary files and folders this project leaves beside its outputs are named
/// `NAME.tmp.PID`. Removes those in `folder` whose PID is not a running process (left by a
/// process that was killed), so interrupted writes do not pile up. Best effort: errors ignored.
/// Each folder is cleaned once per process (the first write into it).
void remove_stale_temporaries(const std::string& folder);

/// `path` + ".tmp." + this process's id: the name of a temporary beside `path`, recognised by
/// remove_stale_temporaries.
std::string temporary_path_for(const std::string& path);

/// Flushes standard output and reports whether everything written to it arrived: a full disk
/// (`> /dev/full`) or a closed pipe is an error ("stdout: error: cannot write (...)"), so a command
/// whose output was lost does not exit 0. Call once, after the last write.
Status finish_standard_output();

/// Reads one line of `in` into `line` (without its newline), refusing lines longer than
/// `max_length` bytes so that endless input without newlines cannot exhaust memory.
/// Returns false at the end of input or on a read error (tell them apart with ferror/`in.bad()`);
/// sets `too_long` (and returns false) for an over-long line.
bool read_bounded_line(std::istream& in, std::string& line, std::size_t max_length, bool& too_long);

/// A new file written in pieces, for outputs too long to hold whole (a take's layers, frame by
/// frame), inside a StagedFolder, which puts them in place. Callers append to buffer() and call
/// flush_if_full(); close() writes the rest, flushes it to disk and reports the first write error
/// (ENOSPC, ...) with `shown`, the name the user asked for.
class FileWriter {
 public:
  static Result<FileWriter> create(const std::string& path, const std::string& shown);
  FileWriter(FileWriter&& other) noexcept;
  FileWriter& operator=(FileWriter&&) = delete;
  FileWriter(const FileWriter&) = delete;
  ~FileWriter();

  std::string& buffer() { return buffer_; }
  /// Writes the buffer out once it holds a block (1 MiB).
  void flush_if_full() {
    if (buffer_.size() >= kBlock) flush();
  }
  Status close();

 private:
  static constexpr std::size_t kBlock = std::size_t{1} << 20;
  FileWriter(int fd, std::string shown) : fd_(fd), shown_(std::move(shown)) {}
  void flush();
  int fd_ = -1, error_ = 0;
  std::size_t written_ = 0;  // bytes written so far
  std::string shown_, buffer_;
};

/// A folder of outputs replaced as a unit: its files are written into a temporary folder beside
/// the target, and commit() puts that folder in place in one step (an atomic exchange where the
/// file system allows it), so a failure or a kill while writing leaves the old folder whole, never
/// a mix of new and old files. The temporary folder is removed if commit() is never reached; one
/// left by a killed process is removed by the next run (remove_stale_temporaries).
class StagedFolder {
 public:
  /// Prepares to replace `target`. Refused when `target` exists and is not a folder, or holds
  /// anything but the names in `own_names` (the files this command writes there), so replacing it
  /// cannot delete a file of the user's.
  static Result<StagedFolder> begin(const std::string& target, const std::vector<std::string>& own_names);

  StagedFolder(StagedFolder&& other) noexcept;
  StagedFolder& operator=(StagedFolder&&) = delete;
  StagedFolder(const StagedFolder&) = delete;
  ~StagedFolder();

  /// Where to write the file `name` of the set (inside the temporary folder).
  std::string path(const std::string& name) const;
  /// Puts the written set in place of the target; the old folder's files are then removed.
  Status commit();

 private:
  StagedFolder(std::string target, std::string stage) : target_(std::move(target)), stage_(std::move(stage)) {}
  std::string target_, stage_;
};

}  // namespace decouple
