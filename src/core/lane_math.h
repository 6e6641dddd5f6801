#pragma once
// atan2, sin and cos on blocks of doubles ("lanes"), for the per-joint math of hot loops.
//
// libm's atan2 and sincos are one long dependent chain per call, and a frame makes ~100 of them
// (the split's angles, a BVH line's Euler angles). On the ranges these loops need the functions are
// short polynomials, evaluated here over a whole block at once, so each step is independent vector
// arithmetic. Accuracy: within a few units in the last place of libm (tests compare them on dense
// grids); inputs are radians.
//
// Choices between two values per lane are written as plain loops over the lanes with `?:`, which
// GCC vectorizes into masked blends; Eigen 3.4's `select` on a comparison runs one lane at a time
// with branches, and it showed as most of the split's time in a profile.

#include "core/quaternion.h"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>

namespace decouple {

/// N doubles computed side by side.
template <int N>
using Lanes = Eigen::Array<double, N, 1>;

namespace lane_math {

// Taylor coefficients, highest power first for Horner: atan u = u * sum (-1)^k u^2k / (2k + 1) to
// u^41 (the first term left out, for |u| <= tan(pi/8), is below 0.4143^43 / 43 < 1e-18), and
// sin x = x * sum (-1)^k x^2k / (2k + 1)!, cos x = sum (-1)^k x^2k / (2k)! to x^21 and x^22 (for
// x in [0, pi/2] the first terms left out are below 1.3e-18).
template <int N, class Term>
constexpr std::array<double, N> coefficients(Term term) {
  std::array<double, N> c{};
  for (int k = 0; k < N; ++k) c[N - 1 - k] = term(k);
  return c;
}
constexpr double inverse_factorial(int n) { return n <= 1 ? 1.0 : inverse_factorial(n - 1) / n; }
constexpr auto kAtan = coefficients<21>([](int k) { return (k % 2 ? -1.0 : 1.0) / (2 * k + 1); });
constexpr auto kSin = coefficients<11>([](int k) { return (k % 2 ? -1.0 : 1.0) * inverse_factorial(2 * k + 1); });
constexpr auto kCos = coefficients<12>([](int k) { return (k % 2 ? -1.0 : 1.0) * inverse_factorial(2 * k); });
constexpr double kTanPi8 = 0.41421356237309504880;  // tan(pi/8) = sqrt(2) - 1

template <std::size_t K, int N>
Lanes<N> horner(const std::array<double, K>& c, const Lanes<N>& z) {
  Lanes<N> p = Lanes<N>::Constant(c[0]);
  for (std::size_t k = 1; k < K; ++k) p = p * z + c[k];
  return p;
}

}  // namespace lane_math

/// atan2(y, x) for y, x >= 0, not both 0: in [0, pi/2]. With a = min(y, x) and b = max(y, x),
/// atan(a / b) is reduced to |u| <= tan(pi/8) by atan(t) = pi/4 + atan((t - 1) / (t + 1)), as
/// u = (a - b) / (a + b) (one division, and fewer roundings than through t), then
/// atan2 = pi/2 - atan(a / b) where y is the larger.
template <int N>
Lanes<N> atan2_first_quadrant(const Lanes<N>& y, const Lanes<N>& x) {
  using namespace lane_math;
  Lanes<N> num, den, offset;
  for (int i = 0; i < N; ++i) {
    const double a = std::min(y[i], x[i]), b = std::max(y[i], x[i]);
    const bool far = a > kTanPi8 * b;
    num[i] = far ? a - b : a;
    den[i] = far ? a + b : b;
    offset[i] = far ? kPi / 4 : 0.0;
  }
  const Lanes<N> u = num / den;
  const Lanes<N> angle = u * horner(kAtan, Lanes<N>(u * u)) + offset;
  Lanes<N> out;
  for (int i = 0; i < N; ++i) out[i] = y[i] > x[i] ? kPi / 2 - angle[i] : angle[i];
  return out;
}

/// atan2(y, x) in every quadrant, in [-pi, pi], with libm's signs of zero: atan2(+-0, x) is +-0
/// for x > 0 or x = +0 and +-pi for x < 0 or x = -0. Finite inputs.
template <int N>
Lanes<N> atan2_lanes(const Lanes<N>& y, const Lanes<N>& x) {
  const Lanes<N> ay = y.abs(), ax = x.abs();
  // Both zero: atan2's 0 (then pi or the sign below), where the quotient would be 0/0.
  const auto zero = (ay == 0.0) && (ax == 0.0);
  const Lanes<N> safe_x = zero.select(Lanes<N>::Ones(), ax);
  const Lanes<N> a = zero.select(Lanes<N>::Zero(), atan2_first_quadrant(ay, safe_x));
  Lanes<N> out;
  for (int i = 0; i < N; ++i) {  // the sign bits, which Eigen's comparisons cannot see on zeros
    const double q = std::signbit(x[i]) ? kPi - a[i] : a[i];
    out[i] = std::copysign(q, y[i]);
  }
  return out;
}

/// sin x and cos x for x in [0, pi/2].
template <int N>
Lanes<N> sin_first_quadrant(const Lanes<N>& x) {
  return x * lane_math::horner(lane_math::kSin, Lanes<N>(x * x));
}
template <int N>
Lanes<N> cos_first_quadrant(const Lanes<N>& x) {
  return lane_math::horner(lane_math::kCos, Lanes<N>(x * x));
}

/// N quaternions side by side, each component in its own lanes, so that products and selections
/// over a block of joints are vector arithmetic.
template <int N>
struct QuatLanes {
  Lanes<N> w, x, y, z;

