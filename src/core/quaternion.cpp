#include "core/quaternion.h"

#include "core/lane_math.h"

#include <algorithm>
#include <cmath>

namespace decouple {

template <>
const std::vector<const char*>& enum_names<Axis>() {
  static const std::vector<const char*> names = {"x", "y", "z"};
  return names;
}
namespace {

int index(Axis a) { return static_cast<int>(a); }

}  // namespace

std::array<EulerOrder, 6> EulerOrder::all() {
  using A = Axis;
  return {EulerOrder{{A::X, A::Y, A::Z}}, EulerOrder{{A::X, A::Z, A::Y}}, EulerOrder{{A::Y, A::X, A::Z}},
          EulerOrder{{A::Y, A::Z, A::X}}, EulerOrder{{A::Z, A::X, A::Y}}, EulerOrder{{A::Z, A::Y, A::X}}};
}

std::string EulerOrder::name() const {
  std::string s;
  for (Axis a : axes) s += static_cast<char>('X' + index(a));
  return s;
}

bool EulerOrder::valid() const { return axes[0] != axes[1] && axes[1] != axes[2] && axes[0] != axes[2]; }

Quat quat_from_axis_angle(Axis axis, double radians) {
  const double h = 0.5 * radians;
  Quat q(std::cos(h), 0.0, 0.0, 0.0);
  q.vec()[index(axis)] = std::sin(h);
  return q;
}

Quat quat_from_euler(const Eigen::Vector3d& radians, const EulerOrder& order) {
  return quat_from_axis_angle(order.axes[0], radians[0]) * quat_from_axis_angle(order.axes[1], radians[1]) *
         quat_from_axis_angle(order.axes[2], radians[2]);
}

namespace {

// euler_from_quats on blocks of N rotations (each lane's arithmetic is the same whatever N).
template <int kBlock>
void euler_blocks(const Quat* q, const EulerOrder* orders, int count, const Eigen::Vector3d* previous, Eigen::Vector3d* out) {
  // Tait-Bryan decomposition of R = R_i(a) R_j(b) R_k(c) for distinct axes i, j, k. With
  // s = +1 for the cyclic orders (XYZ, YZX, ZXY) and -1 otherwise:
  //   sin b = s R[i][k],  a = atan2(-s R[j][k], R[k][k]),  c = atan2(-s R[i][j], R[i][i]).
  // b uses atan2 with cos b = |(R[i][i], R[i][j])| rather than asin, which loses precision
  // near +-90 degrees. The matrix entries are gathered per rotation, then every angle of a block
  // is computed at once (core/lane_math.h).
  using L = Lanes<kBlock>;
  for (int at = 0; at < count; at += kBlock) {
    const int n = std::min(kBlock, count - at);
    // Spare lanes hold the identity, so that no lane divides zero by zero.
    L sin_b = L::Zero(), rii = L::Ones(), rij = L::Zero(), rjk = L::Zero(), rkk = L::Ones(), rkj = L::Zero(), rjj = L::Ones();
    for (int m = 0; m < n; ++m) {
      const Eigen::Matrix3d r = q[at + m].normalized().toRotationMatrix();
      const EulerOrder& order = orders[at + m];
      const int i = index(order.axes[0]), j = index(order.axes[1]), k = index(order.axes[2]);
      const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
      sin_b[m] = s * r(i, k);
      rii[m] = r(i, i);
      rij[m] = -s * r(i, j);
      rjk[m] = -s * r(j, k);
      rkk[m] = r(k, k);
      rkj[m] = s * r(k, j);
      rjj[m] = r(j, j);
    }
    // |r| <= 1, so the plain root cannot overflow (hypot guards against that, at several times the cost).
    const L cos_b = (rii * rii + rij * rij).sqrt();
    // Gimbal lock: only a + c (or a - c) is defined; put it all in a.
    const auto lock = cos_b <= 1e-9;
    const L b = atan2_lanes(sin_b, cos_b);
    const L a = atan2_lanes(L(lock.select(rkj, rjk)), L(lock.select(rjj, rkk)));
    const L c = atan2_lanes(L(lock.select(L::Zero(), rij)), L(lock.select(L::Ones(), rii)));
    if (!previous) {
      for (int m = 0; m < n; ++m) out[at + m] = {a[m], b[m], c[m]};
      continue;
    }
    // The other solution of the same rotation is (a + pi, pi - b, c + pi); each is wrapped by
    // multiples of 2*pi to within pi of the previous angles, and the nearer of the two is taken.
    L pa = L::Zero(), pb = L::Zero(), pc = L::Zero();
    for (int m = 0; m < n; ++m) {
      pa[m] = previous[at + m][0];
      pb[m] = previous[at + m][1];
      pc[m] = previous[at + m][2];
    }
    // rint rounds to nearest (a single instruction, where round is a library call; they differ
    // only exactly halfway, pi away, where either turn is as near).
    auto wrap = [](const L& angle, const L& reference) -> L { return angle + 2.0 * kPi * ((reference - angle) * (0.5 / kPi)).rint(); };
    const L a0 = wrap(a, pa), b0 = wrap(b, pb), c0 = wrap(c, pc);
    const L a1 = wrap(L(a + kPi), pa), b1 = wrap(L(kPi - b), pb), c1 = wrap(L(c + kPi), pc);
    const auto other = ((a1 - pa).abs() + (b1 - pb).abs() + (c1 - pc).abs()) < ((a0 - pa).abs() + (b0 - pb).abs() + (c0 - pc).abs());
    const L ea = other.select(a1, a0), eb = other.select(b1, b0), ec = other.select(c1, c0);
    for (int m = 0; m < n; ++m) out[at + m] = {ea[m], eb[m], ec[m]};
  }
}

}  // namespace

void euler_from_quats(const Quat* q, const EulerOrder* orders, int count, const Eigen::Vector3d* previous, Eigen::Vector3d* out) {
  // A whole skeleton (~30 joints) in one block of 32 keeps four vectors of independent work in
  // flight at each step of the polynomials; a single rotation needs no more than 8 lanes.
  if (count <= 8)
    euler_blocks<8>(q, orders, count, previous, out);
  else
    euler_blocks<32>(q, orders, count, previous, out);
}

Eigen::Vector3d euler_from_quat(const Quat& q, const EulerOrder& order) {
  Eigen::Vector3d e;
  euler_from_quats(&q, &order, 1, nullptr, &e);
  return e;
}

Eigen::Vector3d euler_from_quat_near(const Quat& q, const EulerOrder& order, const Eigen::Vector3d& previous) {
  Eigen::Vector3d e;
  euler_from_quats(&q, &order, 1, &previous, &e);
  return e;
}

Quat canonical(const Quat& q) {
  bool flip = q.w() < 0.0;
  if (q.w() == 0.0) {
    for (int n = 0; n < 3; ++n) {
      if (q.vec()[n] != 0.0) {
        flip = q.vec()[n] < 0.0;
        break;
      }
    }
  }
  return flip ? Quat(-q.coeffs()) : q;
}

void make_continuous(Quat* data, std::size_t count, std::size_t stride) {
  for (std::size_t n = 1; n < count; ++n) {
    const Quat& prev = data[(n - 1) * stride];
    Quat& cur = data[n * stride];
    if (prev.dot(cur) < 0.0) cur.coeffs() = -cur.coeffs();
  }
}

Eigen::Vector3d quat_log(const Quat& q) {
  const Quat u = canonical(q.normalized());
  const double s = u.vec().norm();
  if (s < 1e-12) return u.vec();  // log ~ vec for tiny angles (first-order exact)
  const double half_angle = std::atan2(s, u.w());
  return u.vec() * (half_angle / s);
}

Quat quat_exp(const Eigen::Vector3d& v) {
  const double h = v.norm();
  if (h < 1e-12) return Quat(1.0, v.x(), v.y(), v.z()).normalized();
  const Eigen::Vector3d axis_sin = v * (std::sin(h) / h);
  return Quat(std::cos(h), axis_sin.x(), axis_sin.y(), axis_sin.z());
}

Quat quat_pow(const Quat& q, double t) { return quat_exp(t * quat_log(q)); }

Quat quat_mean(const Quat* q, const double* w, int count) {
  if (count <= 0) return Quat::Identity();
  int heaviest = 0;
  for (int i = 1; i < count; ++i)
    if (w[i] > w[heaviest]) heaviest = i;
  Quat m = q[heaviest];
  // Gauss-Newton on the tangent space at m: each step moves m by the weighted mean of the
  // logarithms; it contracts quadratically near the mean, so a handful of steps reach rounding.
  for (int step = 0; step < 32; ++step) {
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    for (int i = 0; i < count; ++i)
      if (w[i] != 0.0) v += w[i] * quat_log(m.conjugate() * q[i]);
    if (v.norm() < 1e-15) break;
    m = (m * quat_exp(v)).normalized();
  }
  return m;
}

double quat_angle(const Quat& q) { return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w())); }

