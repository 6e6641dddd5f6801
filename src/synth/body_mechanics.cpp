#include "synth/body_mechanics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace decouple::synth {
namespace {

constexpr double kGravity = 981.0;  // cm/s^2
// Motion is generated this many seconds before and after the clip and cropped, so that the first
// and last frames are mid-motion (every swing has a take-off and a landing).
constexpr double kMargin = 2.0;

Quat rx(double a) { return quat_from_axis_angle(Axis::X, a); }
Quat ry(double a) { return quat_from_axis_angle(Axis::Y, a); }
Quat rz(double a) { return quat_from_axis_angle(Axis::Z, a); }

double clamp01(double x) { return std::min(1.0, std::max(0.0, x)); }
double smoothstep(double x) {
  x = clamp01(x);
  return x * x * (3.0 - 2.0 * x);
}
double frac(double x) { return x - std::floor(x); }

// Facing direction and the actor's left for heading `yaw` (rest pose faces +Z, left is +X).
Eigen::Vector3d forward_of(double yaw) { return {std::sin(yaw), 0.0, std::cos(yaw)}; }
Eigen::Vector3d left_of(double yaw) { return {std::cos(yaw), 0.0, -std::sin(yaw)}; }

// The rotation taking the frame (rest_dir, rest_ref) to (dir, ref): dir exactly, ref as nearly
// as orthogonality allows. Used to aim bones with a controlled twist.
Quat aim(const Eigen::Vector3d& rest_dir, const Eigen::Vector3d& rest_ref, const Eigen::Vector3d& dir, const Eigen::Vector3d& ref) {
  auto frame = [](const Eigen::Vector3d& d, const Eigen::Vector3d& r) {
    const Eigen::Vector3d e1 = d.normalized();
    Eigen::Vector3d e2 = r - r.dot(e1) * e1;
    if (e2.norm() < 1e-9) e2 = e1.unitOrthogonal();
    e2.normalize();
    Eigen::Matrix3d m;
    m.col(0) = e1;
    m.col(1) = e2;
    m.col(2) = e1.cross(e2);
    return m;
  };
  const Eigen::Matrix3d r = frame(dir, ref) * frame(rest_dir, rest_ref).transpose();
  return Quat(r).normalized();
}

// Piecewise timeline of a scalar: value eases (smoothstep) from one key to the next.
struct Timeline {
  std::vector<double> t, v;
  void key(double time, double value) {
    t.push_back(time);
    v.push_back(value);
  }
  double at(double time) const {
    if (t.empty()) return 0.0;
    if (time <= t.front()) return v.front();
    for (std::size_t i = 1; i < t.size(); ++i)
      if (time < t[i]) return v[i - 1] + (v[i] - v[i - 1]) * smoothstep((time - t[i - 1]) / (t[i] - t[i - 1]));
    return v.back();
  }
};

// What a program asks of the body, frame by frame over the extended timeline.
struct Commands {
  std::vector<double> v_fwd, v_lat, yaw_rate;  // m/s, m/s, rad/s in the heading frame
  std::vector<double> crouch;                  // hips lowered, fraction of leg length
  std::vector<double> lift;                    // hips raised above standing (jump flight), cm
  std::vector<double> heel;                    // heel lift as foot pitch, radians (tiptoe)
  std::vector<double> sway;                    // lateral weight shift, cm
  std::vector<double> arm_pump;                // jump/squat arm action, -1 (back) .. 1 (forward)
  std::vector<std::uint8_t> flight;            // both feet off the ground
  bool gait = false;                           // feet step with the gait phase
  bool running = false;
  double stance_width = 1.0;  // multiplies the normal half stance width
};

// The extended timeline the commands are made over: n frames dt apart from t0 (negative: the
// margin before the clip).
struct Timing {
  int n;
  double dt, t0;
  double time(int i) const { return t0 + i * dt; }
};

void idle_commands(Commands& c, const Params& p, const Timing& tm, double phase) {
  const double amp = p.get("sway_cm", 4.0), period = p.get("sway_period", 4.0);
  for (int i = 0; i < tm.n; ++i) {
    c.sway[i] = amp * std::sin(2 * kPi * tm.time(i) / period + phase);
    c.crouch[i] = 0.01 + 0.01 * std::sin(2 * kPi * tm.time(i) / (1.7 * period) + 2 * phase);
  }
}

// Walk, run, backward, side steps and turns: a steady gait with slow variations.
void locomotion_commands(Commands& c, MechanicsProgram program, const Params& p, const Timing& tm, double phase) {
  c.gait = true;
  c.running = program == MechanicsProgram::Run;
  const double speed = p.get("speed", 1.2);
  const double wander = p.get("wander_deg_s", 0.0) * kRadiansPerDegree;
  const double turn = p.get("turn_rate_deg_s", 0.0) * kRadiansPerDegree;
  const double alternate = p.get("alternate", 0.0);
  const double segment = p.get("segment_s", 4.0);
  if (program == MechanicsProgram::SideStep) c.stance_width = 2.0;
  for (int i = 0; i < tm.n; ++i) {
    const double t = tm.time(i);
    const double variation = 1.0 + 0.05 * std::sin(2 * kPi * t / 7.0 + phase);
    if (program == MechanicsProgram::SideStep) {
      // Side steps one way, a pause, then the other way (a speed through zero, eased).
      c.v_lat[i] = speed * std::max(-1.0, std::min(1.0, 1.6 * std::sin(2 * kPi * t / (2 * segment) + phase)));
    } else {
      c.v_fwd[i] = (program == MechanicsProgram::Backward ? -speed : speed) * variation;
    }
    c.yaw_rate[i] = wander * std::sin(2 * kPi * t / 9.0 + phase);
    if (program == MechanicsProgram::Turn) c.yaw_rate[i] += alternate > 0.5 ? turn * std::sin(2 * kPi * t / (2 * segment) + phase) : turn;
  }
}

void start_stop_commands(Commands& c, const Params& p, const Timing& tm, Rng& rng) {
  c.gait = true;
  Timeline speed;
  double t = tm.t0;
  speed.key(t, 0.0);
  while (t < tm.t0 + tm.n * tm.dt) {
    const double idle = rng.uniform(1.0, 2.0), ramp = rng.uniform(0.8, 1.2), hold = rng.uniform(2.0, 4.0);
    const double v = rng.uniform(p.get("speed_min", 0.8), p.get("speed_max", 1.6));
    speed.key(t + idle, 0.0);
    speed.key(t + idle + ramp, v);
    speed.key(t + idle + ramp + hold, v);
    speed.key(t + idle + 2 * ramp + hold, 0.0);
    t += idle + 2 * ramp + hold;
  }
  for (int i = 0; i < tm.n; ++i) c.v_fwd[i] = speed.at(tm.time(i));
}

// Stand, crouch, push off, ballistic flight, absorb the landing, recover; repeated. `leg_cm`
// converts crouch fractions to centimetres, which the jump mixes.
void jump_commands(Commands& c, const Params& p, const Timing& tm, double leg_cm, Rng& rng) {
  const double depth = p.get("crouch", 0.22), distance = p.get("distance_m", 0.3);
  const double flight = p.get("flight_s", 0.4);
  const double v_up = 0.5 * kGravity * flight;  // cm/s at take-off and landing
  const double push = 0.18, absorb = 0.25, recover = 0.6, crouch_time = 0.4;
  double t = tm.t0;
  while (t < tm.t0 + tm.n * tm.dt) {
    const double stand = rng.uniform(1.0, 1.6);
    const double c0 = t + stand, c1 = c0 + crouch_time, takeoff = c1 + push, land = takeoff + flight, a1 = land + absorb, r1 = a1 + recover;
    // Arms: back during the crouch, forward and up through push-off into the flight, down
    // again after landing (slow enough to stay under 15 degrees a frame at 60 Hz).
    Timeline pump;
    pump.key(c0, 0.0);
    pump.key(c1 - 0.05, -1.0);
    pump.key(takeoff + 0.15, 1.0);
    pump.key(land, 1.0);
    pump.key(a1 + 0.3, 0.0);
    for (int i = 0; i < tm.n; ++i) {
      const double ti = tm.time(i);
      if (ti < t || ti >= r1) continue;
      c.arm_pump[i] = pump.at(ti);
      if (ti >= c0 && ti < c1) {
        c.crouch[i] = depth * smoothstep((ti - c0) / crouch_time);
      } else if (ti >= c1 && ti < takeoff) {
        // Cubic Hermite from (-depth, rest) to (0, v_up): the hips leave the ground at the
        // flight's take-off speed, so the vertical velocity has no jump.
        const double u = (ti - c1) / push;
        const double h00 = 2 * u * u * u - 3 * u * u + 1, h11 = u * u * u - u * u;
        const double y = -depth * leg_cm * h00 + v_up * push * h11;  // cm relative to standing
        c.crouch[i] = std::max(0.0, -y / leg_cm);
        c.lift[i] = std::max(0.0, y);
        c.v_fwd[i] = distance / (flight + push + absorb) * smoothstep(u);
      } else if (ti >= takeoff && ti < land) {
        const double s = ti - takeoff;
        c.lift[i] = v_up * s - 0.5 * kGravity * s * s;
        c.flight[i] = 1;
        c.v_fwd[i] = distance / (flight + push + absorb);
      } else if (ti >= land && ti < a1) {
        const double u = (ti - land) / absorb;
        const double h01 = -2 * u * u * u + 3 * u * u, h10 = u * u * u - 2 * u * u + u;
        const double y = -0.6 * depth * leg_cm * h01 - v_up * absorb * h10;
        c.crouch[i] = std::max(0.0, -y / leg_cm);
        c.v_fwd[i] = distance / (flight + push + absorb) * (1.0 - smoothstep(u));
      } else if (ti >= a1 && ti < r1) {
        c.crouch[i] = 0.6 * depth * (1.0 - smoothstep((ti - a1) / recover));
      }
    }
    t = r1;
  }
}

void squat_commands(Commands& c, const Params& p, const Timing& tm, double phase) {
  const double depth = p.get("depth", 0.35), period = p.get("period_s", 3.0);
  for (int i = 0; i < tm.n; ++i) {
    const double s = 0.5 - 0.5 * std::cos(2 * kPi * tm.time(i) / period + phase);
    c.crouch[i] = depth * s;
    c.arm_pump[i] = s;  // arms forward for balance
  }
}

void tiptoe_commands(Commands& c, const Params& p, const Timing& tm, Rng& rng) {
  const double pitch = p.get("heel_deg", 30.0) * kRadiansPerDegree;
  const double walk = p.get("walk_speed", 0.0);
  Timeline heel;
  if (walk > 0.0) {
    c.gait = true;
    heel.key(tm.t0, pitch);
  } else {
    double t = tm.t0;
    heel.key(t, 0.0);
    while (t < tm.t0 + tm.n * tm.dt) {
      const double down = rng.uniform(1.0, 2.0), up = rng.uniform(1.5, 3.0), ramp = rng.uniform(0.3, 0.5);
      heel.key(t + down, 0.0);
      heel.key(t + down + ramp, pitch);
      heel.key(t + down + ramp + up, pitch);
      heel.key(t + down + 2 * ramp + up, 0.0);
      t += down + 2 * ramp + up;
    }
  }
  for (int i = 0; i < tm.n; ++i) {
    c.heel[i] = heel.at(tm.time(i));
    c.v_fwd[i] = walk;
  }
}

// What `program` asks of the body over n frames dt apart from t0. `leg_cm` converts crouch
// fractions to centimetres where a program mixes the two (jumps).
Commands make_commands(MechanicsProgram program, const Params& p, int n, double dt, double t0, double leg_cm, Rng& rng) {
  Commands c;
  for (auto* v : {&c.v_fwd, &c.v_lat, &c.yaw_rate, &c.crouch, &c.lift, &c.heel, &c.sway, &c.arm_pump}) v->assign(n, 0.0);
  c.flight.assign(n, 0);
  const Timing tm{n, dt, t0};
  const double phase = p.get("phase", 0.0);
  switch (program) {
    case MechanicsProgram::Idle:
      idle_commands(c, p, tm, phase);
      break;
    case MechanicsProgram::Walk:
    case MechanicsProgram::Run:
    case MechanicsProgram::Backward:
    case MechanicsProgram::SideStep:
    case MechanicsProgram::Turn:
      locomotion_commands(c, program, p, tm, phase);
      break;
    case MechanicsProgram::StartStop:
      start_stop_commands(c, p, tm, rng);
      break;
    case MechanicsProgram::Jump:
      jump_commands(c, p, tm, leg_cm, rng);
      break;
    case MechanicsProgram::Squat:
      squat_commands(c, p, tm, phase);
      break;
    case MechanicsProgram::Tiptoe:
      tiptoe_commands(c, p, tm, rng);
      break;
  }
  return c;
}

// Lengths and offsets of the actor that the posing needs, looked up once.
struct Body {
  const Skeleton* s;
  int hips, lowerback, spine, spine1, neck, neck1, head;
  int hipjoint[2], upleg[2], leg[2], foot[2], toe[2], shoulder[2], arm[2], forearm[2], hand[2];
  double thigh[2], shank[2];
  double height, leg_length, ankle_height, floor_clear, half_width;

