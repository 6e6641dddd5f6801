// The runtime against LibTorch, for the benchmark hidden sizes 300 / 150 / 50 / 15, and for each of
// the runtime network's variants (the second argument, kVariants): the Eigen path (float32, what
// CPUs without AVX2 run, the baseline) and runtime/kernels in float32, float16 and bfloat16 on this
// CPU's widest vector unit (a variant this CPU cannot run falls back to float32 and is left out):
//  - BM_StreamFrame: one live frame through the runtime (LiveDecoupler::push): features (FK,
//    contacts, velocities), the network, and the decoupling of every joint (E, activity, E*, B');
//  - BM_TorchStreamFrame: the same live frame with LibTorch's forward in place of the runtime's
//    network (like for like with BM_StreamFrame);
//  - BM_NetworkFrame / BM_TorchFrame: the network alone for one frame, runtime and LibTorch;
//  - BM_WeightsRead: reading every weight of the network once from cache, no arithmetic, at 4 bytes
//    a weight (float32) and 2 (float16, bfloat16). A network evaluated one frame at a time cannot be
//    faster than this (each weight is used once per frame and the 300-unit weights, 527 KB in
//    float32, live in L2), so it is the floor of each precision's network time;
//  - BM_FeaturesFrame / BM_LayersFrame: the two halves of the stream frame outside the network
//    (the layers also with the fingers' posture from the take, and with an actor that follows the
//    motion);
//  - BM_RuntimeBatch / BM_TorchBatch: 4096 frames at once (frames per second).
// Run pinned to one core: `taskset -c 1 build/bin/runtime_bench`; a ratio table of the medians of
// three repetitions follows.

#include "decoupling/body_parts.h"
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

// The runtime network's variants, by the benchmarks' second argument.
struct Variant {
  const char* name;
  decouple::NetworkOptions options;
};
const Variant kVariants[] = {
    {"float32 (Eigen)", {decouple::Precision::kFloat32, decouple::VectorUnit::kPortable}},
    {"float32", {decouple::Precision::kFloat32, decouple::VectorUnit::kAvx512}},
    {"float16", {decouple::Precision::kFloat16, decouple::VectorUnit::kAvx512}},
    {"bfloat16", {decouple::Precision::kBFloat16, decouple::VectorUnit::kAvx512}},
};
constexpr int kVariantCount = 4;

