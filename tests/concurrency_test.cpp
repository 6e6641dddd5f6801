// Many live streams on one shared model, in several threads: the runtime's promise that a loaded
// Decoupler is immutable and every stream's state is its own. Run under ThreadSanitizer in CI
// (-DDECOUPLE_SANITIZE=thread), where any data race fails the test.

#include "features/clip_features.h"
#include "runtime/decoupler.h"
#include "runtime/live_decoupler.h"
#include "synth/corpus.h"

#include <gtest/gtest.h>

#include <string>
#include <thread>
#include <vector>

namespace decouple {
namespace {

// Every frame's B' then E* of one stream, [frames * joints * 2].
using Layers = std::vector<Quat>;

Result<LiveDecoupler> live_for(const Decoupler& d, const Clip& clip, const std::string& name) {
  return LiveDecoupler::create(d, clip.skeleton, clip.frame_time, estimate_floor_height(clip, d.model().features), ActivityFilter{}, name);
}

TEST(Concurrency, SixtyFourStreamsInEightThreadsEqualTheirOwnSplits) {
  constexpr int kClips = 8, kStreams = 64, kThreads = 8;
  Result<Decoupler> loaded = Decoupler::load(std::string(DECOUPLE_TEST_DATA) + "/golden_v1.dcm");
  ASSERT_TRUE(loaded.ok()) << loaded.message();
  const Decoupler& model = loaded.value();  // shared, read-only, by every thread below

  synth::CorpusOptions o;
  o.neutral = kClips / 2;
  o.expressive = kClips / 2;
  o.seconds = 1.5;
  std::vector<Clip> clips;
  std::vector<Layers> alone(kClips);  // each clip streamed alone, on this thread
  std::vector<ClipLayers> offline;
  for (int c = 0; c < kClips; ++c) {
    clips.push_back(synth::make_corpus_clip(o, c).original);
    const Clip& clip = clips.back();
    Result<ClipLayers> split = model.split(clip, "clip" + std::to_string(c));
    ASSERT_TRUE(split.ok()) << split.message();
    offline.push_back(std::move(split).value());
    Result<LiveDecoupler> live = live_for(model, clip, "alone");
    ASSERT_TRUE(live.ok()) << live.message();
    const int joints = clip.num_joints();
    alone[c].resize(static_cast<std::size_t>(clip.num_frames) * joints * 2);
    for (int f = 0; f < clip.num_frames; ++f) {
      Quat* out = &alone[c][static_cast<std::size_t>(f) * joints * 2];
      live.value().push(&clip.rotations[static_cast<std::size_t>(f) * joints],
                        clip.translations.data() + static_cast<std::size_t>(f) * clip.num_translated, out, out + joints);
    }
  }

  // Stream s plays clip s % kClips; thread t owns streams t, t + kThreads, ... and advances them
  // a frame at a time in turn, so streams of one clip run at once in different threads.
  std::vector<Layers> results(kStreams);
  std::vector<std::string> errors(kThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      std::vector<LiveDecoupler> streams;
      std::vector<int> ids;
      for (int s = t; s < kStreams; s += kThreads) {
        Result<LiveDecoupler> live = live_for(model, clips[s % kClips], "stream" + std::to_string(s));
        if (!live.ok()) {
          errors[t] = live.message();
          return;
        }
        streams.push_back(std::move(live).value());
        ids.push_back(s);
        const Clip& clip = clips[s % kClips];
        results[s].resize(static_cast<std::size_t>(clip.num_frames) * clip.num_joints() * 2);
      }
      for (int f = 0;; ++f) {
        bool any = false;
        for (std::size_t k = 0; k < streams.size(); ++k) {
          const Clip& clip = clips[ids[k] % kClips];
          if (f >= clip.num_frames) continue;
          any = true;
          const int joints = clip.num_joints();
          Quat* out = &results[ids[k]][static_cast<std::size_t>(f) * joints * 2];
          streams[k].push(&clip.rotations[static_cast<std::size_t>(f) * joints],
                          clip.translations.data() + static_cast<std::size_t>(f) * clip.num_translated, out, out + joints);
        }
        if (!any) break;
      }
    });
  for (std::thread& t : threads) t.join();
  for (const std::string& e : errors) ASSERT_TRUE(e.empty()) << e;

  for (int s = 0; s < kStreams; ++s) {
    const int c = s % kClips;
    const Clip& clip = clips[c];
    const int joints = clip.num_joints();
    // Bit for bit what the same clip gives streamed alone: no state leaks between streams.
    ASSERT_EQ(results[s].size(), alone[c].size());
    for (std::size_t i = 0; i < results[s].size(); ++i)
      ASSERT_TRUE(results[s][i].coeffs() == alone[c][i].coeffs()) << "stream " << s << " value " << i;
    // And the offline split of the whole clip, up to gemv-against-gemm rounding in the network.
    double worst = 0.0;
    for (int f = 0; f < clip.num_frames; ++f)
      for (int j = 0; j < joints; ++j) {
        const Quat* frame = &results[s][static_cast<std::size_t>(f) * joints * 2];
        worst = std::max(worst, angle_between(frame[j], offline[c].mechanics.rotation(f, j)));
        worst = std::max(worst, angle_between(frame[joints + j], offline[c].expression.rotation(f, j)));
      }
    EXPECT_LT(worst, 1e-5) << "stream " << s << " (radians)";
  }
}

}  // namespace
}  // namespace decouple
