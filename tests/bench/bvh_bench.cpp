// BVH reading and writing throughput on a 100,000-frame CMU-layout clip (31 joints, 96 values a
// line, about 70 MB), against two baselines measured in the same run: std::strtod and
// std::istringstream over the same motion text (what a hand-written reader typically does).
//
//   build/bin/bvh_bench                       # all, then a ratio table
//   build/bin/bvh_bench --benchmark_filter=Parse
//
// The clip is made by tiling a real clip from DECOUPLE_DATA_DIR when one is there (so the numbers
// have real digits), otherwise from deterministic pseudo-random angles.

#include "core/file_io.h"
#include "motion/bvh.h"
#include "timing_reporter.h"

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <random>
#include <sstream>

namespace {

constexpr int kFrames = 100000;

std::string find_real_clip() {
  const char* env = std::getenv("DECOUPLE_DATA_DIR");
  std::string dir = env && *env ? env : DECOUPLE_DEFAULT_DATA_DIR;
  const std::string path = dir + "/neutral/02_01.bvh";
  return std::filesystem::exists(path) ? path : "";
}

// The benchmark's input text, built once.
const std::string& big_bvh() {
  static const std::string text = [] {
    std::string hierarchy, motion_lines;
    const std::string real = find_real_clip();
    std::vector<std::string> lines;
    if (!real.empty()) {
      decouple::Result<std::string> file = decouple::read_file(real);
      const std::string& s = file.value();
      const auto motion = s.find("MOTION");
      hierarchy = s.substr(0, motion);
      std::istringstream in(s.substr(s.find("Frame Time:", motion)));
      std::string line;
      std::getline(in, line);
      while (std::getline(in, line))
        if (line.find_first_not_of(" \t\r") != std::string::npos) lines.push_back(line);
    } else {
      // Same hierarchy shape as CMU: a root with 6 channels and 30 joints in a chain.
      hierarchy = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n";
      for (int j = 1; j < 31; ++j)
        hierarchy += "JOINT J" + std::to_string(j) + "\n{\n\tOFFSET 0 5.1234 0\n\tCHANNELS 3 Zrotation Yrotation Xrotation\n";
      hierarchy += "End Site\n{\n\tOFFSET 0 1 0\n}\n";
      for (int j = 0; j < 31; ++j) hierarchy += "}\n";
      std::mt19937 rng(1);
      std::uniform_real_distribution<double> d(-180, 180);
      for (int f = 0; f < 300; ++f) {
        std::ostringstream l;
        l.setf(std::ios::fixed);
        l.precision(4);
        for (int v = 0; v < 96; ++v) l << (v ? " " : "") << d(rng);
        lines.push_back(l.str());
      }
    }
    std::string out = hierarchy + "MOTION\nFrames: " + std::to_string(kFrames) + "\nFrame Time: 0.0083333\n";
    for (int f = 0; f < kFrames; ++f) (out += lines[f % lines.size()]) += '\n';
    return out;
  }();
  return text;
}

std::string_view motion_text() {
  const std::string& s = big_bvh();
  const auto start = s.find('\n', s.find("Frame Time:")) + 1;
  return std::string_view(s).substr(start);
}

void set_counters(benchmark::State& state, std::size_t bytes) {
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(kFrames), benchmark::Counter::kIsIterationInvariantRate);
  state.SetBytesProcessed(static_cast<int64_t>(state.iterations() * bytes));
}

void BM_ParseBvh(benchmark::State& state) {
  const std::string& text = big_bvh();
  for (auto _ : state) {
    decouple::Result<decouple::Clip> clip = decouple::parse_bvh(text, "bench.bvh");
    if (!clip) state.SkipWithError(clip.message().c_str());
    benchmark::DoNotOptimize(clip);
  }
  set_counters(state, text.size());
}

