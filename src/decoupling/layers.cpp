#include "decoupling/layers.h"

#include <algorithm>
#include <cmath>

namespace decouple {
namespace {

std::vector<char> global_mask(int joints, const std::vector<int>& global_joints) {
  std::vector<char> mask(joints, 0);
  for (int j : global_joints) mask[j] = 1;
  return mask;
}

// Eased 0 -> 1 over [start, end] seconds (a step at `end` when the window is empty).
double ramp(double t, double start, double end) {
  if (end <= start) return t >= end ? 1.0 : 0.0;
  const double x = std::clamp((t - start) / (end - start), 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

}  // namespace

double ActivityFilter::activity(double angle) const {
  const double base = std::max(0.0, std::tanh(angle) * gain);
  if (base >= 1.0) return 1.0;  // saturated (any positive exponent)
  // Whole exponents (the default 4) by multiplication: pow is the costliest call of a live frame.
  if (exponent == std::floor(exponent) && exponent <= 16.0) {
    double a = 1.0;
    for (int i = 0; i < static_cast<int>(exponent); ++i) a *= base;
    return a;
  }
  return std::pow(base, exponent);
}

JointLayers split_joint(const Quat& original, const Quat& predicted, const ActivityFilter& filter) {
  JointLayers out;
  const Quat e = canonical(original * predicted.conjugate());
  const double s = e.vec().norm();
  const double angle = 2.0 * std::atan2(s, e.w());  // in [0, pi] on the canonical hemisphere
  out.activity = filter.activity(angle);
  if (out.activity == 1.0 || s < 1e-15) {  // E* = E
    out.expression = e;
  } else {
    // E^A: the same axis, A times the angle (quat_pow without its second atan2).
    const double half = 0.5 * out.activity * angle;
    const Eigen::Vector3d v = e.vec() * (std::sin(half) / s);
    out.expression = Quat(std::cos(half), v.x(), v.y(), v.z());
  }
  out.mechanics = out.expression.conjugate() * original;  // so that E* * B' = O to rounding
  return out;
}

ClipLayers split_clip(const Clip& o, const std::vector<Quat>& predicted, const std::vector<int>& global_joints,
                      const ActivityFilter& filter) {
  ClipLayers l{o, o, o, std::vector<float>(o.rotations.size(), 0.0f), global_joints};
  const int joints = o.num_joints();
  const std::vector<char> global = global_mask(joints, global_joints);
  for (int f = 0; f < o.num_frames; ++f)
    for (int j = 0; j < joints; ++j) {
      if (global[j]) continue;  // O in every layer
      const std::size_t i = static_cast<std::size_t>(f) * joints + j;
      const JointLayers s = split_joint(o.rotation(f, j), predicted[i], filter);
      l.mechanics.rotation(f, j) = s.mechanics;
      l.expression.rotation(f, j) = s.expression;
      l.network.rotation(f, j) = quat_normalize(predicted[i]);
      l.activity[i] = static_cast<float>(s.activity);
    }
  return l;
}

Clip modulate(const ClipLayers& l, double gain) {
  Clip out = l.mechanics;
  const int joints = out.num_joints();
  const std::vector<char> global = global_mask(joints, l.global_joints);
  for (int f = 0; f < out.num_frames; ++f)
    for (int j = 0; j < joints; ++j)
      if (!global[j]) out.rotation(f, j) = (quat_pow(l.expression.rotation(f, j), gain) * l.mechanics.rotation(f, j)).normalized();
  return out;
}

Clip mix(const ClipLayers& mechanics, const ClipLayers& expression) {
  Clip out = mechanics.mechanics;
  const int joints = out.num_joints();
  const std::vector<char> global = global_mask(joints, mechanics.global_joints);
  for (int f = 0; f < out.num_frames; ++f)
    for (int j = 0; j < joints; ++j)
      if (!global[j])
        out.rotation(f, j) = (expression.expression.rotation(f, j) * mechanics.mechanics.rotation(f, j)).normalized();
  return out;
}

Clip blend(const ClipLayers& a, const ClipLayers& b, double m0, double m1, double e0, double e1, bool naive) {
  Clip out = a.mechanics;
  const int joints = out.num_joints();
  const std::vector<char> global = global_mask(joints, a.global_joints);
  for (int f = 0; f < out.num_frames; ++f) {
    const double t = f * out.frame_time;
    const double wm = ramp(t, m0, m1), we = ramp(t, e0, e1);
    for (int j = 0; j < joints; ++j) {
      const Quat oa = (a.expression.rotation(f, j) * a.mechanics.rotation(f, j)).normalized();
      const Quat ob = (b.expression.rotation(f, j) * b.mechanics.rotation(f, j)).normalized();
      const Quat whole = quat_slerp(oa, ob, wm);  // the naive blend
      if (global[j] || naive) {
        out.rotation(f, j) = whole;
      } else {
        // The naive blend over the mechanics window, with the expression layer's transition moved
        // to its own window: E*(we) * E*(wm)^-1 * naive. Equal windows give the naive blend exactly;
        // mechanics done and expression not yet gives E*_a * B'_b, and the reverse E*_b * B'_a.
        const Quat e_own = quat_slerp(a.expression.rotation(f, j), b.expression.rotation(f, j), we);
        const Quat e_mech = quat_slerp(a.expression.rotation(f, j), b.expression.rotation(f, j), wm);
        out.rotation(f, j) = (e_own * e_mech.conjugate() * whole).normalized();
      }
      if (out.translation_slot[j] >= 0)
        out.set_local_translation(f, j, (1.0 - wm) * a.mechanics.local_translation(f, j) + wm * b.mechanics.local_translation(f, j));
    }
  }
  return out;
}

}  // namespace decouple
