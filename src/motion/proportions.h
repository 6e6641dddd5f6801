#pragma once
// Body-proportion augmentation: the same motion on a body with other segment lengths, for
// training data that does not tie the network to its few people's bone lengths.

#include "motion/clip.h"

#include <vector>

namespace decouple {

/// `clip` with each joint's rest offset (and End Site) scaled by `scale[joint]` (the root's
/// entry is unused) and its position channels scaled with the body: the root's translation by the
/// legs' length ratio (the rest offsets of the joints whose role is a leg's, hip to toe, summed;
/// all bones' when the skeleton names none), so the feet stay on the floor and a stride keeps its
/// share of the leg; other joints' position channels by their own scale. Rotations are the
/// clip's: the motion's angles on another body. scale must have one entry per joint, each > 0.
Clip with_proportions(const Clip& clip, const std::vector<double>& scale);

}  // namespace decouple
