#include "core/file_io.h"

#include <cctype>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <set>
#include <string>
#include <utility>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace decouple {
namespace {

namespace fs = std::filesystem;

constexpr std::string_view kTempMarker = ".decouple-tmp.";

Error system_error(const std::string& what, const std::string& path, int error_number) {
  return error_at(path, "cannot " + what + " (" + std::strerror(error_number) + ")");
}

std::string byte_count(std::size_t n) {
  if (n >= (std::size_t{1} << 20)) return std::to_string(n >> 20) + " MiB";
  return std::to_string(n) + " bytes";
}

// Closes a POSIX descriptor on every path out of a function.
class Descriptor {
 public:
  explicit Descriptor(int fd) : fd_(fd) {}
  Descriptor(const Descriptor&) = delete;
  Descriptor& operator=(const Descriptor&) = delete;
  ~Descriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }
  // Closes now and reports close's own failure (NFS and full disks report errors there).
  int close() {
    const int r = ::close(fd_);
    fd_ = -1;
    return r;
  }

 private:
  int fd_;
};

// Writes all of `content` to `fd`, resuming after signals and short writes; 0 or an errno.
int write_all(int fd, std::string_view content) {
  std::size_t done = 0;
  while (done < content.size()) {
    const ssize_t n = ::write(fd, content.data() + done, content.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return errno;
    }
    if (n == 0) return EIO;
    done += static_cast<std::size_t>(n);
  }
  return 0;
}

// Where a write to `path` really goes: symbolic links followed (even a dangling one, whose target
// is then created), at most 40 deep as the kernel allows.
std::string resolve_links(const std::string& path) {
  fs::path p = path;
  for (int depth = 0; depth < 40; ++depth) {
    std::error_code ec;
    if (!fs::is_symlink(fs::symlink_status(p, ec))) return p.string();
    const fs::path target = fs::read_symlink(p, ec);
    if (ec) return p.string();
    p = target.is_absolute() ? target : p.parent_path() / target;
  }
  return p.string();
}

// The device, pipe or socket at `path`, written in place; messages name `shown` (the path the
// user gave, which may be a link to it).
Status write_in_place(const std::string& path, const std::string& shown, std::string_view content) {
  Descriptor fd(::open(path.c_str(), O_WRONLY | O_CLOEXEC));
  if (fd.get() < 0) return system_error("open for writing", shown, errno);
  if (const int e = write_all(fd.get(), content)) return system_error("write", shown, e);
  if (fd.close() != 0) return system_error("write", shown, errno);
  return Status::success();
}

// The descriptor an output path names: "-" and /dev/stdout (1), /dev/stderr (2), /dev/fd/N and
// /proc/self/fd/N. Those are written as descriptors: following their links ends at a pipe that has
// no path ("pipe:[1234]"), or at the file of a `>>` that a rename would replace instead of append to.
int descriptor_of(const std::string& path) {
  if (path == "-" || path == "/dev/stdout") return 1;
  if (path == "/dev/stderr") return 2;
  for (const std::string prefix : {"/dev/fd/", "/proc/self/fd/"}) {
    if (path.rfind(prefix, 0) != 0) continue;
    const std::string digits = path.substr(prefix.size());
    if (!digits.empty() && digits.size() <= 6 && digits.find_first_not_of("0123456789") == std::string::npos) return std::stoi(digits);
  }
  return -1;
}

// Flushes a folder's entries (the names of files just written into it) to disk.
int fsync_folder(const std::string& folder) {
  Descriptor fd(::open(folder.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC));
  if (fd.get() < 0) return -1;
  return ::fsync(fd.get());
}

}  // namespace

std::string temporary_path_for(const std::string& path) { return path + std::string(kTempMarker) + std::to_string(::getpid()); }