  explicit Body(const Skeleton& sk) : s(&sk) {
    auto f = [&](const char* n) { return sk.find(n); };
    hips = f("Hips");
    lowerback = f("LowerBack");
    spine = f("Spine");
    spine1 = f("Spine1");
    neck = f("Neck");
    neck1 = f("Neck1");
    head = f("Head");
    const char* sides[2] = {"Left", "Right"};
    for (int k = 0; k < 2; ++k) {
      const std::string L = sides[k];
      hipjoint[k] = f(k == 0 ? "LHipJoint" : "RHipJoint");
      upleg[k] = f((L + "UpLeg").c_str());
      leg[k] = f((L + "Leg").c_str());
      foot[k] = f((L + "Foot").c_str());
      toe[k] = f((L + "ToeBase").c_str());
      shoulder[k] = f((L + "Shoulder").c_str());
      arm[k] = f((L + "Arm").c_str());
      forearm[k] = f((L + "ForeArm").c_str());
      hand[k] = f((L + "Hand").c_str());
      thigh[k] = sk.joints[leg[k]].offset.norm();
      shank[k] = sk.joints[foot[k]].offset.norm();
    }
    const Eigen::Vector3d& up = sk.joints[upleg[0]].offset;
    leg_length = thigh[0] + shank[0];
    ankle_height = -sk.joints[toe[0]].offset.y();
    height = -up.y() + leg_length + ankle_height + 0.42 * leg_length;  // rough stature, for scaling
    floor_clear = 0.012 * height;
    half_width = std::abs(up.x()) + 0.008 * height;
  }
  const Eigen::Vector3d& offset(int j) const { return s->joints[j].offset; }
};

// Per-foot trajectory: where the ball of the foot is and how the foot is turned.
struct FootPath {
  std::vector<Eigen::Vector3d> toe;  // ball of the foot (ToeBase joint), world cm
  std::vector<double> yaw, pitch;    // foot heading and pitch (positive lifts the heel)
  std::vector<double> toe_follow;    // 0: toes flat on the floor, 1: toes follow the foot
  std::vector<std::uint8_t> stance;
};

}  // namespace

