#include "synth/gestures.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace decouple::synth {
namespace {

Quat rx(double deg) { return quat_from_axis_angle(Axis::X, deg * kRadiansPerDegree); }
Quat ry(double deg) { return quat_from_axis_angle(Axis::Y, deg * kRadiansPerDegree); }
Quat rz(double deg) { return quat_from_axis_angle(Axis::Z, deg * kRadiansPerDegree); }

double smoothstep(double x) {
  x = std::min(1.0, std::max(0.0, x));
  return x * x * (3.0 - 2.0 * x);
}

// Upper-arm rotation relative to the thorax on the CMU rest pose (bone along +-X): twist about the
// bone, then raise from hanging by `abduction` (0 hangs, 90 is straight out), then swing forward
// by `flexion`. Degrees; side +1 left, -1 right.
Quat arm_pose(int side, double flexion, double abduction, double twist) {
  return rx(-flexion) * rz(-side * (90.0 - abduction)) * rx(twist);
}
// Elbow flexion in degrees: the forearm bends towards the upper arm's local +Z.
Quat elbow(int side, double flexion) { return ry(-side * flexion); }

const char* arm_name(int side) { return side > 0 ? "LeftArm" : "RightArm"; }
const char* forearm_name(int side) { return side > 0 ? "LeftForeArm" : "RightForeArm"; }
const char* hand_name(int side) { return side > 0 ? "LeftHand" : "RightHand"; }
const char* clavicle_name(int side) { return side > 0 ? "LeftShoulder" : "RightShoulder"; }

// One joint's contribution at one instant: a target local rotation (override) or a rotation
// added in front of the current one (additive).
struct Part {
  std::string joint;
  Quat rotation;
  bool target;
};

// What gesture `g` does `tau` seconds after its start, before easing.
std::vector<Part> gesture_parts(const GestureEvent& g, double tau) {
  const double a = g.amplitude;
  const double osc = std::sin(2 * kPi * g.rate_hz * tau);
  const int s = g.side;
  std::vector<Part> parts;
  switch (g.kind) {
    case Gesture::Wave:
      // Upper arm out and a little up, twisted so the elbow bends upwards; the forearm sweeps
      // side to side in the frontal plane.
      parts.push_back({arm_name(s), arm_pose(s, 10.0, 100.0 + 10.0 * a, -90.0), true});
      parts.push_back({forearm_name(s), elbow(s, 85.0 + 22.0 * a * osc), true});
      parts.push_back({hand_name(s), rz(s * 10.0 * a * osc), false});
      break;
    case Gesture::Point:
      parts.push_back({arm_name(s), arm_pose(s, 80.0 * std::min(a, 1.1), 25.0 + 20.0 * a, 0.0), true});
      parts.push_back({forearm_name(s), elbow(s, 8.0), true});
      parts.push_back({"Head", ry(s * 18.0 * a), false});
      break;
    case Gesture::Nod:
      parts.push_back({"Neck1", rx(5.0 * a * osc), false});
      parts.push_back({"Head", rx(10.0 * a * osc), false});
      break;
    case Gesture::Shake:
      parts.push_back({"Neck1", ry(7.0 * a * osc), false});
      parts.push_back({"Head", ry(16.0 * a * osc), false});
      break;
    case Gesture::LookAround: {
      const double yaw = 45.0 * a * std::sin(2 * kPi * tau / std::max(1.0, g.duration - 2 * g.ease));
      const double pitch = 8.0 * a * std::sin(2 * kPi * 0.7 * tau);
      parts.push_back({"Neck", ry(0.4 * yaw) * rx(0.4 * pitch), false});
      parts.push_back({"Head", ry(0.6 * yaw) * rx(0.6 * pitch), false});
      break;
    }
    case Gesture::Shrug: {
      // Up quickly, hold, down: one bump over the gesture (the easing releases it).
      const double up = 16.0 * a;
      for (int side : {1, -1}) {
        parts.push_back({clavicle_name(side), rz(side * up), false});
        parts.push_back({forearm_name(side), elbow(side, 25.0 * a), false});
      }
      parts.push_back({"Head", rz(4.0 * a), false});
      break;
    }
    case Gesture::HandsOnHips:
      for (int side : {1, -1}) {
        parts.push_back({arm_name(side), arm_pose(side, -12.0, 38.0 + 6.0 * a, 70.0), true});
        parts.push_back({forearm_name(side), elbow(side, 95.0), true});
      }
      break;
    case Gesture::ArmsCrossed:
      for (int side : {1, -1}) {
        parts.push_back({arm_name(side), arm_pose(side, 40.0, 12.0, 65.0), true});
        parts.push_back({forearm_name(side), elbow(side, 115.0 + 5.0 * a), true});
      }
      break;
    case Gesture::Clap:
      for (int side : {1, -1}) {
        // Forearms forward and in; the upper arms open and close at the clapping rate.
        const double open = 0.5 - 0.5 * std::cos(2 * kPi * g.rate_hz * tau);
        parts.push_back({arm_name(side), arm_pose(side, 45.0, 12.0 + 18.0 * a * open, 55.0), true});
        parts.push_back({forearm_name(side), elbow(side, 70.0), true});
      }
      break;
    case Gesture::Conduct: {
      const double beat = std::cos(2 * kPi * g.rate_hz * tau);
      parts.push_back({arm_name(s), arm_pose(s, 55.0 + 12.0 * a * osc, 40.0 + 8.0 * a * beat, 20.0), true});
      parts.push_back({forearm_name(s), elbow(s, 65.0 + 15.0 * a * osc), true});
      parts.push_back({hand_name(s), rz(-s * 15.0 * a * beat), false});
      break;
    }
    case Gesture::Jab: {
      // Guard with both fists up; jabs alternate, each a quick extension and return.
      const double period = 1.0 / std::max(0.5, g.rate_hz);
      const int count = static_cast<int>(tau / period);
      const double u = tau / period - count;
      const double punch = u < 0.4 ? std::sin(kPi * u / 0.4) : 0.0;
      const int jab_side = (count % 2 == 0) ? s : -s;
      for (int side : {1, -1}) {
        const double p = side == jab_side ? punch * std::min(a, 1.2) : 0.0;
        parts.push_back({arm_name(side), arm_pose(side, 55.0 + 30.0 * p, 20.0 - 10.0 * p, 60.0 - 50.0 * p), true});
        parts.push_back({forearm_name(side), elbow(side, 120.0 - 105.0 * p), true});
      }
      parts.push_back({"Spine1", ry(-jab_side * 10.0 * punch), false});
      break;
    }
  }
  return parts;
}

}  // namespace