void remove_stale_temporaries(const std::string& folder) {
  // Once per folder and process: a command writing hundreds of files into one folder (a corpus,
  // a cache) would otherwise list that folder again for every file.
  static std::mutex mutex;
  static std::set<std::string> cleaned;
  {
    const std::lock_guard<std::mutex> lock(mutex);
    if (!cleaned.insert(folder).second) return;
  }
  std::error_code ec;
  for (fs::directory_iterator it(folder.empty() ? "." : folder, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const auto at = name.rfind(kTempMarker);
    if (at == std::string::npos) continue;
    const std::string digits = name.substr(at + kTempMarker.size());
    if (digits.empty() || digits.size() > 9 || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(digits));
    // ESRCH: no such process. EPERM means it exists under another user: leave it.
    if (pid == ::getpid() || ::kill(pid, 0) == 0 || errno != ESRCH) continue;
    std::error_code ignored;
    fs::remove_all(it->path(), ignored);
  }
}

Result<std::string> read_file(const std::string& path, std::size_t max_bytes) {
  Descriptor fd(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (fd.get() < 0) return system_error("open", path, errno);
  struct stat st {};
  if (::fstat(fd.get(), &st) != 0) return system_error("read", path, errno);
  if (S_ISDIR(st.st_mode)) return error_at(path, "is a folder, not a file");
  std::string data;
  if (S_ISREG(st.st_mode)) {
    const auto size = static_cast<std::size_t>(st.st_size);
    if (size > max_bytes)
      return error_at(path, "file is " + byte_count(size) + ", larger than the " + byte_count(max_bytes) + " this input may be");
    data.reserve(size);
  }
  // Read in chunks rather than trusting the size: pipes and /proc files report 0.
  char buffer[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd.get(), buffer, sizeof buffer);
    if (n < 0) {
      if (errno == EINTR) continue;
      return system_error("read", path, errno);
    }
    if (n == 0) break;
    if (data.size() + static_cast<std::size_t>(n) > max_bytes)
      return error_at(path, "more than " + byte_count(max_bytes) + " to read, larger than this input may be");
    data.append(buffer, static_cast<std::size_t>(n));
  }
  return data;
}

bool is_standard_output(const std::string& path) { return descriptor_of(path) == 1; }

Status write_file_atomically(const std::string& requested, std::string_view content) {
  if (const int fd = descriptor_of(requested); fd >= 0) {
    // What the command printed before comes first.
    std::cout.flush();
    std::fflush(stdout);
    if (const int e = write_all(fd, content)) return system_error("write", requested == "-" ? "stdout" : requested, e);
    return Status::success();
  }
  const std::string path = resolve_links(requested);
  std::error_code link_error;
  // Still a link after 40 hops: a loop, which a rename would replace with a plain file.
  if (fs::is_symlink(fs::symlink_status(path, link_error)))
    return error_at(requested, "is a loop of symbolic links (or more than 40 deep); nothing written");
  struct stat st {};
  const bool exists = ::stat(path.c_str(), &st) == 0;
  if (exists && S_ISDIR(st.st_mode)) return error_at(requested, "is a folder; give a file name to write");
  if (exists && !S_ISREG(st.st_mode)) return write_in_place(path, requested, content);

  const fs::path parent = fs::path(path).parent_path();
  remove_stale_temporaries(parent.string());
  const std::string temp = temporary_path_for(path);
  // A new file gets the usual mode (0666 less the umask); a replaced file keeps its own.
  const mode_t mode = exists ? (st.st_mode & 07777) : 0666;
  Descriptor fd(::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, mode));
  if (fd.get() < 0) return system_error("create", requested, errno);
  int error = write_all(fd.get(), content);
  if (!error && exists && ::fchmod(fd.get(), mode) != 0) error = errno;
  if (!error && ::fsync(fd.get()) != 0) error = errno;
  if (fd.close() != 0 && !error) error = errno;
  if (error) {
    ::unlink(temp.c_str());
    return system_error("write", requested, error);
  }
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(temp.c_str());
    return system_error("rename the temporary file onto", requested, e);
  }
  return Status::success();
}

Status finish_standard_output() {
  std::cout.flush();
  const bool flushed = std::fflush(stdout) == 0;
  if (flushed && !std::ferror(stdout) && std::cout.good()) return Status::success();
  return error_at("stdout", std::string("cannot write (") + (errno ? std::strerror(errno) : "write failed") + ")");
}

bool read_bounded_line(std::istream& in, std::string& line, std::size_t max_length, bool& too_long) {
  too_long = false;
  line.clear();
  std::istream::sentry ok(in, true);
  if (!ok) return false;
  std::streambuf* buffer = in.rdbuf();
  for (;;) {
    const int c = buffer->sbumpc();
    if (c == std::char_traits<char>::eof()) {
      in.setstate(std::ios::eofbit);
      return !line.empty();
    }
    if (c == '\n') return true;
    if (line.size() >= max_length) {
      too_long = true;
      return false;
    }
    line.push_back(static_cast<char>(c));
  }
}

