#include "run_lock.h"

#include "train_error.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <string>
#include <system_error>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

namespace decouple::train {

namespace fs = std::filesystem;

RunLock RunLock::acquire(const std::string& dir) {
  RunLock lock;
  lock.dir_ = dir;
  std::error_code ec;
  lock.created_ = fs::create_directories(dir, ec);
  if (ec) throw TrainError(error_at(dir, "cannot create the run folder (" + ec.message() + ")").message);
  const std::string path = dir + "/.lock";
  lock.fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (lock.fd_ < 0) throw TrainError(error_at(path, std::string("cannot open the run's lock (") + std::strerror(errno) + ")").message);
  if (::flock(lock.fd_, LOCK_EX | LOCK_NB) != 0) {
    const int why = errno;
    char owner[32] = {};
    const ssize_t n = ::pread(lock.fd_, owner, sizeof owner - 1, 0);
    std::string pid = n > 0 ? std::string(owner, static_cast<std::size_t>(n)) : "";
    while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
    if (why == EWOULDBLOCK)
      throw TrainError(error_at(dir, "another training is running in this run folder" + (pid.empty() ? "" : " (pid " + pid + ")") +
                                         "; wait for it to end or choose another name with --set run.name=NAME")
                           .message);
    throw TrainError(error_at(path, std::string("cannot lock the run folder (") + std::strerror(why) + ")").message);
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  // The pid only helps the message of a refused second run: a failed write changes nothing else.
  if (::ftruncate(lock.fd_, 0) == 0) [[maybe_unused]]
    const ssize_t written = ::pwrite(lock.fd_, pid.data(), pid.size(), 0);
  return lock;
}

RunLock::RunLock(RunLock&& other) noexcept : dir_(std::move(other.dir_)), fd_(other.fd_), created_(other.created_) { other.fd_ = -1; }

RunLock& RunLock::operator=(RunLock&& other) noexcept {
  if (this != &other) {
    release();
    dir_ = std::move(other.dir_);
    fd_ = other.fd_;
    created_ = other.created_;
    other.fd_ = -1;
  }
  return *this;
}

RunLock::~RunLock() { release(); }

void RunLock::release() noexcept {
  if (fd_ < 0) return;
  std::error_code ec;
  // Removed while still held, so no other process can take a lock on a file about to vanish.
  if (created_ && !fs::exists(dir_ + "/config.yaml", ec)) {
    fs::remove(dir_ + "/.lock", ec);
    fs::remove(dir_, ec);  // only when empty
  }
  ::close(fd_);
  fd_ = -1;
}

}  // namespace decouple::train