const std::vector<MechanicsProgram>& all_mechanics_programs() {
  static const std::vector<MechanicsProgram> all = {
      MechanicsProgram::Idle,     MechanicsProgram::Walk,      MechanicsProgram::Run,  MechanicsProgram::Turn,  MechanicsProgram::Backward,
      MechanicsProgram::SideStep, MechanicsProgram::StartStop, MechanicsProgram::Jump, MechanicsProgram::Squat, MechanicsProgram::Tiptoe};
  return all;
}

std::string_view program_name(MechanicsProgram p) {
  static constexpr std::string_view names[] = {"idle",     "walk",      "run",  "turn",  "backward",
                                               "sidestep", "startstop", "jump", "squat", "tiptoe"};
  return names[static_cast<int>(p)];
}

double Params::get(std::string_view name, double fallback) const {
  for (const auto& [k, v] : values)
    if (k == name) return v;
  return fallback;
}

void Params::set(const std::string& name, double value) {
  for (auto& [k, v] : values)
    if (k == name) {
      v = value;
      return;
    }
  values.emplace_back(name, value);
}

std::string Params::describe() const {
  std::string out;
  for (const auto& [k, v] : values) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%s=%.4f", k.c_str(), v);
    out += (out.empty() ? "" : ";") + std::string(buf);
  }
  return out.empty() ? "-" : out;
}

