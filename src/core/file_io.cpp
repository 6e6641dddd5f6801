#include "core/file_io.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>

#include <unistd.h>

namespace decouple {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

Error system_error(const std::string& what, const std::string& path) {
  return Error{path + ": error: cannot " + what + " (" + std::strerror(errno) + ")"};
}

}  // namespace

Result<std::string> read_file(const std::string& path) {
  FilePtr f(std::fopen(path.c_str(), "rb"));
  if (!f) return system_error("open", path);
  std::string data;
  if (std::fseek(f.get(), 0, SEEK_END) == 0) {
    const long size = std::ftell(f.get());
    if (size > 0) data.reserve(static_cast<std::size_t>(size));
    std::rewind(f.get());
  }
  // Read in chunks rather than trusting the size: pipes and /proc files report 0.
  char buffer[1 << 16];
  std::size_t n;
  while ((n = std::fread(buffer, 1, sizeof buffer, f.get())) > 0) data.append(buffer, n);
  if (std::ferror(f.get())) return system_error("read", path);
  return data;
}

Status write_file_atomically(const std::string& path, std::string_view content) {
  const std::string temp = path + ".tmp." + std::to_string(::getpid());
  FilePtr f(std::fopen(temp.c_str(), "wb"));
  if (!f) return system_error("create", temp);
  const bool written = std::fwrite(content.data(), 1, content.size(), f.get()) == content.size() &&
                       std::fflush(f.get()) == 0 && ::fsync(::fileno(f.get())) == 0;
  const int write_errno = errno;
  const bool closed = std::fclose(f.release()) == 0;
  if (!written || !closed) {
    errno = written ? errno : write_errno;
    Error e = system_error("write", temp);
    std::remove(temp.c_str());
    return e;
  }
  if (std::rename(temp.c_str(), path.c_str()) != 0) {
    Error e = system_error("rename the temporary file onto", path);
    std::remove(temp.c_str());
    return e;
  }
  return Status::success();
}

}  // namespace decouple
