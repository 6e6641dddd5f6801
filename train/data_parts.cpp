#include "data_parts.h"

#include "synth/rng.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

namespace decouple::train {

Parts split_rows(const PreparedSet& set, double validation_fraction, SplitBy by, std::uint64_t seed) {
  Parts p;
  synth::Rng rng(seed * 0x2545F4914F6CDD1Dull + 3);
  auto shuffle = [&rng](std::vector<std::int64_t>& v) {
    for (std::size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[rng.index(static_cast<int>(i))]);
  };
  if (by != SplitBy::kFrame) {
    // Training clips in groups: a clip with its copies (mirror image, other bodies: SOURCE#...),
    // or every clip of a person when the test part holds people out, so that early stopping
    // judges what the test judges (a split by subject validated on frames of the people it
    // trains on kept improving for 1000 epochs while held-out people's error rose).
    std::vector<std::vector<std::int64_t>> groups;
    std::map<std::string, std::size_t> index;
    for (std::size_t c = 0; c < set.clips.size(); ++c) {
      if (set.is_test[set.clips[c].first_frame]) continue;
      const std::string& source = set.clips[c].source;
      const std::string key = by == SplitBy::kSubject ? clip_subject(source) : clip_file(source);
      const auto [it, fresh] = index.emplace(key, groups.size());
      if (fresh) groups.emplace_back();
      groups[it->second].push_back(static_cast<std::int64_t>(c));
    }
    std::vector<std::int64_t> order(groups.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<std::int64_t>(i);
    shuffle(order);
    std::size_t n_val = static_cast<std::size_t>(std::lround(validation_fraction * groups.size()));
    if (validation_fraction > 0.0 && groups.size() >= 2) n_val = std::max<std::size_t>(1, std::min(n_val, groups.size() - 1));
    for (std::size_t i = 0; i < order.size(); ++i)
      for (const std::int64_t clip : groups[order[i]]) {
        const auto& c = set.clips[clip];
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

std::vector<float> subject_weights(const PreparedSet& set, const std::vector<std::int64_t>& rows) {
  std::vector<int> subject_of_row(set.frames, 0);
  std::map<std::string, int> ids;
  for (const auto& c : set.clips) {
    const int id = ids.emplace(clip_subject(c.source), static_cast<int>(ids.size())).first->second;
    std::fill(subject_of_row.begin() + c.first_frame, subject_of_row.begin() + c.first_frame + c.frames, id);
  }
  std::vector<std::int64_t> count(ids.size(), 0);
  for (const std::int64_t r : rows) ++count[subject_of_row[r]];
  const double people = static_cast<double>(std::count_if(count.begin(), count.end(), [](std::int64_t n) { return n > 0; }));
  std::vector<float> w;
  w.reserve(rows.size());
  for (const std::int64_t r : rows)
    w.push_back(static_cast<float>(static_cast<double>(rows.size()) / (people * static_cast<double>(count[subject_of_row[r]]))));
  return w;
}

}  // namespace decouple::train
