#pragma once
// Resampling a clip to another frame rate (120 -> 60 or 30 Hz, or any ratio).

#include "core/result.h"
#include "motion/clip.h"

namespace decouple {

/// The clip sampled at `frame_rate` (frames per second, > 0) over its own time span: frame i is at
/// time i / frame_rate, up to the time of the last input frame. Rotations are slerped on the
/// shortest arc, translations interpolated linearly; an output time that falls on an input frame
/// copies it exactly, so 120 -> 60 Hz keeps every other frame bit for bit (a ratio within 1e-4 of
/// a whole number counts as whole, since files round their frame time). Error when frame_rate is
/// not a positive finite number.
Result<Clip> resample(const Clip& clip, double frame_rate);

}  // namespace decouple