double angle_between(const Quat& a, const Quat& b) { return quat_angle(a.conjugate() * b); }

Quat quat_slerp(const Quat& a, const Quat& b, double t) {
  Eigen::Vector4d bc = b.coeffs();
  if (a.dot(b) < 0.0) bc = -bc;  // shortest arc: q and -q are the same rotation
  // Angle between the 4-vectors from atan2 of chord lengths: accurate for tiny angles, where
  // acos(dot) loses half its digits (mocap frames at 120 Hz are often under a degree apart).
  const double theta = 2.0 * std::atan2((a.coeffs() - bc).norm(), (a.coeffs() + bc).norm());
  if (theta < 1e-9) {
    Eigen::Vector4d c = (1.0 - t) * a.coeffs() + t * bc;
    return Quat(c / c.norm());
  }
  const double sin_theta = std::sin(theta);
  const double wa = std::sin((1.0 - t) * theta) / sin_theta;
  const double wb = std::sin(t * theta) / sin_theta;
  return Quat(Eigen::Vector4d(wa * a.coeffs() + wb * bc));
}

Quat heading_of(const Quat& global, Axis up_axis, Axis forward_axis) {
  const Eigen::Vector3d up = Eigen::Vector3d::Unit(static_cast<int>(up_axis)),
                        forward = Eigen::Vector3d::Unit(static_cast<int>(forward_axis));
  Eigen::Vector3d facing = global * forward;
  facing -= facing.dot(up) * up;
  if (facing.norm() < 1e-6) return Quat::Identity();
  return quat_from_axis_angle(up_axis, std::atan2(forward.cross(facing).dot(up), forward.dot(facing)));
}

}  // namespace decouple
