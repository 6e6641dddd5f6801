#include "data_parts.h"

#include "synth/rng.h"

#include <algorithm>
#include <cmath>

namespace decouple::train {

Parts split_rows(const PreparedSet& set, double validation_fraction, SplitBy by, std::uint64_t seed) {
  Parts p;
  synth::Rng rng(seed * 0x2545F4914F6CDD1Dull + 3);
  auto shuffle = [&rng](std::vector<std::int64_t>& v) {
    for (std::size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[rng.index(static_cast<int>(i))]);
  };
  if (by == SplitBy::kClip) {
    std::vector<std::int64_t> clips;  // training clips
    for (std::size_t c = 0; c < set.clips.size(); ++c)
      if (!set.is_test[set.clips[c].first_frame]) clips.push_back(static_cast<std::int64_t>(c));
    shuffle(clips);
    std::size_t n_val = static_cast<std::size_t>(std::lround(validation_fraction * clips.size()));
    if (validation_fraction > 0.0 && clips.size() >= 2) n_val = std::max<std::size_t>(1, std::min(n_val, clips.size() - 1));
    for (std::size_t i = 0; i < clips.size(); ++i) {
      const auto& c = set.clips[clips[i]];
      for (int f = c.first_frame; f < c.first_frame + c.frames; ++f) (i < n_val ? p.validation : p.train).push_back(f);
    }
    for (int f = 0; f < set.frames; ++f)
      if (set.is_test[f]) p.test.push_back(f);
  } else {
    for (int f = 0; f < set.frames; ++f) (set.is_test[f] ? p.test : p.train).push_back(f);
    shuffle(p.train);
    const std::size_t n_val = static_cast<std::size_t>(std::lround(validation_fraction * p.train.size()));
    p.validation.assign(p.train.begin(), p.train.begin() + n_val);
    p.train.erase(p.train.begin(), p.train.begin() + n_val);
  }
  std::sort(p.train.begin(), p.train.end());
  std::sort(p.validation.begin(), p.validation.end());
  return p;
}

}  // namespace decouple::train