struct Fixture {
  decouple::synth::CorpusClip clip;
  std::shared_ptr<decouple::train::StackedNet> net;
  std::shared_ptr<decouple::Decoupler> decoupler;  // float32 (kernels where the CPU has them)
  std::shared_ptr<decouple::Decoupler> variants[kVariantCount];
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
  const std::string bytes = decouple::encode_model(m);
  for (int v = 0; v < kVariantCount; ++v)
    f.variants[v] =
        std::make_shared<decouple::Decoupler>(decouple::Decoupler::from_bytes(bytes, "bench.dcm", kVariants[v].options).value());
  f.decoupler = f.variants[1];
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

// The decoupler of the variant in the benchmark's second argument; null (and the benchmark skipped)
// when this CPU runs it as another variant.
const decouple::Decoupler* variant(benchmark::State& state, Fixture& f) {
  const int v = static_cast<int>(state.range(1));
  const Network& n = f.variants[v]->network();
  const bool runs = v == 0 ? n.unit() == decouple::VectorUnit::kPortable
                           : n.unit() != decouple::VectorUnit::kPortable && n.precision() == kVariants[v].options.precision;
  if (!runs) {
    state.SkipWithError("this CPU runs this variant as another");
    return nullptr;
  }
  return f.variants[v].get();
}

// One live frame through the runtime's public live API, as `decouple stream` runs it.
void BM_StreamFrame(benchmark::State& state) {
  Fixture& f = fixture(static_cast<int>(state.range(0)));
  const decouple::Decoupler* d = variant(state, f);
  if (!d) return;
  const decouple::Clip& clip = f.clip.original;
  auto live = decouple::LiveDecoupler::create(*d, clip.skeleton, clip.frame_time, 0.0, {}, "bench").value();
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

// An actor calibrated on `takes` takes that follows the motion (runtime/actor_constants.h): made-up
// constants of a few degrees and take centres spread over the hips' velocity features (the first
// six), as decouple calibrate would write them.
decouple::ActorConstants made_up_actor(int joints, int takes) {
  decouple::ActorConstants a;
  auto turn = [](double degrees, int k) {
    return decouple::Quat(
        Eigen::AngleAxisd(degrees * decouple::kRadiansPerDegree, Eigen::Vector3d(std::sin(k), std::cos(2.0 * k), 0.5).normalized()));
  };
  for (int j = 0; j < joints; ++j) a.offset.push_back(turn(5.0, j));
  a.motion.columns = {0, 1, 2, 3, 4, 5};
  a.motion.scale.assign(6, 0.3);
  for (int t = 0; t < takes; ++t) {
    a.motion.centre.push_back(std::vector<double>(6, 0.2 * t));
    std::vector<decouple::Quat> offsets;
    for (int j = 0; j < joints; ++j) offsets.push_back(turn(3.0 + t, j + 7 * t));
    a.motion.offset.push_back(offsets);
  }
  return a;
}

// Argument 0: every joint's constant the actor's; 1: the fingers' and thumbs' the take's running
// mean (LiveDecoupler::set_posture_joints, the default of a LiveSession); 2: that and an actor
// calibrated on 7 takes whose constants follow the frame's motion.
void BM_LayersFrame(benchmark::State& state) {
  Fixture& f = fixture(300);
  const decouple::Clip& clip = f.clip.original;
  auto live = decouple::LiveDecoupler::create(*f.decoupler, clip.skeleton, clip.frame_time, 0.0, {}, "bench").value();
  if (state.range(0) >= 1) {
    const std::vector<int> fingers = decouple::finger_joints(clip.skeleton, f.decoupler->global_joints(clip.skeleton));
    if (fingers.empty()) return state.SkipWithError("the clip has no finger joints");
    live.set_posture_joints(fingers);
  }
  if (state.range(0) == 2) live.set_actor(made_up_actor(clip.num_joints(), 7));
  const float* features = f.torch_frame.data_ptr<float>();
  std::vector<float> pose(f.decoupler->network().output_dim());
  Network::Workspace ws = f.decoupler->network().make_workspace();
  f.decoupler->network().run(f.torch_frame.data_ptr<float>(), pose.data(), ws);
  std::vector<decouple::Quat> mechanics(clip.num_joints());
  int frame = 0;
  for (auto _ : state) {
    live.layers(&clip.rotations[static_cast<std::size_t>(frame) * clip.num_joints()], pose.data(), mechanics.data(), nullptr, features);
    benchmark::DoNotOptimize(mechanics.data());
    if (++frame == clip.num_frames) frame = 0;
  }
}

// The network alone, one frame: the like-for-like comparison with BM_TorchFrame.
void BM_NetworkFrame(benchmark::State& state) {
  Fixture& f = fixture(static_cast<int>(state.range(0)));
  const decouple::Decoupler* d = variant(state, f);
  if (!d) return;
  Network::Workspace ws = d->network().make_workspace();
  std::vector<float> pose(d->network().output_dim());
  const float* in = f.torch_frame.data_ptr<float>();
  for (auto _ : state) {
    d->network().run(in, pose.data(), ws);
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
// each other the way a float sum would, so this runs at the cache's read bandwidth. The second
// argument is the bytes per weight (4 or 2).
void BM_WeightsRead(benchmark::State& state) {
  Fixture& f = fixture(static_cast<int>(state.range(0)));
  std::vector<float> weights;
  for (const decouple::NamedTensor& t : f.decoupler->model().tensors)
    if (t.name.rfind("reference.", 0) != 0 && t.name.rfind("features.", 0) != 0)
      weights.insert(weights.end(), t.data.begin(), t.data.end());
  weights.resize((weights.size() * state.range(1) / 4 + 31) / 32 * 32, 0.0f);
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
  const decouple::Decoupler* d = variant(state, f);
  if (!d) return;
  for (auto _ : state) {
    Network::RowMatrix y = d->network().run_batch(f.batch);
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
constexpr int kSizes[] = {300, 150, 50, 15};
void sizes(benchmark::internal::Benchmark* b) {
  for (int h : kSizes) b->Arg(h);
  b->Repetitions(3)->DisplayAggregatesOnly(true);
}
void sizes_and_variants(benchmark::internal::Benchmark* b) {
  for (int h : kSizes)
    for (int v = 0; v < kVariantCount; ++v) b->Args({h, v});
  b->Repetitions(3)->DisplayAggregatesOnly(true);
}
void sizes_and_bytes(benchmark::internal::Benchmark* b) {
  for (int h : kSizes)
    for (int bytes : {4, 2}) b->Args({h, bytes});
  b->Repetitions(3)->DisplayAggregatesOnly(true);
}
BENCHMARK(BM_StreamFrame)->Apply(sizes_and_variants)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TorchStreamFrame)->Apply(sizes)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_NetworkFrame)->Apply(sizes_and_variants)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TorchFrame)->Apply(sizes)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_WeightsRead)->Apply(sizes_and_bytes)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_FeaturesFrame)->Repetitions(3)->DisplayAggregatesOnly(true)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_LayersFrame)->Arg(0)->Arg(1)->Arg(2)->Repetitions(3)->DisplayAggregatesOnly(true)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RuntimeBatch)->Apply(sizes_and_variants)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TorchBatch)->Apply(sizes)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  decouple::bench::TimingReporter reporter;
  return decouple::bench::run_benchmarks(argc, argv, reporter, [&] {
    std::printf("\nVector unit: %s. Ratios are LibTorch's time over the runtime's, measured in this run.\n",
                decouple::vector_unit_name(fixture(15).decoupler->network().unit()).c_str());
    std::printf(
        "\n| hidden | precision | stream frame (us) | ratio to LibTorch's network in the frame | network (us) | ratio to "
        "LibTorch's | weights read once (us) | batch (frames/s) | ratio to LibTorch's |\n"
        "|---|---|---|---|---|---|---|---|---|\n");
    for (int h : kSizes) {
      const std::string n = "/" + std::to_string(h);
      const double ts = reporter.microseconds("BM_TorchStreamFrame" + n), t = reporter.microseconds("BM_TorchFrame" + n);
      const double tb = reporter.microseconds("BM_TorchBatch" + n);
      for (int v = 0; v < kVariantCount; ++v) {
        const std::string a = n + "/" + std::to_string(v);
        const double s = reporter.microseconds("BM_StreamFrame" + a), w = reporter.microseconds("BM_NetworkFrame" + a);
        const double rb = reporter.microseconds("BM_RuntimeBatch" + a);
        const double read = reporter.microseconds("BM_WeightsRead" + n + (v < 2 ? "/4" : "/2"));
        if (s <= 0 || ts <= 0 || w <= 0 || t <= 0 || read <= 0 || rb <= 0 || tb <= 0) continue;
        std::printf("| %d | %s | %.2f | %.1fx | %.2f | %.1fx | %.2f | %.0f | %.2fx |\n", h, kVariants[v].name, s, ts / s, w, t / w, read,
                    4096.0 / (rb * 1e-6), tb / rb);
      }
      if (ts > 0 && t > 0 && tb > 0)
        std::printf("| %d | LibTorch (float32) | %.2f | | %.2f | | | %.0f | |\n", h, ts, t, 4096.0 / (tb * 1e-6));
    }
    const double features = reporter.microseconds("BM_FeaturesFrame"), layers = reporter.microseconds("BM_LayersFrame/0");
    const double posture = reporter.microseconds("BM_LayersFrame/1"), motion = reporter.microseconds("BM_LayersFrame/2");
    if (features > 0 && layers > 0)
      std::printf("\nOutside the network, every size: features %.2f us, layers (E, A, E*, B' of every joint) %.2f us.\n", features, layers);
    if (layers > 0 && posture > 0)
      std::printf("Layers with the fingers' posture from the take so far (the default): %.2f us, %.2fx the layers without.\n", posture,
                  posture / layers);
    if (posture > 0 && motion > 0)
      std::printf("With that and an actor calibrated on 7 takes that follows the motion: %.2f us, %.2fx the default.\n", motion,
                  motion / posture);
  });
}
