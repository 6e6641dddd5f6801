#pragma once
// Which rows of a prepared set each part of a stage uses: train, validation (for early stopping)
// and test. No LibTorch here.

#include "data/dataset.h"

#include <cstdint>
#include <vector>

namespace decouple::train {

/// Row indices into a PreparedSet, each part sorted (test as split_and_normalize marked it).
struct Parts {
  std::vector<std::int64_t> train, validation, test;
};

/// The parts of `set`. The validation part is a deterministic share `validation_fraction` of the
/// training part, cut the way the test part was (whole clips when `by` is kClip, every clip of a
/// person when kSubject, so early stopping sees unseen clips or people as the test does; at least
/// one clip or person when there are two; a share of the clips or people, not of the frames), drawn with the
/// project's own RNG from `seed`, so that it does not depend on LibTorch's generator state.
Parts split_rows(const PreparedSet& set, double validation_fraction, SplitBy by, std::uint64_t seed);

/// Per row of `rows` (indices into `set`), the weight that makes every person's rows weigh alike:
/// rows / (people * that person's rows), people and rows counted within `rows` (clip_subject of
/// each clip). Their mean is 1, so a weighted mean squared error keeps the unweighted one's scale.
std::vector<float> subject_weights(const PreparedSet& set, const std::vector<std::int64_t>& rows);

}  // namespace decouple::train
