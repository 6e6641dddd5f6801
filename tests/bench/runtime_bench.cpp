// The runtime against LibTorch, for the benchmark hidden sizes 300 / 150 / 50 / 15:
//  - BM_StreamFrame: one live frame through the Eigen runtime (LiveDecoupler::push): features (FK,
//    contacts, velocities), the network, and the decoupling of every joint (E, activity, E*, B');
//  - BM_TorchStreamFrame: the same live frame with LibTorch's forward in place of the runtime's
//    network (like for like with BM_StreamFrame);
//  - BM_NetworkFrame / BM_TorchFrame: the network alone for one frame, runtime and LibTorch;
//  - BM_WeightsRead: reading every weight of the network once from cache, no arithmetic. A float32
//    network evaluated one frame at a time cannot be faster than this (each weight is used once per
//    frame and the 300-unit weights, 527 KB, live in L2), so LibTorch / BM_WeightsRead is the largest
//    ratio any float32 runtime could show against LibTorch here;
//  - BM_FeaturesFrame / BM_LayersFrame: the two halves of the stream frame outside the network;
//  - BM_RuntimeBatch / BM_TorchBatch: 4096 frames at once (frames per second).
// Run pinned to one core: `taskset -c 1 build/bin/runtime_bench`; a ratio table of the medians of
// three repetitions follows.

#include "export.h"
#include "features/clip_features.h"
#include "runtime/decoupler.h"
#include "runtime/live_decoupler.h"
#include "synth/corpus.h"
#include "timing_reporter.h"

#include <benchmark/benchmark.h>

#include <cstring>
#ifdef __AVX2__
#include <immintrin.h>
#endif
#include <map>

