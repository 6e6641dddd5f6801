#include "motion/resample.h"

#include "core/text.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>

namespace decouple {

namespace {

// A tolerance of a millionth of a frame absorbs rounding in the division.
constexpr double kEps = 1e-6;

// Frame `i` of `out` from `clip` at fractional frame `src` (0 .. frames - 1): rotations slerped
// on the shortest arc, translations interpolated linearly, an input frame copied exactly.
void sample_frame(const Clip& clip, double src, Clip& out, int i) {
  int f0 = static_cast<int>(std::floor(src + kEps));
  double alpha = src - f0;
  if (std::abs(alpha) < kEps) alpha = 0.0;
  if (f0 >= clip.num_frames - 1) {
    f0 = clip.num_frames - 1;
    alpha = 0.0;
  }
  for (int j = 0; j < clip.num_joints(); ++j) {
    out.rotation(i, j) = alpha == 0.0 ? clip.rotation(f0, j) : quat_slerp(clip.rotation(f0, j), clip.rotation(f0 + 1, j), alpha);
    if (clip.translation_slot[j] >= 0) {
      const Eigen::Vector3d a = clip.local_translation(f0, j);
      out.set_local_translation(i, j, alpha == 0.0 ? a : Eigen::Vector3d((1.0 - alpha) * a + alpha * clip.local_translation(f0 + 1, j)));
    }
  }
}

}  // namespace

Result<Clip> resample(const Clip& clip, double frame_rate) {
  if (!(frame_rate > 0.0) || !std::isfinite(frame_rate))
    return error_at("resample", "frame rate must be a positive number, got " + std::to_string(frame_rate));
  const double new_dt = 1.0 / frame_rate;
  // Input frames per output frame. Files store rounded frame times (CMU: 0.0083333 for 1/120 s),
  // so a step within 1e-4 of a whole number is taken as that number: 120 -> 60 Hz then keeps
  // every other frame exactly instead of drifting by 0.0014 frames a second.
  double step = new_dt / clip.frame_time;
  if (std::abs(step - std::round(step)) < 1e-4 * step) step = std::round(step);
  // Bound the output before allocating it: a damaged frame time can ask for billions of frames.
  const double wanted = std::floor((clip.num_frames - 1) / step + kEps) + 1.0;
  if (!(wanted * std::max(1, clip.num_joints()) <= kMaxJointFrames))
    return error_at("resample", std::to_string(clip.num_frames) + " frames at " + number_text(clip.frame_rate()) + " Hz resampled to " +
                                    number_text(frame_rate) + " Hz would be " + number_text(wanted) + " frames of " +
                                    std::to_string(clip.num_joints()) + " joints, more than the limit of " +
                                    std::to_string(static_cast<long long>(kMaxJointFrames)) + " joint-frames");
  const int frames = static_cast<int>(wanted);
  Clip out = Clip::make(clip.skeleton, frames, new_dt);
  for (int i = 0; i < frames; ++i) sample_frame(clip, i * step, out, i);
  return out;
}

Clip stretch_to_frames(const Clip& clip, int frames) {
  const int n = std::max(1, frames);
  const double span = (clip.num_frames - 1) * clip.frame_time;
  Clip out = Clip::make(clip.skeleton, n, n > 1 && span > 0.0 ? span / (n - 1) : clip.frame_time);
  for (int i = 0; i < n; ++i) sample_frame(clip, n > 1 ? i * static_cast<double>(clip.num_frames - 1) / (n - 1) : 0.0, out, i);
  return out;
}

Clip fit_length(const Clip& c, int frames) {
  Clip out = Clip::make(c.skeleton, frames, c.frame_time);
  for (int f = 0; f < frames; ++f) {
    const int src = f % c.num_frames;
    for (int j = 0; j < c.num_joints(); ++j) {
      out.rotation(f, j) = c.rotation(src, j);
      if (c.translation_slot[j] >= 0) out.set_local_translation(f, j, c.local_translation(src, j));
    }
  }
  return out;
}

Result<std::pair<Clip, Clip>> match_timing(const Clip& a, const Clip& b, bool loop, const std::string& source_b) {
  Clip b_timed = b;
  if (std::abs(b.frame_rate() - a.frame_rate()) > 1e-6 * a.frame_rate()) {
    Result<Clip> r = resample(b, a.frame_rate());
    if (!r) return located(source_b, r.status().error());
    b_timed = std::move(r).value();
  }
  const int frames = loop ? a.num_frames : std::min(a.num_frames, b_timed.num_frames);
  return std::make_pair(fit_length(a, frames), fit_length(b_timed, frames));
}

Result<std::vector<Clip>> match_timing_all(const Clip& lead, const std::vector<const Clip*>& others, bool loop,
                                           const std::vector<std::string>& names) {
  assert(others.size() == names.size());
  std::vector<Clip> out{lead};
  int frames = lead.num_frames;
  for (std::size_t i = 0; i < others.size(); ++i) {
    Result<std::pair<Clip, Clip>> timed = match_timing(lead, *others[i], loop, names[i]);
    if (!timed) return timed.status().error();
    frames = std::min(frames, timed.value().first.num_frames);
    out.push_back(std::move(timed.value().second));
  }
  for (Clip& c : out) c = fit_length(c, frames);
  return out;
}

}  // namespace decouple