Params random_params(MechanicsProgram program, Rng& rng) {
  Params p;
  p.set("heading_deg", rng.uniform(-180.0, 180.0));
  p.set("phase", rng.uniform(0.0, 2 * kPi));
  switch (program) {
    case MechanicsProgram::Idle:
      p.set("sway_cm", rng.uniform(2.0, 6.0));
      p.set("sway_period", rng.uniform(3.0, 6.0));
      break;
    case MechanicsProgram::Walk:
      p.set("speed", rng.uniform(0.3, 2.0));
      p.set("wander_deg_s", rng.uniform(0.0, 8.0));
      break;
    case MechanicsProgram::Run:
      p.set("speed", rng.uniform(2.2, 4.0));
      p.set("wander_deg_s", rng.uniform(0.0, 6.0));
      break;
    case MechanicsProgram::Turn:
      p.set("speed", rng.uniform(0.6, 1.6));
      p.set("turn_rate_deg_s", rng.sign() * rng.uniform(20.0, 60.0));
      p.set("alternate", rng.uniform() < 0.5 ? 1.0 : 0.0);
      p.set("segment_s", rng.uniform(3.0, 5.0));
      break;
    case MechanicsProgram::Backward:
      p.set("speed", rng.uniform(0.3, 1.0));
      p.set("wander_deg_s", rng.uniform(0.0, 5.0));
      break;
    case MechanicsProgram::SideStep:
      p.set("speed", rng.uniform(0.25, 0.5));
      p.set("segment_s", rng.uniform(2.5, 4.0));
      break;
    case MechanicsProgram::StartStop:
      p.set("speed_min", rng.uniform(0.6, 1.0));
      p.set("speed_max", rng.uniform(1.2, 1.8));
      break;
    case MechanicsProgram::Jump:
      p.set("crouch", rng.uniform(0.15, 0.3));
      p.set("flight_s", rng.uniform(0.3, 0.5));
      p.set("distance_m", rng.uniform() < 0.4 ? 0.0 : rng.uniform(0.2, 0.8));
      break;
    case MechanicsProgram::Squat:
      p.set("depth", rng.uniform(0.25, 0.45));
      p.set("period_s", rng.uniform(2.5, 4.0));
      break;
    case MechanicsProgram::Tiptoe:
      p.set("heel_deg", rng.uniform(25.0, 40.0));
      p.set("walk_speed", rng.uniform() < 0.5 ? 0.0 : rng.uniform(0.3, 0.6));
      break;
  }
  return p;
}