namespace {

using decouple::Network;

struct Fixture {
  decouple::synth::CorpusClip clip;
  std::shared_ptr<decouple::train::StackedNet> net;
  std::shared_ptr<decouple::Decoupler> decoupler;
  torch::Tensor torch_frame, torch_batch;
  Network::RowMatrix batch;
};

// One network of `hidden` units (random weights: speed does not depend on them) and a clip.
Fixture& fixture(int hidden) {
  static std::map<int, Fixture> cache;
  auto it = cache.find(hidden);
  if (it != cache.end()) return it->second;
  at::set_num_threads(1);
  torch::manual_seed(hidden);
  Fixture f;
  decouple::synth::CorpusOptions o;
  o.neutral = 2;
  o.expressive = 0;
  o.seconds = 10.0;
  f.clip = decouple::synth::make_corpus_clip(o, 1);  // a walk
  const decouple::FeatureSettings settings;
  decouple::train::DenoisingAutoencoder ae(decouple::train::AutoencoderOptions{120, hidden});
  decouple::train::CorrelationNet corr(decouple::train::CorrelationOptions{19, hidden, hidden});
  f.net = std::make_shared<decouple::train::StackedNet>(corr, ae);
  // Random weights would predict random rotations, so every joint's residual would saturate the
  // activity filter and skip its costliest branch. The decoder instead predicts near the clip's mean
  // pose (small weights, the mean as its bias), as a trained network does; speed is otherwise
  // independent of the values.
  {
    const decouple::PoseLayout layout = decouple::PoseLayout::for_skeleton(f.clip.original.skeleton);
    const std::vector<float> poses = decouple::pose_vectors(f.clip.original, layout);
    const torch::Tensor mean = torch::from_blob(const_cast<float*>(poses.data()), {f.clip.original.num_frames, layout.dimension()}).mean(0);
    torch::NoGradGuard no_grad;
    (*f.net)->decoder->weight.mul_(0.01);
    (*f.net)->decoder->bias.copy_(mean);
  }
  decouple::train::ExportInfo info;
  info.skeleton = f.clip.original.skeleton;
  info.pose_joints = decouple::PoseLayout::for_skeleton(f.clip.original.skeleton).joints;
  info.feature_mean.assign(19, 0.0f);
  info.feature_std.assign(19, 1.0f);
  const torch::Tensor x = torch::randn({4096, 19});
  const decouple::ModelData m = decouple::train::model_data(*f.net, info, x.slice(0, 0, 8));
  auto d = decouple::Decoupler::from_bytes(decouple::encode_model(m), "bench.dcm");
  f.decoupler = std::make_shared<decouple::Decoupler>(std::move(d).value());
  f.torch_frame = x.slice(0, 0, 1).clone();
  f.torch_batch = x;
  f.batch = Eigen::Map<const Network::RowMatrix>(x.data_ptr<float>(), 4096, 19);
  return cache.emplace(hidden, std::move(f)).first->second;
}

// The fixture clip's feature extractor (floor at 0: the synthetic actors stand on y = 0).
decouple::FeatureExtractor extractor_for(const Fixture& f) {
  const decouple::Clip& clip = f.clip.original;
  const decouple::FeatureSettings& settings = f.decoupler->model().features;
  const decouple::ActorScale scale = decouple::rest_actor_scale(clip.skeleton, settings).value();
  return decouple::FeatureExtractor::create(settings, clip.skeleton, clip.frame_time, 0.0, scale).value();
}

// One live frame through the runtime's public live API, as `decouple stream` runs it.
void BM_StreamFrame(benchmark::State& state) {
  Fixture& f = fixture(static_cast<int>(state.range(0)));
  const decouple::Clip& clip = f.clip.original;
  auto live = decouple::LiveDecoupler::create(*f.decoupler, clip.skeleton, clip.frame_time, 0.0, {}, "bench").value();
  std::vector<decouple::Quat> mechanics(clip.num_joints());
  int frame = 0;
  for (auto _ : state) {
    const std::size_t at = static_cast<std::size_t>(frame);
    live.push(&clip.rotations[at * clip.num_joints()], &clip.translations[at * clip.num_translated], mechanics.data(), nullptr);
    benchmark::DoNotOptimize(mechanics.data());
    if (++frame == clip.num_frames) {
      frame = 0;
      live.reset();
    }
  }
  state.SetItemsProcessed(state.iterations());
}

// The same frame with LibTorch's forward (and normalisation) in place of the runtime's network.
void BM_TorchStreamFrame(benchmark::State& state) {
  Fixture& f = fixture(static_cast<int>(state.range(0)));
  torch::NoGradGuard no_grad;
  const decouple::Clip& clip = f.clip.original;
  const decouple::ModelData& m = f.decoupler->model();
  const std::int64_t inputs = m.features.dimension();
  const torch::Tensor mean = torch::from_blob(const_cast<float*>(m.find("features.mean")->data.data()), {1, inputs});
  const torch::Tensor stddev = torch::from_blob(const_cast<float*>(m.find("features.std")->data.data()), {1, inputs});
  decouple::FeatureExtractor x = extractor_for(f);
  auto live = decouple::LiveDecoupler::create(*f.decoupler, clip.skeleton, clip.frame_time, 0.0, {}, "bench").value();
  std::vector<float> features(x.dimension()), pose(f.decoupler->network().output_dim());
  std::vector<decouple::Quat> mechanics(clip.num_joints());
  int frame = 0;
  for (auto _ : state) {
    const std::size_t at = static_cast<std::size_t>(frame);
    x.push(&clip.rotations[at * clip.num_joints()], &clip.translations[at * clip.num_translated], features.data());
    const torch::Tensor in = (torch::from_blob(features.data(), {1, inputs}) - mean) / stddev;
    const torch::Tensor y = (*f.net)->forward(in).contiguous();
    std::copy_n(y.data_ptr<float>(), pose.size(), pose.data());
    live.layers(&clip.rotations[at * clip.num_joints()], pose.data(), mechanics.data(), nullptr);
    benchmark::DoNotOptimize(mechanics.data());
    if (++frame == clip.num_frames) {
      frame = 0;
      x.reset();
    }
  }
  state.SetItemsProcessed(state.iterations());
}

// The two parts of a live frame outside the network, at 300 units (they do not depend on the size).
void BM_FeaturesFrame(benchmark::State& state) {
  Fixture& f = fixture(300);
  const decouple::Clip& clip = f.clip.original;
  decouple::FeatureExtractor x = extractor_for(f);
  std::vector<float> features(x.dimension());
  int frame = 0;
  for (auto _ : state) {
    const std::size_t at = static_cast<std::size_t>(frame);
    x.push(&clip.rotations[at * clip.num_joints()], &clip.translations[at * clip.num_translated], features.data());
    benchmark::DoNotOptimize(features.data());
    if (++frame == clip.num_frames) {
      frame = 0;
      x.reset();
    }
  }
}

void BM_LayersFrame(benchmark::State& state) {
  Fixture& f = fixture(300);
  const decouple::Clip& clip = f.clip.original;
  auto live = decouple::LiveDecoupler::create(*f.decoupler, clip.skeleton, clip.frame_time, 0.0, {}, "bench").value();
  std::vector<float> pose(f.decoupler->network().output_dim());
  Network::Workspace ws = f.decoupler->network().make_workspace();
  f.decoupler->network().run(f.torch_frame.data_ptr<float>(), pose.data(), ws);
  std::vector<decouple::Quat> mechanics(clip.num_joints());
  int frame = 0;
  for (auto _ : state) {
    live.layers(&clip.rotations[static_cast<std::size_t>(frame) * clip.num_joints()], pose.data(), mechanics.data(), nullptr);
    benchmark::DoNotOptimize(mechanics.data());
    if (++frame == clip.num_frames) frame = 0;
  }
}

// The network alone, one frame: the like-for-like comparison with BM_TorchFrame.
void BM_NetworkFrame(benchmark::State& state) {
  Fixture& f = fixture(static_cast<int>(state.range(0)));
  Network::Workspace ws = f.decoupler->network().make_workspace();
  std::vector<float> pose(f.decoupler->network().output_dim());
  const float* in = f.torch_frame.data_ptr<float>();
  for (auto _ : state) {
    f.decoupler->network().run(in, pose.data(), ws);
    benchmark::DoNotOptimize(pose.data());
  }
  state.SetItemsProcessed(state.iterations());
}

void BM_TorchFrame(benchmark::State& state) {
  Fixture& f = fixture(static_cast<int>(state.range(0)));
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    torch::Tensor y = (*f.net)->forward(f.torch_frame);
    benchmark::DoNotOptimize(y.data_ptr<float>());
  }
  state.SetItemsProcessed(state.iterations());
}