Result<StagedFolder> StagedFolder::begin(const std::string& requested, const std::vector<std::string>& own_names) {
  // "DIR/" (as shell completion writes it), "." and "a/../b" name their folder: made absolute and
  // normal, so the temporary folder goes beside the target, not into it.
  std::error_code absolute_error;
  fs::path normal = fs::absolute(resolve_links(requested), absolute_error).lexically_normal();
  if (!normal.has_filename() && normal.has_parent_path() && normal != normal.root_path()) normal = normal.parent_path();
  if (normal == normal.root_path()) return error_at(requested, "is the root folder; give a folder for the output");
  const std::string target = normal.string();
  std::error_code ec;
  const fs::file_status status = fs::status(target, ec);
  if (fs::exists(status)) {
    if (!fs::is_directory(status)) return error_at(requested, "exists and is not a folder");
    for (fs::directory_iterator it(target, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string name = it->path().filename().string();
      bool own = false;
      for (const std::string& n : own_names) own = own || n == name;
      if (!own)
        return error_at(requested, "the folder holds " + decouple::quoted(name) +
                                       ", which this command did not write; give a new or empty folder (it is replaced as a whole)");
    }
    if (ec) return error_at(requested, "cannot list the folder (" + ec.message() + ")");
  }
  const fs::path parent = fs::path(target).parent_path();
  if (!parent.empty()) {
    fs::create_directories(parent, ec);
    if (ec) return error_at(parent.string(), "cannot create folder (" + ec.message() + ")");
  }
  remove_stale_temporaries(parent.string());
  const std::string stage = temporary_path_for(target);
  fs::remove_all(stage, ec);
  if (!fs::create_directory(stage, ec)) return error_at(stage, "cannot create folder (" + ec.message() + ")");
  return StagedFolder(target, stage);
}

StagedFolder::StagedFolder(StagedFolder&& other) noexcept : target_(std::move(other.target_)), stage_(std::move(other.stage_)) {
  other.stage_.clear();
}

StagedFolder::~StagedFolder() {
  if (stage_.empty()) return;
  std::error_code ignored;
  fs::remove_all(stage_, ignored);
}

std::string StagedFolder::path(const std::string& name) const { return stage_ + "/" + name; }

Status StagedFolder::commit() {
  if (fsync_folder(stage_) != 0) return system_error("write", stage_, errno);
  std::error_code ec;
  // The folder this process (and so the user's shell) stands in, or one above it, is kept: its
  // files are replaced one by one (begin() saw that it holds only this command's files), since
  // swapping the folder would leave the shell in the removed old one.
  const fs::path here = fs::current_path(ec);
  if (!ec && fs::exists(target_, ec) && (here == fs::path(target_) || here.string().rfind(target_ + "/", 0) == 0)) {
    for (fs::directory_iterator it(stage_, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string to = target_ + "/" + it->path().filename().string();
      if (std::rename(it->path().c_str(), to.c_str()) != 0) return system_error("rename the new file onto", to, errno);
    }
    if (ec) return error_at(stage_, "cannot list the folder (" + ec.message() + ")");
    if (fsync_folder(target_) != 0) return system_error("write", target_, errno);
    fs::remove_all(stage_, ec);
    stage_.clear();
    return Status::success();
  }
  if (!fs::exists(target_, ec)) {
    if (std::rename(stage_.c_str(), target_.c_str()) != 0) return system_error("rename the temporary folder onto", target_, errno);
    stage_.clear();
    return Status::success();
  }
  // Swap the two folders in one step; the old files are then at stage_ and removed with it.
  if (::renameat2(AT_FDCWD, stage_.c_str(), AT_FDCWD, target_.c_str(), RENAME_EXCHANGE) != 0) {
    if (errno != EINVAL && errno != ENOSYS) return system_error("rename the temporary folder onto", target_, errno);
    // A file system without the exchange: move the old folder aside, then the new one in.
    const std::string old = temporary_path_for(target_ + ".old");
    if (std::rename(target_.c_str(), old.c_str()) != 0) return system_error("move the old folder aside", target_, errno);
    if (std::rename(stage_.c_str(), target_.c_str()) != 0) {
      const int e = errno;
      std::rename(old.c_str(), target_.c_str());
      return system_error("rename the temporary folder onto", target_, e);
    }
    stage_ = old;
  }
  fs::remove_all(stage_, ec);
  stage_.clear();
  return Status::success();
}

}  // namespace decouple

namespace decouple {

Result<FileWriter> FileWriter::create(const std::string& path, const std::string& shown) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
  if (fd < 0) return system_error("create", shown, errno);
  FileWriter w(fd, shown);
  w.buffer_.reserve(2 * kBlock);
  return w;
}

FileWriter::FileWriter(FileWriter&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)),
      error_(other.error_),
      written_(other.written_),
      shown_(std::move(other.shown_)),
      buffer_(std::move(other.buffer_)) {}

FileWriter::~FileWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void FileWriter::flush() {
  if (!error_ && !buffer_.empty()) {
    error_ = write_all(fd_, buffer_);
    // Start the disk write of this block now, so that close()'s fsync waits for the last blocks
    // only, not for the whole file (a hint: its own failure is harmless and ignored).
    if (!error_) ::sync_file_range(fd_, static_cast<off_t>(written_), static_cast<off_t>(buffer_.size()), SYNC_FILE_RANGE_WRITE);
    written_ += buffer_.size();
  }
  buffer_.clear();
}

Status FileWriter::close() {
  flush();
  if (!error_ && ::fsync(fd_) != 0) error_ = errno;
  if (::close(fd_) != 0 && !error_) error_ = errno;
  fd_ = -1;
  if (error_) return system_error("write", shown_, error_);
  return Status::success();
}

std::string lowercase_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

}  // namespace decouple