void BM_ReadBvhFile(benchmark::State& state) {
  const std::string path = (std::filesystem::temp_directory_path() / "decouple_bench_100k.bvh").string();
  if (!decouple::write_file_atomically(path, big_bvh()).ok()) state.SkipWithError("cannot write the input file");
  for (auto _ : state) {
    decouple::Result<decouple::Clip> clip = decouple::read_bvh(path);
    if (!clip) state.SkipWithError(clip.message().c_str());
    benchmark::DoNotOptimize(clip);
  }
  set_counters(state, big_bvh().size());
  std::filesystem::remove(path);
}

// The streaming reader (motion/bvh.h BvhFileReader), frame by frame into one frame's buffers: what
// each pass of the streaming split costs.
void BM_StreamBvhFile(benchmark::State& state) {
  const std::string path = (std::filesystem::temp_directory_path() / "decouple_bench_100k_stream.bvh").string();
  if (!decouple::write_file_atomically(path, big_bvh()).ok()) state.SkipWithError("cannot write the input file");
  for (auto _ : state) {
    decouple::Result<decouple::BvhFileReader> r = decouple::BvhFileReader::open(path);
    if (!r) {
      state.SkipWithError(r.message().c_str());
      break;
    }
    const decouple::Skeleton& s = r.value().header().skeleton;
    std::vector<decouple::Quat> q(s.size());
    std::vector<Eigen::Vector3d> t(std::max(1, s.translated_joint_count()));
    for (bool got = true; got;)
      if (!r.value().next(q.data(), t.data(), got).ok()) state.SkipWithError("read failed");
    benchmark::DoNotOptimize(q.data());
  }
  set_counters(state, big_bvh().size());
  std::filesystem::remove(path);
}

void BM_BaselineStrtod(benchmark::State& state) {
  // Numbers only: no hierarchy, no quaternions, no checks.
  const std::string text(motion_text());
  for (auto _ : state) {
    const char* p = text.c_str();
    char* end;
    double sum = 0.0;
    for (double v = std::strtod(p, &end); end != p; v = std::strtod(p, &end)) {
      sum += v;
      p = end;
    }
    benchmark::DoNotOptimize(sum);
  }
  set_counters(state, text.size());
}

void BM_BaselineIstream(benchmark::State& state) {
  const std::string text(motion_text());
  for (auto _ : state) {
    std::istringstream in(text);
    double v, sum = 0.0;
    while (in >> v) sum += v;
    benchmark::DoNotOptimize(sum);
  }
  set_counters(state, text.size());
}

void BM_FormatBvh(benchmark::State& state) {
  decouple::Result<decouple::Clip> clip = decouple::parse_bvh(big_bvh(), "bench.bvh");
  std::size_t bytes = 0;
  for (auto _ : state) {
    std::string out = decouple::format_bvh(clip.value());
    bytes = out.size();
    benchmark::DoNotOptimize(out);
  }
  set_counters(state, bytes);
}

BENCHMARK(BM_ParseBvh)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_ReadBvhFile)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_StreamBvhFile)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_BaselineStrtod)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_BaselineIstream)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_FormatBvh)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

int main(int argc, char** argv) {
  std::printf("input: %s\n", find_real_clip().empty() ? "synthetic angles" : find_real_clip().c_str());
  decouple::bench::TimingReporter reporter;
  return decouple::bench::run_benchmarks(argc, argv, reporter, [&] {
    const double parse = reporter.microseconds("BM_ParseBvh");
    if (parse <= 0.0) return;
    std::printf("\n| benchmark (%d frames, %.1f MB) | ms | time / BM_ParseBvh |\n|---|---|---|\n", kFrames, big_bvh().size() / 1e6);
    for (const char* name :
         {"BM_ParseBvh", "BM_ReadBvhFile", "BM_StreamBvhFile", "BM_BaselineStrtod", "BM_BaselineIstream", "BM_FormatBvh"}) {
      const double t = reporter.microseconds(name);
      if (t > 0.0) std::printf("| %s | %.1f | %.2f |\n", name, t / 1e3, t / parse);
    }
  });
}