// Every weight read once with 256-bit loads OR-ed into four accumulators: integer ORs never wait on
// each other the way a float sum would, so this runs at the cache's read bandwidth.
void BM_WeightsRead(benchmark::State& state) {
  Fixture& f = fixture(static_cast<int>(state.range(0)));
  std::vector<float> weights;
  for (const decouple::NamedTensor& t : f.decoupler->model().tensors)
    if (t.name.rfind("reference.", 0) != 0 && t.name.rfind("features.", 0) != 0)
      weights.insert(weights.end(), t.data.begin(), t.data.end());
  weights.resize((weights.size() + 31) / 32 * 32, 0.0f);
  for (auto _ : state) {
#ifdef __AVX2__
    __m256i acc[4] = {_mm256_setzero_si256(), _mm256_setzero_si256(), _mm256_setzero_si256(), _mm256_setzero_si256()};
    for (std::size_t i = 0; i < weights.size(); i += 32)
      for (int k = 0; k < 4; ++k)
        acc[k] = _mm256_or_si256(acc[k], _mm256_loadu_si256(reinterpret_cast<const __m256i*>(weights.data() + i + 8 * k)));
#else
    std::uint32_t acc[4] = {};
    for (std::size_t i = 0; i < weights.size(); i += 4)
      for (int k = 0; k < 4; ++k) {
        std::uint32_t bits;
        std::memcpy(&bits, &weights[i + k], sizeof bits);
        acc[k] |= bits;
      }
#endif
    benchmark::DoNotOptimize(acc);
  }
  state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(weights.size() * sizeof(float)));
}

void BM_RuntimeBatch(benchmark::State& state) {
  Fixture& f = fixture(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    Network::RowMatrix y = f.decoupler->network().run_batch(f.batch);
    benchmark::DoNotOptimize(y.data());
  }
  state.SetItemsProcessed(state.iterations() * f.batch.rows());
}

void BM_TorchBatch(benchmark::State& state) {
  Fixture& f = fixture(static_cast<int>(state.range(0)));
  torch::NoGradGuard no_grad;
  for (auto _ : state) {
    torch::Tensor y = (*f.net)->forward(f.torch_batch);
    benchmark::DoNotOptimize(y.data_ptr<float>());
  }
  state.SetItemsProcessed(state.iterations() * f.torch_batch.size(0));
}

// Three repetitions each; the table uses their medians (a shared machine has noisy neighbours).
#define SIZES ->Arg(300)->Arg(150)->Arg(50)->Arg(15)->Repetitions(3)->DisplayAggregatesOnly(true)
BENCHMARK(BM_StreamFrame) SIZES->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TorchStreamFrame) SIZES->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_NetworkFrame) SIZES->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TorchFrame) SIZES->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_WeightsRead) SIZES->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FeaturesFrame)->Repetitions(3)->DisplayAggregatesOnly(true)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LayersFrame)->Repetitions(3)->DisplayAggregatesOnly(true)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RuntimeBatch) SIZES->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TorchBatch) SIZES->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  decouple::bench::TimingReporter reporter;
  return decouple::bench::run_benchmarks(argc, argv, reporter, [&] {
    std::printf(
        "\n| hidden | stream frame (us) | same with LibTorch's network (us) | ratio | network (us) | LibTorch network (us) | "
        "ratio | weights read once (us) | LibTorch / read: float32 ceiling | runtime batch (frames/s) | LibTorch batch (frames/s) |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n");
    for (int h : {300, 150, 50, 15}) {
      const std::string n = "/" + std::to_string(h);
      const double s = reporter.microseconds("BM_StreamFrame" + n), ts = reporter.microseconds("BM_TorchStreamFrame" + n);
      const double w = reporter.microseconds("BM_NetworkFrame" + n), t = reporter.microseconds("BM_TorchFrame" + n);
      const double read = reporter.microseconds("BM_WeightsRead" + n);
      const double rb = reporter.microseconds("BM_RuntimeBatch" + n), tb = reporter.microseconds("BM_TorchBatch" + n);
      if (s <= 0 || ts <= 0 || w <= 0 || t <= 0 || read <= 0 || rb <= 0 || tb <= 0) continue;
      std::printf("| %d | %.2f | %.2f | %.1fx | %.2f | %.2f | %.1fx | %.2f | %.1fx | %.0f | %.0f |\n", h, s, ts, ts / s, w, t, t / w, read,
                  t / read, 4096.0 / (rb * 1e-6), 4096.0 / (tb * 1e-6));
    }
    const double features = reporter.microseconds("BM_FeaturesFrame"), layers = reporter.microseconds("BM_LayersFrame");
    if (features > 0 && layers > 0)
      std::printf("\nOutside the network, every size: features %.2f us, layers (E, A, E*, B' of every joint) %.2f us.\n", features, layers);
  });
}
