#include "runtime/actor_constants.h"

#include "core/text.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace decouple {

void actor_at(const ActorConstants& actor, const float* features, double* weights, Quat* out) noexcept {
  const std::size_t joints = actor.offset.size();
  const ActorMotion& m = actor.motion;
  if (m.empty()) {
    std::copy(actor.offset.begin(), actor.offset.end(), out);
    return;
  }
  const std::size_t takes = m.offset.size();
  // Squared distances in standard deviations, shifted by the smallest so that the nearest take
  // weighs exp(0) = 1 however far the frame is from them all (a weight sum that cannot underflow).
  double nearest = std::numeric_limits<double>::infinity();
  for (std::size_t t = 0; t < takes; ++t) {
    double d2 = 0.0;
    for (std::size_t k = 0; k < m.columns.size(); ++k) {
      const double d = (static_cast<double>(features[m.columns[k]]) - m.centre[t][k]) / m.scale[k];
      d2 += d * d;
    }
    weights[t] = d2;
    nearest = std::min(nearest, d2);
  }
  for (std::size_t t = 0; t < takes; ++t) weights[t] = std::exp(-0.5 * (weights[t] - nearest) / (kActorMotionWidth * kActorMotionWidth));
  for (std::size_t j = 0; j < joints; ++j) {
    const Eigen::Vector4d reference = actor.offset[j].coeffs();
    Eigen::Vector4d sum = Eigen::Vector4d::Zero();
    for (std::size_t t = 0; t < takes; ++t) {
      const Eigen::Vector4d c = m.offset[t][j].coeffs();
      sum += weights[t] * (c.dot(reference) < 0 ? -c : c);
    }
    const double n = sum.norm();
    out[j] = actor.offset[j];
    if (n > 1e-12) out[j].coeffs() = sum / n;
  }
}

namespace {

// The takes' speeds listed ("0.70, 1.92") when `speed` is unlike every one of them, else "".
std::string unlike_every(const std::vector<double>& take_speeds, double speed) {
  std::string takes;
  for (const double s : take_speeds) {
    const double slower = std::min(s, speed), faster = std::max(s, speed);
    if (faster - slower <= kUnlikeSpeedMargin || faster <= kUnlikeSpeedRatio * slower) return "";
    takes += (takes.empty() ? "" : ", ") + fixed_text(s, 2);
  }
  return takes;
}

}  // namespace

std::string unlike_every_take(const ActorConstants& actor, double speed, const std::string& clip) {
  if (actor.empty()) return "";
  const std::string takes = unlike_every(actor.take_speeds, speed);
  if (takes.empty()) return "";
  return clip + " moves at " + fixed_text(speed, 2) + " actor heights a second, unlike every take the actor was calibrated on (" + takes +
         "): a person's constant carries within a kind of motion, not across kinds; calibrate on a take like this one too";
}

std::string unlike_every_adaptation_take(const std::vector<double>& take_speeds, double speed, const std::string& clip) {
  const std::string takes = unlike_every(take_speeds, speed);
  if (takes.empty()) return "";
  return clip + " moves at " + fixed_text(speed, 2) + " actor heights a second, unlike every take the model was adapted to (" + takes +
         "): a person's model carries within a kind of motion, not across kinds (on such clips it splits worse than the model "
         "it was adapted from); adapt on a take like this one too";
}

std::vector<Quat> actor_per_frame(const ActorConstants& actor, const std::vector<float>& features, int frames, int dimension) {
  const std::size_t joints = actor.offset.size();
  std::vector<Quat> out(static_cast<std::size_t>(frames) * joints);
  std::vector<double> weights(std::max<std::size_t>(1, actor.motion.offset.size()));
  for (int f = 0; f < frames; ++f)
    actor_at(actor, features.data() + static_cast<std::size_t>(f) * dimension, weights.data(), out.data() + f * joints);
  return out;
}

}  // namespace decouple