  /// `count` (at most N) quaternions from `q`; the spare lanes hold the identity.
  static QuatLanes load(const Quat* q, int count) {
    QuatLanes l{Lanes<N>::Ones(), Lanes<N>::Zero(), Lanes<N>::Zero(), Lanes<N>::Zero()};
    for (int i = 0; i < count; ++i) {
      l.w[i] = q[i].w();
      l.x[i] = q[i].x();
      l.y[i] = q[i].y();
      l.z[i] = q[i].z();
    }
    return l;
  }
  /// Lane i as a quaternion.
  Quat at(int i) const { return Quat(w[i], x[i], y[i], z[i]); }
  QuatLanes conjugate() const { return {w, -x, -y, -z}; }
  /// The same rotations on the hemisphere core/quaternion's canonical() picks (w > 0, or the first
  /// non-zero of x, y, z positive when w is 0), lane by lane equal to it.
  QuatLanes canonical() const {
    Lanes<N> sign;
    for (int i = 0; i < N; ++i) {
      const bool first_negative = (x[i] < 0.0) | ((x[i] == 0.0) & ((y[i] < 0.0) | ((y[i] == 0.0) & (z[i] < 0.0))));
      sign[i] = ((w[i] < 0.0) | ((w[i] == 0.0) & first_negative)) ? -1.0 : 1.0;
    }
    return {sign * w, sign * x, sign * y, sign * z};
  }
};

/// The Hamilton product a * b of each lane (core/quaternion.h: a after b).
template <int N>
QuatLanes<N> operator*(const QuatLanes<N>& a, const QuatLanes<N>& b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

/// sin and cos of half of `degrees` (any finite angle), for quaternions of BVH channels. The
/// half-angle is reduced by quarter turns in degrees, which is exact (the remainder of a multiple
/// of 90 needs no more bits than the angle), and only the remainder in [-45, 45] is converted to
/// radians.
template <int N>
void sin_cos_half_degrees(const Lanes<N>& degrees, Lanes<N>& sin_half, Lanes<N>& cos_half) {
  Lanes<N> h = 0.5 * degrees;
  // Beyond 1e12 degrees the rounded quotient h / 90 can miss the nearest quarter turn, leaving a
  // remainder far outside [-45, 45] where the polynomials blow up (a fuzzed BVH angle of 3e84 gave
  // NaN). fmod by a whole turn is exact at any size; real files never get here, so one vector
  // comparison keeps it off the common path.
  constexpr double kLarge = 1e12;
  if ((h.abs() > kLarge).any())
    for (int i = 0; i < N; ++i)
      if (std::abs(h[i]) > kLarge) h[i] = std::fmod(h[i], 360.0);
  const Lanes<N> turns = (h * (1.0 / 90.0)).rint();
  Lanes<N> r;
  for (int i = 0; i < N; ++i) r[i] = std::fma(-90.0, turns[i], h[i]);  // exact: see above
  const Lanes<N> x = r * (kPi / 180.0);
  const Lanes<N> s = x * lane_math::horner(lane_math::kSin, Lanes<N>(x * x)), c = lane_math::horner(lane_math::kCos, Lanes<N>(x * x));
  // sin and cos of x + quarter * pi/2, quarter = turns mod 4.
  const Lanes<N> quarter = turns - 4.0 * (turns * 0.25).floor();
  const auto swap = (quarter == 1.0) || (quarter == 3.0);
  sin_half = swap.select(c, s) * ((quarter >= 2.0).select(Lanes<N>::Constant(-1.0), 1.0));
  cos_half = swap.select(s, c) * (((quarter == 1.0) || (quarter == 2.0)).select(Lanes<N>::Constant(-1.0), 1.0));
}

}  // namespace decouple
