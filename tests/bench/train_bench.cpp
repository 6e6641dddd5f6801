// Training speed against PyTorch's Python, in one run: the same loops, shapes and thread count on
// the same libtorch_cpu and BLAS (Debian's python3-torch links the system LibTorch).
//  - BM_Epoch / BM_PythonEpoch: one mini-batch epoch of the denoising autoencoder (Adam, batch 128,
//    10% masked corruption, mean squared error): 20,000 poses of 120 values, 300 hidden units
//    (train/epoch_runner.cpp's MiniBatchRunner; tests/bench/train_epoch.py's loop);
//  - BM_FullGradient / BM_PythonFullGradient: the loss and gradient over every row in chunks of
//    4096, the core of an SCG or L-BFGS iteration (train/epoch_runner.cpp's evaluate).
// Both run on one thread (at batch 128 a second adds nothing) and with one allocator policy
// (train/runtime_info.h keep_freed_memory: without it this process's full-batch gradient spent
// two thirds of its time faulting in freshly mapped pages, 0.62x of Python). The Python side needs
// python3-torch (`apt-get install python3-torch`); without it those rows are skipped.
//
//   taskset -c 1 build/bin/train_bench

#include "epoch_runner.h"
#include "modules.h"
#include "runtime_info.h"
#include "timing_reporter.h"

#include <benchmark/benchmark.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <memory>
#include <string>

namespace {

using namespace decouple;
using namespace decouple::train;

constexpr int kRows = 20000, kInputs = 120, kHidden = 300, kBatch = 128, kChunk = 4096;

struct Fixture {
  DenoisingAutoencoder ae{nullptr};
  Problem problem;
  std::unique_ptr<EpochRunner> runner;
  Corruption corruption;
};

Fixture& fixture() {
  static Fixture f = [] {
    Fixture g;
    torch::manual_seed(1);
    g.ae = DenoisingAutoencoder(AutoencoderOptions{kInputs, kHidden});
    g.corruption.kind = CorruptionKind::kMask;
    g.corruption.level = 0.1;
    DenoisingAutoencoder ae = g.ae;
    const Corruption c = g.corruption;
    g.problem.module = ae.ptr();
    g.problem.forward = [ae, c](const torch::Tensor& x, bool training) mutable { return ae->forward(training ? corrupt(x, c) : x); };
    g.problem.corrupted = true;
    g.problem.x_train = torch::randn({kRows, kInputs});
    g.problem.y_train = g.problem.x_train;
    StageSettings s;
    s.optimizer = Optimizer::kAdam;
    s.learning_rate = 1e-3;
    s.batch_size = kBatch;
    s.chunk = kChunk;
    g.runner = make_epoch_runner(g.problem, s, g.corruption);
    return g;
  }();
  return f;
}

void BM_Epoch(benchmark::State& state) {
  Fixture& f = fixture();
  long samples = 0;
  for (auto _ : state) benchmark::DoNotOptimize(f.runner->run_epoch(samples));
}

void BM_FullGradient(benchmark::State& state) {
  Fixture& f = fixture();
  for (auto _ : state) {
    f.problem.module->zero_grad();
    benchmark::DoNotOptimize(evaluate(f.problem, f.problem.x_train, f.problem.y_train, kChunk, false, true));
  }
}

// The Python script's timings, run once (it takes its own medians); null when it cannot run.
const nlohmann::json& python() {
  static const nlohmann::json result = [] {
    const char* py = std::getenv("DECOUPLE_PYTHON");
    // Python runs with the allocator policy this process has (keep_freed_memory), so that the
    // two compare their loops, not their malloc settings.
    const std::string command = kept_memory_environment() + " " + std::string(py && *py ? py : "/usr/bin/python3") + " " +
                                DECOUPLE_SOURCE_DIR + "/tests/bench/train_epoch.py --rows " + std::to_string(kRows) + " --inputs " +
                                std::to_string(kInputs) + " --hidden " + std::to_string(kHidden) + " --batch " + std::to_string(kBatch) +
                                " --chunk " + std::to_string(kChunk) + " --threads 1 2>/dev/null";
    std::FILE* pipe = popen(command.c_str(), "r");
    if (!pipe) return nlohmann::json();
    std::string out;
    char buf[512];
    while (std::fgets(buf, sizeof buf, pipe)) out += buf;
    if (pclose(pipe) != 0) return nlohmann::json();
    return nlohmann::json::parse(out, nullptr, false);
  }();
  return result;
}

void python_row(benchmark::State& state, const char* key) {
  const nlohmann::json& p = python();
  if (p.is_discarded() || !p.contains(key)) {
    state.SkipWithError("PyTorch's Python did not run (apt-get install python3-torch)");
    return;
  }
  for (auto _ : state) state.SetIterationTime(p.at(key).get<double>());
}
void BM_PythonEpoch(benchmark::State& state) { python_row(state, "epoch_s"); }
void BM_PythonFullGradient(benchmark::State& state) { python_row(state, "full_gradient_s"); }

BENCHMARK(BM_Epoch)->Unit(benchmark::kMillisecond)->Repetitions(5)->DisplayAggregatesOnly(true);
BENCHMARK(BM_FullGradient)->Unit(benchmark::kMillisecond)->Repetitions(5)->DisplayAggregatesOnly(true);
BENCHMARK(BM_PythonEpoch)->Unit(benchmark::kMillisecond)->UseManualTime()->Iterations(1);
BENCHMARK(BM_PythonFullGradient)->Unit(benchmark::kMillisecond)->UseManualTime()->Iterations(1);

}  // namespace

int main(int argc, char** argv) {
  keep_freed_memory();
  set_threads(1);
  const RuntimeInfo info = runtime_info();
  std::printf("LibTorch %s, %s (%d threads), %d intra-op thread\n", info.torch_version.c_str(), info.blas_name.c_str(), info.blas_threads,
              info.intra_op_threads);
  bench::TimingReporter reporter;
  return bench::run_benchmarks(argc, argv, reporter, [&] {
    std::printf("\n| loop (%d poses, %d hidden, 1 thread) | decouple-train (ms) | PyTorch's Python (ms) | ratio |\n|---|---|---|---|\n",
                kRows, kHidden);
    for (const auto& [ours, theirs, name] : {std::tuple{"BM_Epoch", "BM_PythonEpoch", "mini-batch epoch (Adam, batch 128)"},
                                             std::tuple{"BM_FullGradient", "BM_PythonFullGradient", "full-batch loss and gradient"}}) {
      const double a = reporter.microseconds(ours), b = reporter.microseconds(theirs);
      if (a > 0 && b > 0) std::printf("| %s | %.1f | %.1f | %.2fx |\n", name, a / 1e3, b / 1e3, b / a);
    }
  });
}
