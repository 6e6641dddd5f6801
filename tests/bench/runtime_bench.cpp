// The runtime against LibTorch, for the benchmark hidden sizes 300 / 150 / 50 / 15:
//  - BM_StreamFrame: one live frame through the Eigen runtime: features (FK, contacts, velocities),
//    the network, and the decoupling of every joint (E, activity, E*, B');
//  - BM_TorchFrame: LibTorch's forward of the same network for one frame (network only);
//  - BM_RuntimeBatch / BM_TorchBatch: 4096 frames at once (frames per second).
//  - BM_NetworkFrame: the runtime's network alone for one frame (like for like with BM_TorchFrame).
// Run pinned to one core: `taskset -c 1 build/bin/runtime_bench`; a ratio table follows.

#include "decoupling/layers.h"
#include "export.h"
#include "features/clip_features.h"
#include "runtime/decoupler.h"
#include "synth/corpus.h"
#include "timing_reporter.h"

#include <benchmark/benchmark.h>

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
  decouple::train::ExportInfo info;
  for (const auto& j : f.clip.original.skeleton.joints) {
    info.joint_names.push_back(j.name);
    info.joint_parents.push_back(j.parent);
  }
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

void BM_StreamFrame(benchmark::State& state) {
  Fixture& f = fixture(static_cast<int>(state.range(0)));
  const decouple::Clip& clip = f.clip.original;
  const decouple::ModelData& m = f.decoupler->model();
  auto scale = decouple::rest_actor_scale(clip.skeleton, m.features).value();
  auto x = decouple::FeatureExtractor::create(m.features, clip.skeleton, clip.frame_time, 0.0, scale).value();
  Network::Workspace ws = f.decoupler->network().make_workspace();
  std::vector<float> features(x.dimension()), pose(f.decoupler->network().output_dim());
  std::vector<int> index;
  for (const auto& name : m.pose_joints) index.push_back(clip.skeleton.find(name));
  std::vector<decouple::Quat> mechanics(clip.num_joints());
  const decouple::ActivityFilter filter;
  int frame = 0;
  for (auto _ : state) {
    const std::size_t at = static_cast<std::size_t>(frame);
    x.push(&clip.rotations[at * clip.num_joints()], &clip.translations[at * clip.num_translated], features.data());
    f.decoupler->network().run(features.data(), pose.data(), ws);
    for (std::size_t k = 0; k < index.size(); ++k) {
      const decouple::Quat b = decouple::quat_normalize(decouple::Quat(pose[4 * k], pose[4 * k + 1], pose[4 * k + 2], pose[4 * k + 3]));
      mechanics[index[k]] = decouple::split_joint(clip.rotation(frame, index[k]), b, filter).mechanics;
    }
    benchmark::DoNotOptimize(mechanics.data());
    if (++frame == clip.num_frames) {
      frame = 0;
      x.reset();
    }
  }
  state.SetItemsProcessed(state.iterations());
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

#define SIZES ->Arg(300)->Arg(150)->Arg(50)->Arg(15)
BENCHMARK(BM_StreamFrame) SIZES->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_NetworkFrame) SIZES->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TorchFrame) SIZES->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RuntimeBatch) SIZES->Unit(benchmark::kMillisecond);
BENCHMARK(BM_TorchBatch) SIZES->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  decouple::bench::TimingReporter reporter;
  return decouple::bench::run_benchmarks(argc, argv, reporter, [&] {
    std::printf("\n| hidden | stream frame: features + network + decoupling (us) | network only (us) | LibTorch network (us) | "
                "LibTorch / stream | LibTorch / network | runtime batch (frames/s) | LibTorch batch (frames/s) |\n"
                "|---|---|---|---|---|---|---|---|\n");
    for (int h : {300, 150, 50, 15}) {
      const std::string n = "/" + std::to_string(h);
      const double s = reporter.microseconds("BM_StreamFrame" + n), t = reporter.microseconds("BM_TorchFrame" + n);
      const double w = reporter.microseconds("BM_NetworkFrame" + n);
      const double rb = reporter.microseconds("BM_RuntimeBatch" + n), tb = reporter.microseconds("BM_TorchBatch" + n);
      if (s <= 0 || t <= 0 || w <= 0 || rb <= 0 || tb <= 0) continue;
      std::printf("| %d | %.2f | %.2f | %.2f | %.1fx | %.1fx | %.0f | %.0f |\n", h, s, w, t, t / s, t / w, 4096.0 / (rb * 1e-6),
                  4096.0 / (tb * 1e-6));
    }
  });
}
