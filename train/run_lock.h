#pragma once
// One process at a time in a run folder: two trainings started under one run name would otherwise
// both write it (one's config.yaml beside the other's model.dcm), and a rank orphaned by a killed
// launcher would overwrite a resumed run's checkpoints.

#include <string>

namespace decouple::train {

class RunLock {
 public:
  /// Takes the lock of run folder `dir` (creating the folder): an exclusive flock(2) on
  /// `dir/.lock`, which holds the owner's pid. Throws TrainError naming `dir` (and the owner's pid
  /// when it is known) when another process holds it. The kernel drops the lock when the process
  /// ends, however it ends, so a killed run never leaves a stale lock.
  static RunLock acquire(const std::string& dir);

  RunLock(RunLock&& other) noexcept;
  RunLock& operator=(RunLock&& other) noexcept;
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;
  /// Releases the lock; a folder this lock created and nothing else wrote to is removed again, so a
  /// run that failed before it began leaves nothing behind.
  ~RunLock();

 private:
  RunLock() = default;
  void release() noexcept;
  std::string dir_;
  int fd_ = -1;
  bool created_ = false;
};

}  // namespace decouple::train
