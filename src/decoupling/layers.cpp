#include "decoupling/layers.h"

#include "core/lane_math.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>

namespace decouple {
namespace {

std::vector<char> global_mask(int joints, const std::vector<int>& global_joints) {
  std::vector<char> mask(joints, 0);
  for (int j : global_joints) mask[j] = 1;
  return mask;
}

// ---- the per-joint math, a block of joints at a time -----------------------------------------------
//
// A live frame splits ~30 joints, and with libm's atan2, tanh and sincos per joint those calls were
// most of the frame (2.3 us of 8); core/lane_math.h computes them over a whole block of joints.

using JointLanes = Lanes<kSplitBlock>;

}  // namespace

double blend_weight(double t, double start, double end) {
  if (end <= start) return t >= end ? 1.0 : 0.0;
  const double x = std::clamp((t - start) / (end - start), 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

Eigen::Array<double, kSplitBlock, 1> ActivityFilter::activities(const Eigen::Array<double, kSplitBlock, 1>& angle) const {
  // tanh(x) = (1 - e^-2x) / (1 + e^-2x) for x >= 0; its cancellation near 0 costs relative
  // accuracy only where A is below 1e-12.
  const JointLanes q = (-2.0 * angle.max(0.0)).exp();
  const JointLanes base = ((1.0 - q) / (1.0 + q) * gain).max(0.0);
  JointLanes a;
  if (exponent == std::floor(exponent) && exponent >= 0.0 && exponent <= 16.0) {
    a = JointLanes::Constant(1.0);  // whole exponents (the default 4) by multiplication
    for (int i = 0; i < static_cast<int>(exponent); ++i) a *= base;
  } else {
    a = base.pow(exponent);
  }
  return (base >= 1.0).select(JointLanes::Constant(1.0), a);  // saturated for any positive exponent
}

double ActivityFilter::activity(double angle) const { return activities(JointLanes::Constant(angle))[0]; }

Quat raw_residual(const Quat& original, const Quat& predicted) { return quat_normalize(original) * quat_normalize(predicted).conjugate(); }

void split_joints(const Quat* original, const Quat* predicted, int count, const ActivityFilter& filter, JointLayers* out,
                  const Quat* actor_inverse) noexcept {
  for (int at = 0; at < count; at += kSplitBlock) {
    const int n = std::min(kSplitBlock, count - at);
    // Spare lanes are identities on both sides: E = 1, angle 0.
    const QuatLanes<kSplitBlock> o = QuatLanes<kSplitBlock>::load(original + at, n);
    QuatLanes<kSplitBlock> raw = o * QuatLanes<kSplitBlock>::load(predicted + at, n).conjugate();
    if (actor_inverse) raw = QuatLanes<kSplitBlock>::load(actor_inverse + at, n) * raw;
    const QuatLanes<kSplitBlock> e = raw.canonical();
    const JointLanes s = (e.x * e.x + e.y * e.y + e.z * e.z).sqrt();
    const JointLanes angle = 2.0 * atan2_first_quadrant(s, e.w);  // in [0, pi] on the canonical hemisphere
    const JointLanes activity = filter.activities(angle);
    const JointLanes half = 0.5 * activity * angle;  // in [0, pi/2]
    // E* = E where A is 1 or E is the identity, else E^A: the same axis, A times the angle.
    const JointLanes sin_half = sin_first_quadrant(half), cos_half = cos_first_quadrant(half);
    JointLanes w, scale;  // E*'s w, and the factor of E's axis part (a lane loop: core/lane_math.h)
    for (int i = 0; i < kSplitBlock; ++i) {
      const bool whole = (activity[i] == 1.0) | (s[i] < 1e-15);
      w[i] = whole ? e.w[i] : cos_half[i];
      scale[i] = whole ? 1.0 : sin_half[i] / s[i];
    }
    const QuatLanes<kSplitBlock> partial{w, e.x * scale, e.y * scale, e.z * scale};
    const QuatLanes<kSplitBlock> mechanics = partial.conjugate() * o;  // so that E* * B' = O to rounding
    for (int i = 0; i < n; ++i) {
      JointLayers& l = out[at + i];
      l.activity = activity[i];
      l.expression = partial.at(i);
      l.mechanics = mechanics.at(i);
    }
  }
}

JointLayers split_joint(const Quat& original, const Quat& predicted, const ActivityFilter& filter) {
  JointLayers out;
  split_joints(&original, &predicted, 1, filter, &out);
  return out;
}

ClipLayers split_clip(const Clip& o, const std::vector<Quat>& predicted, const std::vector<int>& global_joints,
                      const ActivityFilter& filter, const std::vector<Quat>& actor, const std::vector<int>& posture_joints) {
  ClipLayers l{o, o, o, std::vector<float>(o.rotations.size(), 0.0f), global_joints};
  const int joints = o.num_joints();
  const std::vector<char> global = global_mask(joints, global_joints);
  std::vector<int> split;  // every joint but the global ones, which are O in every layer
  for (int j = 0; j < joints; ++j)
    if (!global[j]) split.push_back(j);
  const int n = static_cast<int>(split.size());
  const bool per_frame = !actor.empty() && actor.size() != static_cast<std::size_t>(joints);
  assert(actor.empty() || static_cast<int>(actor.size()) == joints || actor.size() == o.rotations.size());
  std::vector<Quat> originals(n), predictions(n), actor_inverse;
  if (!actor.empty() || !posture_joints.empty()) actor_inverse.assign(n, Quat::Identity());
  for (int k = 0; k < n && !actor.empty() && !per_frame; ++k) actor_inverse[k] = actor[split[k]].conjugate();
  std::vector<int> posture;  // entries of `split` whose constant is their running mean
  for (int k = 0; k < n; ++k)
    if (std::find(posture_joints.begin(), posture_joints.end(), split[k]) != posture_joints.end()) posture.push_back(k);
  std::vector<RunningRotationMean> means(posture.size());
  std::vector<JointLayers> layers(n);
  for (int f = 0; f < o.num_frames; ++f) {
    const std::size_t base = static_cast<std::size_t>(f) * joints;
    for (int k = 0; k < n; ++k) {
      originals[k] = o.rotations[base + split[k]];
      predictions[k] = predicted[base + split[k]];
      if (per_frame) actor_inverse[k] = actor[base + split[k]].conjugate();
    }
    for (std::size_t p = 0; p < posture.size(); ++p)
      actor_inverse[posture[p]] = means[p].push(raw_residual(originals[posture[p]], predictions[posture[p]])).conjugate();
    split_joints(originals.data(), predictions.data(), n, filter, layers.data(), actor_inverse.empty() ? nullptr : actor_inverse.data());
    for (int k = 0; k < n; ++k) {
      const std::size_t i = base + split[k];
      l.mechanics.rotations[i] = layers[k].mechanics;
      l.expression.rotations[i] = layers[k].expression;
      l.network.rotations[i] = quat_normalize(predicted[i]);
      l.activity[i] = static_cast<float>(layers[k].activity);
    }
  }
  return l;
}

std::vector<JointActivity> activity_summary(const ClipLayers& l) {
  const Clip& clip = l.mechanics;
  const std::size_t joints = static_cast<std::size_t>(clip.num_joints());
  ActivitySummary summary(clip.skeleton, l.global_joints);
  for (int f = 0; f < clip.num_frames; ++f) summary.add(&l.activity[f * joints], &l.expression.rotations[f * joints]);
  return summary.result();
}

ActivitySummary::ActivitySummary(const Skeleton& skeleton, const std::vector<int>& global_joints)
    : global_(global_mask(skeleton.size(), global_joints)), sum_(skeleton.size()), top_(skeleton.size()), angle_(skeleton.size()) {
  for (const Joint& j : skeleton.joints) names_.push_back(j.name);
}

void ActivitySummary::add(const float* activity, const Quat* expression) {
  for (std::size_t j = 0; j < names_.size(); ++j) {
    const double a = activity[j];
    sum_[j] += a;
    top_[j] = std::max(top_[j], a);
    // The root and hips carry O in the expression layer, not an expressive residual.
    if (!global_[j]) angle_[j] += quat_angle(expression[j]);
  }
  ++frames_;
}

std::vector<JointActivity> ActivitySummary::result() const {
  std::vector<JointActivity> out;
  const double n = std::max(1, frames_);
  for (std::size_t j = 0; j < names_.size(); ++j) out.push_back({names_[j], sum_[j] / n, top_[j], angle_[j] / n});
  return out;
}

Clip modulate(const ClipLayers& l, double gain) { return modulate(l, JointControl::all(l.mechanics.num_joints(), l.global_joints, gain)); }

Clip modulate(const ClipLayers& l, const JointControl& control) {
  Clip out = l.mechanics;
  const int joints = out.num_joints();
  const std::vector<char> global = global_mask(joints, l.global_joints);
  for (int f = 0; f < out.num_frames; ++f)
    for (int j = 0; j < joints; ++j) {
      if (global[j]) continue;
      const Quat& e = l.expression.rotation(f, j);
      out.rotation(f, j) = ((control.edited[j] ? quat_pow(e, control.gain[j]) : e) * l.mechanics.rotation(f, j)).normalized();
    }
  return out;
}

Clip mix(const ClipLayers& mechanics, const ClipLayers& expression) {
  return mix(mechanics, {{&expression, 1.0}}, JointControl::all(mechanics.mechanics.num_joints(), mechanics.global_joints));
}

Clip mix(const ClipLayers& mechanics, const std::vector<ExpressionSource>& expression, const JointControl& control) {
  Clip out = mechanics.mechanics;
  const int joints = out.num_joints();
  const std::vector<char> global = global_mask(joints, mechanics.global_joints);
  const int sources = static_cast<int>(expression.size());
  std::vector<Quat> e(sources);
  std::vector<double> weights(sources);
  for (int i = 0; i < sources; ++i) weights[i] = expression[i].weight;
  for (int f = 0; f < out.num_frames; ++f)
    for (int j = 0; j < joints; ++j) {
      if (global[j]) continue;
      const Quat& b = mechanics.mechanics.rotation(f, j);
      if (!control.edited[j]) {
        out.rotation(f, j) = (mechanics.expression.rotation(f, j) * b).normalized();
        continue;
      }
      Quat mean = expression[0].layers->expression.rotation(f, j);
      if (sources > 1) {
        for (int i = 0; i < sources; ++i) e[i] = expression[i].layers->expression.rotation(f, j);
        mean = quat_mean(e.data(), weights.data(), sources);
      }
      if (control.gain[j] != 1.0) mean = quat_pow(mean, control.gain[j]);
      out.rotation(f, j) = (mean * b).normalized();
    }
  return out;
}

Clip blend(const ClipLayers& a, const ClipLayers& b, double m0, double m1, double e0, double e1, bool naive) {
  Clip out = a.mechanics;
  const int joints = out.num_joints();
  const std::vector<char> global = global_mask(joints, a.global_joints);
  for (int f = 0; f < out.num_frames; ++f) {
    const double t = f * out.frame_time;
    const double wm = blend_weight(t, m0, m1), we = blend_weight(t, e0, e1);
    for (int j = 0; j < joints; ++j) {
      // O per joint; the root and hips are O in both layers (ClipLayers), so not E* B' there.
      const Quat oa = global[j] ? a.mechanics.rotation(f, j) : (a.expression.rotation(f, j) * a.mechanics.rotation(f, j)).normalized();
      const Quat ob = global[j] ? b.mechanics.rotation(f, j) : (b.expression.rotation(f, j) * b.mechanics.rotation(f, j)).normalized();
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
