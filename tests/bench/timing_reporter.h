#pragma once
// A console reporter that also keeps each benchmark's real time, so a bench program can print a
// table of ratios against its baselines measured in the same run.

#include <benchmark/benchmark.h>

#include <map>
#include <set>
#include <string>
#include <vector>

namespace decouple::bench {

class TimingReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      if (r.error_occurred) continue;
      // With repetitions, the median stands for the benchmark (robust to a noisy neighbour on a
      // shared machine); the other aggregates are only printed.
      const bool median = r.run_type == Run::RT_Aggregate && r.aggregate_name == "median";
      if (r.run_type == Run::RT_Aggregate && !median) continue;
      // "BM_Name" or "BM_Name/arg", whatever MinTime or Unit the benchmark was given.
      const std::string key = r.run_name.function_name + (r.run_name.args.empty() ? "" : "/" + r.run_name.args);
      const double per_unit_us = r.time_unit == benchmark::kMillisecond  ? 1e3
                                 : r.time_unit == benchmark::kSecond     ? 1e6
                                 : r.time_unit == benchmark::kNanosecond ? 1e-3
                                                                         : 1.0;
      if (median || !medians_.count(key)) microseconds_[key] = r.GetAdjustedRealTime() * per_unit_us;
      if (median) medians_.insert(key);
    }
    ConsoleReporter::ReportRuns(runs);
  }
  /// Real time per iteration in microseconds, 0 when that benchmark did not run.
  double microseconds(const std::string& key) const {
    const auto it = microseconds_.find(key);
    return it == microseconds_.end() ? 0.0 : it->second;
  }

 private:
  std::map<std::string, double> microseconds_;
  std::set<std::string> medians_;
};

/// Initialise, run everything with `reporter`, then `table()`; the main() of each bench program.
template <class Table>
int run_benchmarks(int argc, char** argv, TimingReporter& reporter, Table table) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  table();
  benchmark::Shutdown();
  return 0;
}

}  // namespace decouple::bench
