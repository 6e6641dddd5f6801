#include "runtime_info.h"

#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <thread>

#include <dlfcn.h>
#include <fstream>
#include <malloc.h>
#include <sched.h>
#include <sstream>
#include <unistd.h>

namespace decouple::train {
namespace {

// The first mapped shared library whose file name says it is a BLAS.
std::string mapped_blas_path() {
  std::ifstream maps("/proc/self/maps");
  std::string line;
  while (std::getline(maps, line)) {
    const auto slash = line.find('/');
    if (slash == std::string::npos) continue;
    const std::string path = line.substr(slash);
    const std::string file = path.substr(path.rfind('/') + 1);
    if (file.find("blas") != std::string::npos || file.find("mkl_rt") != std::string::npos) return path;
  }
  return "";
}

std::string blas_name_for(const std::string& path) {
  if (path.empty()) return "unknown";
  if (path.find("openblas") != std::string::npos) {
    for (const char* flavour : {"openmp", "pthread", "serial"})
      if (path.find(std::string("openblas-") + flavour) != std::string::npos) return std::string("OpenBLAS (") + flavour + ")";
    return "OpenBLAS";
  }
  if (path.find("mkl") != std::string::npos) return "MKL";
  if (path.find("/blas/") != std::string::npos) return "reference BLAS (netlib)";
  if (path.find("blis") != std::string::npos) return "BLIS";
  if (path.find("atlas") != std::string::npos) return "ATLAS";
  return "unknown";
}

}  // namespace

RuntimeInfo runtime_info() {
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor a = torch::ones({8, 8});
    (void)torch::mm(a, a).sum().item<float>();
  }
  RuntimeInfo info;
  info.torch_version = TORCH_VERSION;
  info.intra_op_threads = at::get_num_threads();
  info.inter_op_threads = at::get_num_interop_threads();
  info.blas_path = mapped_blas_path();
  info.blas_name = blas_name_for(info.blas_path);
  // OpenBLAS exports these; look them up at run time so other BLAS libraries work too.
  using ConfigFn = char* (*)();
  using ThreadsFn = int (*)();
  if (auto config = reinterpret_cast<ConfigFn>(dlsym(RTLD_DEFAULT, "openblas_get_config"))) info.blas_config = config();
  if (auto threads = reinterpret_cast<ThreadsFn>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"))) info.blas_threads = threads();
  return info;
}

std::string to_json(const RuntimeInfo& info) {
  const nlohmann::ordered_json j = {{"torch_version", info.torch_version},
                                    {"intra_op_threads", info.intra_op_threads},
                                    {"inter_op_threads", info.inter_op_threads},
                                    {"blas", info.blas_name},
                                    {"blas_path", info.blas_path},
                                    {"blas_config", info.blas_config},
                                    {"blas_threads", info.blas_threads}};
  return j.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace);
}

int usable_cores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

int set_threads(int threads) {
  threads = std::clamp(threads, 1, usable_cores());
  at::set_num_threads(threads);
  using SetThreadsFn = void (*)(int);
  if (auto set = reinterpret_cast<SetThreadsFn>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) set(threads);
  return threads;
}

namespace {
constexpr int kMmapThreshold = 64 << 20, kTrimThreshold = 256 << 20;
}

void keep_freed_memory() {
  if (!std::getenv("MALLOC_MMAP_THRESHOLD_")) mallopt(M_MMAP_THRESHOLD, kMmapThreshold);
  if (!std::getenv("MALLOC_TRIM_THRESHOLD_")) mallopt(M_TRIM_THRESHOLD, kTrimThreshold);
}

std::string kept_memory_environment() {
  return "MALLOC_MMAP_THRESHOLD_=" + std::to_string(kMmapThreshold) + " MALLOC_TRIM_THRESHOLD_=" + std::to_string(kTrimThreshold);
}

void sleep_idle_threads(char** argv) {
  if (std::getenv("OMP_WAIT_POLICY") != nullptr || std::getenv("GOMP_SPINCOUNT") != nullptr) return;
  if (setenv("GOMP_SPINCOUNT", "10000", 1) != 0) return;
  execv("/proc/self/exe", argv);
  // exec failed (no /proc): carry on with the default spinning rather than stop.
}

double matmul_gflops(int n, int repeats) {
  torch::NoGradGuard no_grad;
  torch::manual_seed(0);
  const torch::Tensor a = torch::randn({n, n}), b = torch::randn({n, n});
  double best = 1e300;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    (void)torch::mm(a, b).sum().item<float>();
    best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  return 2.0 * n * n * static_cast<double>(n) / best * 1e-9;
}

double matmul_self_check() {
  torch::NoGradGuard no_grad;
  torch::manual_seed(1);
  const int m = 67, k = 45, n = 53;  // odd sizes exercise the kernels' edge handling
  const torch::Tensor a = torch::randn({m, k}, torch::kFloat64), b = torch::randn({k, n}, torch::kFloat64);
  const torch::Tensor c = torch::mm(a, b);
  const auto A = a.accessor<double, 2>(), B = b.accessor<double, 2>(), C = c.accessor<double, 2>();
  double worst = 0.0;
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < n; ++j) {
      double s = 0.0;
      for (int p = 0; p < k; ++p) s += A[i][p] * B[p][j];
      worst = std::max(worst, std::abs(s - C[i][j]));
    }
  return worst;
}

}  // namespace decouple::train