const std::vector<Gesture>& all_gestures() {
  static const std::vector<Gesture> all = {Gesture::Wave,       Gesture::Point,   Gesture::Nod,         Gesture::Shake,
                                           Gesture::LookAround, Gesture::Shrug,   Gesture::HandsOnHips, Gesture::ArmsCrossed,
                                           Gesture::Clap,       Gesture::Conduct, Gesture::Jab};
  return all;
}

std::string_view gesture_name(Gesture g) {
  static constexpr std::string_view names[] = {"wave",        "point",       "nod",  "shake",   "lookaround", "shrug",
                                               "handsonhips", "armscrossed", "clap", "conduct", "jab"};
  return names[static_cast<int>(g)];
}

std::string GestureEvent::describe() const {
  char buf[160];
  std::snprintf(buf, sizeof buf, "%s@%.2f+%.2fs(side=%c,amp=%.2f,rate=%.2f)", std::string(gesture_name(kind)).c_str(), start, duration,
                side > 0 ? 'L' : 'R', amplitude, rate_hz);
  return buf;
}

std::vector<std::string> gesture_joints(const GestureEvent& g) {
  std::vector<std::string> names;
  for (const Part& p : gesture_parts(g, 0.0)) names.push_back(p.joint);
  std::sort(names.begin(), names.end());
  names.erase(std::unique(names.begin(), names.end()), names.end());
  return names;
}

