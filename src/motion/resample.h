#pragma once
// Resampling a clip to another frame rate (120 -> 60 or 30 Hz, or any ratio).

#include "core/result.h"
#include "motion/clip.h"

#include <string>
#include <utility>

namespace decouple {

/// The clip sampled at `frame_rate` (frames per second, > 0) over its own time span: frame i is at
/// time i / frame_rate, up to the time of the last input frame. Rotations are slerped on the
/// shortest arc, translations interpolated linearly; an output time that falls on an input frame
/// copies it exactly, so 120 -> 60 Hz keeps every other frame bit for bit (a ratio within 1e-4 of
/// a whole number counts as whole, since files round their frame time). Error when frame_rate is
/// not a positive finite number.
Result<Clip> resample(const Clip& clip, double frame_rate);

/// `clip` sampled at `frames` frames evenly over its own time span (its first and last frame kept,
/// the same interpolation as resample), at frame time span / (frames - 1): the clip stretched or
/// squeezed in time to a given length. `frames` below 1 counts as 1 (the first frame).
Clip stretch_to_frames(const Clip& clip, int frames);

/// The first `frames` frames of `clip`, or `clip` looped (frame f is frame f mod length) when
/// `frames` is longer. Same skeleton and frame time.
Clip fit_length(const Clip& clip, int frames);

/// Two clips on a common timing, for mixing or blending frame by frame: `b` resampled to `a`'s
/// frame rate (when they differ by more than 1e-6 relative), then both cut to the shorter length,
/// or with `loop` `b` looped to `a`'s length. `source_b` names `b` in errors.
Result<std::pair<Clip, Clip>> match_timing(const Clip& a, const Clip& b, bool loop, const std::string& source_b);

/// match_timing for a mix: every clip of `others` at `lead`'s rate, and all of them, `lead` first,
/// cut to the shortest (with `loop`, each of `others` looped to `lead`'s length first).
/// `names[i]` names others[i] in errors.
Result<std::vector<Clip>> match_timing_all(const Clip& lead, const std::vector<const Clip*>& others, bool loop,
                                           const std::vector<std::string>& names);

}  // namespace decouple
