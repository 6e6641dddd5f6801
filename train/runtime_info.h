#pragma once
// What the training process runs on: LibTorch version, thread counts, and which BLAS does the
// matrix products. Recorded in every run's metadata, since Debian's LibTorch speed depends on the
// system-selected libblas.so.3 (the reference BLAS is about 8x slower than OpenBLAS).
//
// This header does not include LibTorch, so any file may include it cheaply.

#include <string>

namespace decouple::train {

struct RuntimeInfo {
  std::string torch_version;  ///< e.g. "1.13.1"
  int intra_op_threads = 0;   ///< at::get_num_threads()
  int inter_op_threads = 0;   ///< at::get_num_interop_threads()
  std::string blas_name;      ///< "OpenBLAS (openmp)", "reference BLAS", ... or "unknown"
  std::string blas_path;      ///< the shared library actually mapped into the process
  std::string blas_config;    ///< openblas_get_config() when OpenBLAS, else ""
  int blas_threads = 0;       ///< openblas_get_num_threads() when OpenBLAS, else 0
};

/// Queries the running process. Runs one small matrix product first so that a lazily loaded BLAS
/// is mapped before /proc/self/maps is read.
RuntimeInfo runtime_info();

/// The RuntimeInfo as a one-object JSON text (for run metadata).
std::string to_json(const RuntimeInfo& info);

/// The number of cores this process may run on (its CPU affinity mask, which containers and
/// `taskset` narrow), at least 1. More threads than this only spin against each other.
int usable_cores();

/// Sets LibTorch's intra-op thread count (and OpenBLAS's, when present) to `threads` (>= 1),
/// capped at usable_cores(). Returns the count set.
int set_threads(int threads);

/// Bounds how long OpenMP's idle threads spin before they sleep: sets GOMP_SPINCOUNT=10000 (about
/// a tenth of a millisecond of spinning instead of libgomp's default of some milliseconds) when
/// the user has set neither it nor OMP_WAIT_POLICY, and re-executes the program (`argv` as main
/// received it) so the OpenMP runtime, which reads them once when it is loaded, sees it. Measured
/// on the quickstart at 2 threads: alone as fast as the default (12 s against 14 s, noise), two at
/// once 88 s each instead of 217 s (default spinning) or 383 s; PASSIVE (never spin) made a run
/// alone 2.7x slower (39 s), so it is not the default. A run of one thread has no idle threads at
/// all, which is why the quickstart uses one. Call first thing in main; returns only if no
/// re-execution was needed or it failed (then the program runs on unchanged).
void sleep_idle_threads(char** argv);

/// The allocator policy of training processes: allocations below 64 MiB come from malloc's heap,
/// and up to 256 MiB freed at its top stays there (M_MMAP_THRESHOLD, M_TRIM_THRESHOLD). glibc
/// otherwise maps every block above its threshold (128 KiB until big blocks have been freed, which
/// raises it) fresh from the kernel and unmaps it when freed, and faulting those pages in again
/// costs as much as the arithmetic: a full-batch gradient over 20,000 poses took 322 ms that way
/// and 118 ms from the heap. Fixed values also make the speed independent of what the process
/// freed before. MALLOC_MMAP_THRESHOLD_ and MALLOC_TRIM_THRESHOLD_ in the environment still win.
void keep_freed_memory();
/// The same policy as environment variables, for a child process ("NAME=value NAME=value").
std::string kept_memory_environment();

/// Single-precision matrix product throughput in GFLOP/s for n x n by n x n, best of `repeats`.
/// For `decouple-train env`, to show at a glance whether an optimised BLAS is in use.
double matmul_gflops(int n, int repeats);

/// Largest absolute difference between LibTorch's double-precision matrix product (through the
/// BLAS) and plain loops, for odd-sized random matrices (67x45 by 45x53). Near 1e-14 when the BLAS
/// is sound; some OpenBLAS builds compute wrong results on some processors.
double matmul_self_check();

}  // namespace decouple::train