std::vector<GestureEvent> random_gestures(double seconds, Rng& rng) {
  std::vector<GestureEvent> events;
  const int wanted = 1 + rng.index(3);
  double t = rng.uniform(0.3, 1.5);
  for (int e = 0; e < wanted; ++e) {
    GestureEvent g;
    g.kind = all_gestures()[rng.index(static_cast<int>(all_gestures().size()))];
    g.start = t;
    g.duration = rng.uniform(2.0, 4.5);
    g.ease = rng.uniform(0.3, 0.6);
    g.amplitude = rng.uniform(0.7, 1.3);
    g.side = rng.uniform() < 0.5 ? 1 : -1;
    switch (g.kind) {
      case Gesture::Wave:
        g.rate_hz = rng.uniform(2.0, 3.0);
        break;
      case Gesture::Nod:
      case Gesture::Shake:
        g.rate_hz = rng.uniform(1.5, 2.5);
        break;
      case Gesture::Clap:
        g.rate_hz = rng.uniform(2.0, 3.0);
        break;
      case Gesture::Conduct:
        g.rate_hz = rng.uniform(1.2, 2.0);
        break;
      case Gesture::Jab:
        g.rate_hz = rng.uniform(1.2, 2.0);
        break;
      default:
        g.rate_hz = 0.0;
        break;
    }
    if (g.start + g.duration > seconds - 0.2) g.duration = seconds - 0.2 - g.start;
    if (g.duration < 2 * g.ease + 0.5) break;
    events.push_back(g);
    t = g.start + g.duration + rng.uniform(0.3, 1.5);
  }
  if (events.empty()) {  // a very short clip: one gesture over most of it
    GestureEvent g;
    g.kind = Gesture::Nod;
    g.start = 0.1 * seconds;
    g.duration = 0.8 * seconds;
    g.ease = std::min(0.3, 0.25 * g.duration);
    g.rate_hz = 2.0;
    events.push_back(g);
  }
  return events;
}

std::vector<Quat> expressive_layer(const Clip& b, const std::vector<GestureEvent>& events) {
  const int joints = b.num_joints();
  std::vector<Quat> e(static_cast<std::size_t>(b.num_frames) * joints, Quat::Identity());
  std::vector<Quat> o(joints);
  std::vector<char> touched(joints);
  for (int f = 0; f < b.num_frames; ++f) {
    const double t = f * b.frame_time;
    bool active = false;
    for (int j = 0; j < joints; ++j) o[j] = b.rotation(f, j);
    std::fill(touched.begin(), touched.end(), 0);
    for (const GestureEvent& g : events) {
      const double tau = t - g.start;
      if (tau <= 0.0 || tau >= g.duration) continue;
      const double w = smoothstep(tau / g.ease) * smoothstep((g.duration - tau) / g.ease);
      if (w <= 0.0) continue;
      active = true;
      for (const Part& p : gesture_parts(g, tau)) {
        const int j = b.skeleton.find(p.joint);
        if (j < 0) continue;
        // Target parts move the current rotation towards the target: (T * O^-1)^w * O reaches T
        // at full weight. Additive parts scale their rotation by the weight.
        const Quat delta = p.target ? quat_pow(p.rotation * o[j].conjugate(), w) : quat_pow(p.rotation, w);
        o[j] = delta * o[j];
        touched[j] = 1;
      }
    }
    if (!active) continue;
    // Joints no gesture touched keep E exactly identity (not a rounding residue).
    for (int j = 0; j < joints; ++j)
      if (touched[j]) e[static_cast<std::size_t>(f) * joints + j] = canonical(o[j] * b.rotation(f, j).conjugate());
  }
  return e;
}

}  // namespace decouple::synth