namespace {

// ---- the steps of generate_mechanics, each over the extended timeline of n frames ------------

// The root's path in the floor plane, its heading, the gait phase and each foot's stance.
struct RootPath {
  std::vector<Eigen::Vector3d> path;  // cm, y = 0
  std::vector<double> yaw, phase, speed, accel;
  std::vector<std::uint8_t> stance[2];
};

RootPath plan_path(const Commands& c, const Body& b, const Params& params, int n, double dt) {
  RootPath r;
  r.path.resize(n);
  r.yaw.resize(n);
  r.phase.resize(n);
  r.speed.resize(n);
  r.accel.resize(n);
  r.stance[0] = r.stance[1] = std::vector<std::uint8_t>(n, 1);
  double psi = params.get("heading_deg", 0.0) * kRadiansPerDegree;
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  double phi = 0.52;  // double support for walking duty factors
  if (c.running) phi = 0.1;
  for (int i = 0; i < n; ++i) {
    r.path[i] = p;
    r.yaw[i] = psi;
    const double s = std::hypot(c.v_fwd[i], c.v_lat[i]);
    r.speed[i] = s;
    // Steps per second: faster with speed, and slower for longer legs (step length scales with
    // leg length; 0.9 m is an average adult's).
    const double cadence = (c.running ? 2.5 + 0.15 * (s - 2.0) : 1.45 + 0.4 * std::min(s, 2.2)) * std::sqrt(90.0 / b.leg_length);
    const double duty = c.running ? 0.40 - 0.03 * (s - 2.0) : 0.64 - 0.04 * s;
    auto in_stance = [&](double ph, int k) { return frac(ph + 0.5 * k) < duty; };
    if (c.gait) {
      r.phase[i] = phi;
      for (int k = 0; k < 2; ++k) r.stance[k][i] = in_stance(phi, k) ? 1 : 0;
      // Step while moving; when stopping, finish the step until both feet are down.
      const bool double_support = in_stance(phi, 0) && in_stance(phi, 1);
      if (s > 0.05 || !double_support) phi += 0.5 * cadence * dt;
    }
    for (int k = 0; k < 2; ++k)
      if (c.flight[i]) r.stance[k][i] = 0;
    p += 100.0 * (c.v_fwd[i] * forward_of(psi) + c.v_lat[i] * left_of(psi)) * dt;
    psi += c.yaw_rate[i] * dt;
  }
  for (int i = 0; i < n; ++i) r.accel[i] = (c.v_fwd[std::min(n - 1, i + 1)] - c.v_fwd[std::max(0, i - 1)]) / (2 * dt);
  // Drop contact flickers the phase thresholds can make while the duty factor drifts.
  for (int k = 0; k < 2; ++k) {
    std::vector<std::uint8_t>& stance = r.stance[k];
    for (int i = 0; i < n;) {
      int j = i;
      while (j < n && stance[j] == stance[i]) ++j;
      const int len = j - i;
      if (i > 0 && j < n && len < (stance[i] ? 2 : 4))
        for (int q = i; q < j; ++q) stance[q] = !stance[q];
      i = j;
    }
  }
  return r;
}

// Foot `k` (0 left, 1 right): each stance interval plants the ball of the foot once; swings ease
// from one foothold to the next.
FootPath plan_foot(const Commands& c, const Body& b, const RootPath& r, int k, int n, double fps) {
  const double heel_off_max = (c.running ? 25.0 : 30.0) * kRadiansPerDegree;
  const double side = k == 0 ? 1.0 : -1.0;
  const std::vector<std::uint8_t>& stance = r.stance[k];
  FootPath fp;
  fp.toe.assign(n, Eigen::Vector3d::Zero());
  fp.yaw.assign(n, 0.0);
  fp.pitch.assign(n, 0.0);
  fp.toe_follow.assign(n, 0.0);
  fp.stance = stance;
  struct Hold {
    int a, b;
    Eigen::Vector3d toe;
    double yaw;
  };
  std::vector<Hold> holds;
  for (int i = 0; i < n;) {
    if (!stance[i]) {
      ++i;
      continue;
    }
    int j = i;
    while (j < n && stance[j]) ++j;
    const int m = (i + j - 1) / 2;  // under the hip at mid-stance
    const Eigen::Vector3d ankle = r.path[m] + side * c.stance_width * b.half_width * left_of(r.yaw[m]);
    Eigen::Vector3d toe = ankle + ry(r.yaw[m]) * b.offset(b.toe[k]);
    toe.y() = b.floor_clear;
    holds.push_back({i, j - 1, toe, r.yaw[m]});
    i = j;
  }
  for (std::size_t h = 0; h < holds.size(); ++h) {
    const Hold& H = holds[h];
    const bool swing_follows = H.b < n - 1;
    // Heel-off: the heel rises over the end of stance, pivoting on the ball of the foot.
    const int ramp = swing_follows ? std::max(1, std::min(static_cast<int>(0.45 * (H.b - H.a + 1)), static_cast<int>(0.3 * fps))) : 0;
    for (int i = H.a; i <= H.b; ++i) {
      fp.toe[i] = H.toe;
      fp.yaw[i] = H.yaw;
      const double heel_off = ramp > 0 ? heel_off_max * smoothstep((i - (H.b - ramp)) / static_cast<double>(ramp)) : 0.0;
      // The toes take the pitch at the ball of the foot: keep it within their ~50 degree range.
      fp.pitch[i] = std::min(c.heel[i] + (c.gait ? heel_off : 0.0), 50.0 * kRadiansPerDegree);
      fp.toe_follow[i] = 0.0;
    }
    // Swing to the next hold (or hold still at the ends of the extended timeline).
    const int e = H.b;
    const int s2 = h + 1 < holds.size() ? holds[h + 1].a : n;
    for (int i = e + 1; i < s2; ++i) {
      if (h + 1 >= holds.size()) {
        fp.toe[i] = H.toe;
        fp.yaw[i] = H.yaw;
        fp.pitch[i] = fp.pitch[e];
        continue;
      }
      const Hold& N = holds[h + 1];
      const double u = (i - e) / static_cast<double>(s2 - e);
      const double w = smoothstep(u);
      double dyaw = std::remainder(N.yaw - H.yaw, 2 * kPi);
      fp.toe[i] = (1 - w) * H.toe + w * N.toe;
      fp.yaw[i] = H.yaw + w * dyaw;
      const double step = (N.toe - H.toe).norm();
      // u^2 (1-u)^4, scaled to peak at 1 when u = 1/3: the foot leaves and meets the floor with
      // zero vertical speed (no velocity jump) and is highest early in the swing, when the knee
      // is most bent, as in human gait.
      const double bump = u * u * std::pow(1.0 - u, 4) / 0.0219479;
      const double clearance =
          c.flight[i] ? c.lift[i] + 0.05 * b.leg_length * bump : (0.04 * b.leg_length + 0.06 * std::min(step, 120.0)) * bump;
      fp.toe[i].y() += clearance;
      const double p_end = fp.pitch[e], p_next = c.heel[N.a];
      // The toe-down pitch of push-off fades through early swing; the toes lift before landing.
      fp.pitch[i] = (1 - u) * (1 - u) * p_end + u * p_next +
                    (c.flight[i] ? 0.0 : 10.0 * kRadiansPerDegree * std::sin(2 * kPi * u) * 4.0 * u * (1.0 - u));
      fp.toe_follow[i] = clamp01(std::min(u / 0.4, (1.0 - u) / 0.3));
    }
    if (h == 0)
      for (int i = 0; i < H.a; ++i) {
        fp.toe[i] = H.toe;
        fp.yaw[i] = H.yaw;
        fp.pitch[i] = fp.pitch[H.a];
      }
  }
  return fp;
}

// The pelvis: position, orientation and the trunk's lean, twist and roll; where the ankles go.
struct Pelvis {
  Eigen::Vector3d hip_offset[2];  // hip joint from the root, in the root's frame
  std::vector<Quat> rot;
  std::vector<Eigen::Vector3d> pos;
  std::vector<double> trunk_lean, twist, roll;
  std::vector<Eigen::Vector3d> ankle[2];
};

// The height the hips may reach each frame so both feet reach their targets is computed with the
// unsmoothed height; the smoothing is clamped to it again.
void smooth_height(Pelvis& pelvis, const std::vector<double>& limit, int n) {
  std::vector<double> h(n), out(n);
  for (int i = 0; i < n; ++i) h[i] = std::min(pelvis.pos[i].y(), limit[i]);
  for (int pass = 0; pass < 2; ++pass) {
    for (int i = 0; i < n; ++i) {
      double sum = 0.0;
      int cnt = 0;
      for (int q = std::max(0, i - 3); q <= std::min(n - 1, i + 3); ++q, ++cnt) sum += h[q];
      out[i] = std::min(sum / cnt, limit[i]);
    }
    h.swap(out);
  }
  for (int i = 0; i < n; ++i) pelvis.pos[i].y() = h[i];
}

Pelvis place_pelvis(const Commands& c, const Body& b, const RootPath& r, const FootPath (&feet)[2], int n) {
  Pelvis pv;
  pv.hip_offset[0] = b.offset(b.hipjoint[0]) + b.offset(b.upleg[0]);
  pv.hip_offset[1] = b.offset(b.hipjoint[1]) + b.offset(b.upleg[1]);
  const double reach = 0.99 * b.leg_length;
  pv.rot.resize(n);
  pv.pos.resize(n);
  pv.trunk_lean.resize(n);
  pv.twist.resize(n);
  pv.roll.resize(n);
  pv.ankle[0] = pv.ankle[1] = std::vector<Eigen::Vector3d>(n);
  std::vector<double> limit(n);
  for (int i = 0; i < n; ++i) {
    const double s = c.gait ? r.speed[i] : 0.0;
    const double phi = r.phase[i];
    const double walk_amp = std::min(s, 2.0) / 2.0;
    pv.twist[i] = c.gait ? -(3.0 + 3.0 * walk_amp) * kRadiansPerDegree * std::cos(2 * kPi * phi) * std::min(1.0, s / 0.3) : 0.0;
    const double duty = c.running ? 0.40 - 0.03 * (s - 2.0) : 0.64 - 0.04 * s;
    pv.roll[i] = c.gait ? 3.0 * kRadiansPerDegree * std::min(1.0, s) * std::cos(2 * kPi * (phi - duty / 2)) : 0.0;
    const double crouch_norm = c.crouch[i] / 0.45;
    pv.trunk_lean[i] = (2.0 + 2.5 * std::max(-1.0, std::min(c.v_fwd[i], 4.0))) * kRadiansPerDegree +
                       std::max(-8.0, std::min(8.0, 3.0 * r.accel[i])) * kRadiansPerDegree + 35.0 * kRadiansPerDegree * crouch_norm;
    const double pelvis_pitch = 3.0 * kRadiansPerDegree + 0.4 * pv.trunk_lean[i];
    pv.rot[i] = ry(r.yaw[i] + pv.twist[i]) * rx(pelvis_pitch) * rz(pv.roll[i]);

    for (int k = 0; k < 2; ++k) {
      const Quat foot_rot = ry(feet[k].yaw[i]) * rx(feet[k].pitch[i]);
      pv.ankle[k][i] = feet[k].toe[i] - foot_rot * b.offset(b.toe[k]);
    }
    // Lateral weight shift: towards the stance leg when walking, the program's sway when idle.
    const double sway = c.gait ? 0.012 * b.height / (1.0 + s) * std::cos(2 * kPi * (phi - duty / 2)) * std::min(1.0, s / 0.3) : c.sway[i];
    pv.pos[i] = r.path[i] + sway * left_of(r.yaw[i]);
    // Desired height: standing, minus crouch and gait bob, plus flight lift and the rise of
    // feet standing on their toes.
    double rise = 1e300;
    bool any_stance = false;
    for (int k = 0; k < 2; ++k)
      if (feet[k].stance[i]) {
        rise = std::min(rise, pv.ankle[k][i].y() - (b.floor_clear + b.ankle_height));
        any_stance = true;
      }
    if (!any_stance) rise = 0.0;
    const double bob = !c.gait     ? 0.0
                       : c.running ? 0.02 * b.height * std::cos(4 * kPi * (phi - duty / 2))
                                   : 0.006 * b.height * walk_amp * std::cos(4 * kPi * phi);
    pv.pos[i].y() =
        b.floor_clear + b.ankle_height + 0.995 * b.leg_length - pv.hip_offset[0].y() - c.crouch[i] * b.leg_length - bob + c.lift[i] + rise;
    // The highest the hips may be so that both feet reach their targets. Swing feet count too:
    // a landing foot then constrains the hips before it lands, so the limit never jumps.
    limit[i] = 1e300;
    for (int k = 0; k < 2; ++k) {
      if (c.flight[i]) continue;
      const Eigen::Vector3d h = pv.pos[i] + pv.rot[i] * pv.hip_offset[k];
      const double dx = h.x() - pv.ankle[k][i].x(), dz = h.z() - pv.ankle[k][i].z();
      const double d2 = std::max(0.0, reach * reach - dx * dx - dz * dz);
      limit[i] = std::min(limit[i], pv.ankle[k][i].y() + std::sqrt(d2) - (pv.rot[i] * pv.hip_offset[k]).y());
    }
  }
  smooth_height(pv, limit, n);
  return pv;
}

// Leg `k` of frame `f` (timeline index i) by two-bone IK to the planned ankle, then the foot and
// toes as planned.
void pose_leg(Clip& clip, int f, int i, int k, const Body& b, const Pelvis& pv, const FootPath& foot) {
  const double side = k == 0 ? 1.0 : -1.0;
  const Quat& G_root = pv.rot[i];
  // LHipJoint/RHipJoint never rotate (no degrees of freedom in CMU).
  const Eigen::Vector3d hip = pv.pos[i] + G_root * pv.hip_offset[k];
  const Eigen::Vector3d target = pv.ankle[k][i];
  const double a = b.thigh[k], l = b.shank[k];
  Eigen::Vector3d to = target - hip;
  const double d = std::min(std::max(to.norm(), std::abs(a - l) + 1e-3), (a + l) * (1.0 - 1e-6));
  const Eigen::Vector3d u = to.normalized();
  const Eigen::Vector3d hint = forward_of(foot.yaw[i]) + 0.15 * side * left_of(foot.yaw[i]);
  Eigen::Vector3d nrm = hint - hint.dot(u) * u;
  nrm.normalize();
  const double cos_alpha = std::max(-1.0, std::min(1.0, (a * a + d * d - l * l) / (2 * a * d)));
  const double alpha = std::acos(cos_alpha);
  const Eigen::Vector3d knee = hip + a * (std::cos(alpha) * u + std::sin(alpha) * nrm);
  const Eigen::Vector3d ankle_reached = hip + d * u;
  const Quat G_upleg = aim(b.offset(b.leg[k]), Eigen::Vector3d::UnitZ(), knee - hip, nrm);
  const Quat G_leg = aim(b.offset(b.foot[k]), Eigen::Vector3d::UnitZ(), ankle_reached - knee, nrm);
  const Quat G_foot = ry(foot.yaw[i]) * rx(foot.pitch[i]);
  const Quat G_toe = ry(foot.yaw[i]) * rx(foot.pitch[i] * foot.toe_follow[i]);
  clip.rotation(f, b.upleg[k]) = canonical(G_root.conjugate() * G_upleg);
  clip.rotation(f, b.leg[k]) = canonical(G_upleg.conjugate() * G_leg);
  clip.rotation(f, b.foot[k]) = canonical(G_leg.conjugate() * G_foot);
  clip.rotation(f, b.toe[k]) = canonical(G_foot.conjugate() * G_toe);
}

// Spine: lean forward with speed, acceleration and crouch; counter-rotate the pelvis twist. The
// head stays level and faces the heading.
void pose_spine_and_head(Clip& clip, int f, int i, const Body& b, const Pelvis& pv, const RootPath& r) {
  const double pelvis_pitch = 3.0 * kRadiansPerDegree + 0.4 * pv.trunk_lean[i];
  const double spine_lean = pv.trunk_lean[i] - pelvis_pitch;
  const double weights[3] = {0.4, 0.3, 0.3};
  const int chain[3] = {b.lowerback, b.spine, b.spine1};
  Quat G_spine1 = pv.rot[i];
  for (int q = 0; q < 3; ++q) {
    const Quat local = ry(-1.5 * pv.twist[i] * weights[q]) * rx(spine_lean * weights[q]) * rz(-0.8 * pv.roll[i] * weights[q]);
    clip.rotation(f, chain[q]) = local;
    G_spine1 = G_spine1 * local;
  }
  // Share the correction over neck, upper neck, head.
  const Quat correction = canonical(G_spine1.conjugate() * ry(r.yaw[i]));
  clip.rotation(f, b.neck) = quat_pow(correction, 0.3);
  clip.rotation(f, b.neck1) = quat_pow(correction, 0.3);
  clip.rotation(f, b.head) = quat_pow(correction, 0.4);
}

// Arms swing against the legs, wider and with more elbow bend as speed grows. Side steps barely
// swing the arms: the amplitude follows the forward speed.
void pose_arms(Clip& clip, int f, int i, const Body& b, const Commands& c, const RootPath& r) {
  const double s = c.gait ? r.speed[i] : 0.0;
  const double phi = r.phase[i];
  const double s_fwd = c.gait ? std::abs(c.v_fwd[i]) : 0.0;
  const double amp = (6.0 + 10.0 * std::min(s_fwd, 2.5)) * std::min(1.0, s_fwd / 0.3);
  for (int k = 0; k < 2; ++k) {
    const double side = k == 0 ? 1.0 : -1.0;
    double flex = 3.0 + amp * std::cos(2 * kPi * (phi - (k == 0 ? 0.5 : 0.0)));
    double elbow = c.running ? 75.0 + 5.0 * (s - 2.0) : 12.0 + 8.0 * std::min(s, 2.0);
    elbow += 0.3 * std::max(0.0, flex);
    const double pump = c.arm_pump[i];
    flex += pump >= 0 ? 80.0 * pump : 40.0 * pump;
    elbow += 15.0 * std::abs(pump);
    const double abduction = 8.0 + 3.0 * std::min(s, 3.0);
    clip.rotation(f, b.arm[k]) = rx(-flex * kRadiansPerDegree) * rz(-side * (90.0 - abduction) * kRadiansPerDegree);
    clip.rotation(f, b.forearm[k]) = ry(-side * elbow * kRadiansPerDegree);
    clip.rotation(f, b.hand[k]) = rz(-side * 5.0 * kRadiansPerDegree);
  }
}

}  // namespace

MechanicsClip generate_mechanics(const Skeleton& actor, MechanicsProgram program, const Params& params, double seconds, double fps,
                                 Rng& rng) {
  const Body b(actor);
  const double dt = 1.0 / fps;
  const int frames = std::max(1, static_cast<int>(std::lround(seconds * fps)));
  const int margin = static_cast<int>(std::lround(kMargin * fps));
  const int n = frames + 2 * margin;
  const Commands c = make_commands(program, params, n, dt, -margin * dt, b.leg_length, rng);
  const RootPath r = plan_path(c, b, params, n, dt);
  const FootPath feet[2] = {plan_foot(c, b, r, 0, n, fps), plan_foot(c, b, r, 1, n, fps)};
  const Pelvis pv = place_pelvis(c, b, r, feet, n);

  // The clip is the middle of the extended timeline, moved to the program's start point.
  MechanicsClip result;
  result.clip = Clip::make(actor, frames, dt);
  result.contact.assign(static_cast<std::size_t>(frames) * 2, 0);
  Clip& clip = result.clip;
  const Eigen::Vector3d start = Eigen::Vector3d(params.get("start_x_cm", 0.0), 0.0, params.get("start_z_cm", 0.0)) -
                                Eigen::Vector3d(r.path[margin].x(), 0.0, r.path[margin].z());
  for (int f = 0; f < frames; ++f) {
    const int i = f + margin;
    clip.rotation(f, b.hips) = pv.rot[i];
    clip.set_local_translation(f, b.hips, pv.pos[i] + start);
    for (int k = 0; k < 2; ++k) {
      result.contact[static_cast<std::size_t>(f) * 2 + k] = feet[k].stance[i];
      pose_leg(clip, f, i, k, b, pv, feet[k]);
    }
    pose_spine_and_head(clip, f, i, b, pv, r);
    pose_arms(clip, f, i, b, c, r);
  }
  return result;
}

}  // namespace decouple::synth
