#include "core/quaternion.h"

#include "core/lane_math.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <vector>

namespace decouple {
namespace {

Eigen::Matrix3d axis_matrix(Axis axis, double a) {
  const Eigen::Vector3d unit = Eigen::Vector3d::Unit(static_cast<int>(axis));
  return Eigen::AngleAxisd(a, unit).toRotationMatrix();
}

Quat random_quat(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Quat(n(rng), n(rng), n(rng), n(rng)).normalized();
}

TEST(Quaternion, EulerMatchesMatrixProductInChannelOrderForAllSixOrders) {
  // BVH's "Zrotation Yrotation Xrotation" means R = Rz * Ry * Rx; every order likewise.
  const Eigen::Vector3d angles(0.3, -0.7, 1.1);
  for (const EulerOrder& order : EulerOrder::all()) {
    const Eigen::Matrix3d expected =
        axis_matrix(order.axes[0], angles[0]) * axis_matrix(order.axes[1], angles[1]) * axis_matrix(order.axes[2], angles[2]);
    const Eigen::Matrix3d got = quat_from_euler(angles, order).toRotationMatrix();
    EXPECT_LT((got - expected).norm(), 1e-12) << order.name();
  }
}

TEST(Quaternion, HamiltonConventionRotatesVectorsActively) {
  // 90 degrees about Z takes +X to +Y (right-handed, active).
  const Quat q = quat_from_axis_angle(Axis::Z, kPi / 2);
  EXPECT_LT((q * Eigen::Vector3d::UnitX() - Eigen::Vector3d::UnitY()).norm(), 1e-12);
  EXPECT_NEAR(q.w(), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(q.z(), std::sqrt(0.5), 1e-12);
}

TEST(Quaternion, EulerRoundTripForRandomRotationsAllOrders) {
  std::mt19937 rng(7);
  for (const EulerOrder& order : EulerOrder::all()) {
    for (int i = 0; i < 2000; ++i) {
      const Quat q = random_quat(rng);
      const Eigen::Vector3d e = euler_from_quat(q, order);
      EXPECT_LE(std::abs(e[1]), kPi / 2 + 1e-12);
      EXPECT_LT(angle_between(q, quat_from_euler(e, order)), 1e-9) << order.name();
    }
  }
}

TEST(Quaternion, EulerRoundTripAtGimbalLock) {
  for (const EulerOrder& order : EulerOrder::all()) {
    for (double middle : {kPi / 2, -kPi / 2, kPi / 2 - 1e-10}) {
      const Eigen::Vector3d angles(0.4, middle, -0.9);
      const Quat q = quat_from_euler(angles, order);
      const Eigen::Vector3d e = euler_from_quat(q, order);
      EXPECT_LT(angle_between(q, quat_from_euler(e, order)), 1e-8) << order.name() << " b=" << middle;
    }
  }
}

TEST(Quaternion, EulerNearPreviousStaysContinuousAcrossWraps) {
  // A steady spin about Z past 180 degrees: the principal angle jumps from +pi to -pi, the
  // continuous one keeps growing.
  const EulerOrder zyx;
  Eigen::Vector3d prev = Eigen::Vector3d::Zero();
  for (int i = 0; i <= 100; ++i) {
    const double a = i * 0.05;  // up to 5 rad
    const Quat q = quat_from_euler(Eigen::Vector3d(a, 0.2, -0.1), zyx);
    const Eigen::Vector3d e = euler_from_quat_near(q, zyx, prev);
    EXPECT_LE((e - prev).cwiseAbs().maxCoeff(), 0.2 + 1e-9) << "frame " << i;
    EXPECT_LT(angle_between(q, quat_from_euler(e, zyx)), 1e-9);
    prev = e;
  }
  EXPECT_NEAR(prev[0], 5.0, 1e-9);
}

TEST(Quaternion, EulerNearPicksTheOtherSolutionWhenCloser) {
  // (a, b, c) and (a + pi, pi - b, c + pi) are the same rotation; near the second, return it.
  const EulerOrder xyz{{Axis::X, Axis::Y, Axis::Z}};
  const Eigen::Vector3d other(0.3 + kPi, kPi - 0.5, 0.2 + kPi);
  const Quat q = quat_from_euler(other, xyz);
  const Eigen::Vector3d e = euler_from_quat_near(q, xyz, other + Eigen::Vector3d::Constant(0.01));
  EXPECT_LT((e - other).norm(), 1e-9);
}

// Relative difference in units of the last place (of the larger magnitude; 0 when both are 0).
double ulps(double got, double want) {
  const double scale = std::max(std::abs(got), std::abs(want));
  return scale == 0.0 ? 0.0 : std::abs(got - want) / (scale * 0x1p-52);
}

TEST(LaneMath, Atan2IsLibmsInEveryQuadrantWithItsSignedZeros) {
  constexpr int N = 8;
  std::vector<double> ys, xs;
  for (int i = -60; i <= 60; ++i)
    for (int k = -60; k <= 60; ++k) {
      ys.push_back(std::ldexp(i, -3) * (k % 7 == 0 ? 1e-9 : 1.0));
      xs.push_back(std::ldexp(k, -3));
    }
  for (double y : {0.0, -0.0})
    for (double x : {0.0, -0.0, 1.0, -1.0}) {
      ys.push_back(y);
      xs.push_back(x);
    }
  while (ys.size() % N) {
    ys.push_back(1.0);
    xs.push_back(1.0);
  }
  double worst = 0.0;
  for (std::size_t at = 0; at < ys.size(); at += N) {
    const Lanes<N> got = atan2_lanes(Lanes<N>(Eigen::Map<const Lanes<N>>(&ys[at])), Lanes<N>(Eigen::Map<const Lanes<N>>(&xs[at])));
    for (int i = 0; i < N; ++i) {
      const double want = std::atan2(ys[at + i], xs[at + i]);
      ASSERT_EQ(std::signbit(got[i]), std::signbit(want)) << ys[at + i] << ", " << xs[at + i];
      worst = std::max(worst, ulps(got[i], want));
    }
  }
  EXPECT_LE(worst, 4.0);
}

TEST(LaneMath, SinCosOfHalfDegreesAreLibmsAndExactOnQuarterTurns) {
  constexpr int N = 8;
  std::vector<double> degrees;
  for (int i = -20000; i <= 20000; ++i) degrees.push_back(i * 0.0731);  // to +-1462 degrees
  for (int k = -8; k <= 8; ++k) degrees.push_back(180.0 * k);
  // Angles no capture has but a file may hold (a fuzzed BVH had 3.2e84): still sin and cos.
  for (double big : {3.2e84, -3.2e84, 1e12, 2e12 + 0.5, 0x1p52, 0x1p53 + 2.0, 1e300, -1.7e308, 6.4e84 + 180.0}) degrees.push_back(big);
  while (degrees.size() % N) degrees.push_back(0.0);
  double worst = 0.0;
  for (std::size_t at = 0; at < degrees.size(); at += N) {
    Lanes<N> s, c;
    sin_cos_half_degrees(Lanes<N>(Eigen::Map<const Lanes<N>>(&degrees[at])), s, c);
    for (int i = 0; i < N; ++i) {
      const double d = degrees[at + i];
      // Against libm on the same angle reduced exactly (the reduction is the point of the function).
      const double h = std::remainder(0.5 * d, 360.0);  // exact at any size
      const double want_s = std::sin(h * kPi / 180.0), want_c = std::cos(h * kPi / 180.0);
      worst = std::max({worst, std::abs(s[i] - want_s) / 0x1p-52, std::abs(c[i] - want_c) / 0x1p-52});
      if (std::fmod(d, 180.0) == 0.0) {  // quarter turns of the half-angle: exactly 0 and +-1
        EXPECT_EQ(std::abs(s[i]) + std::abs(c[i]), 1.0) << d;
        EXPECT_EQ(std::abs(s[i]) * std::abs(c[i]), 0.0) << d;
      }
    }
  }
  EXPECT_LE(worst, 4.0);  // absolute, in units of 2^-52
}

// Quaternions in lanes: canonical() is canonical() of each lane, signed zeros and all, and the
// product is Eigen's to rounding; a short load fills the spare lanes with the identity.
TEST(LaneMath, QuaternionLanesAreCanonicalAndMultiplyAsEigen) {
  constexpr int N = 8;
  std::mt19937 rng(5);
  std::vector<Quat> qs;
  for (int i = 0; i < 40; ++i) qs.push_back(random_quat(rng));
  // The hemisphere's edge: w of either zero, and the first non-zero of x, y, z of either sign.
  for (double w : {0.0, -0.0})
    for (const Eigen::Vector3d& v : {Eigen::Vector3d(-1, 0, 0), Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(0, 0, -1),
                                     Eigen::Vector3d(-0.0, 0.6, -0.8), Eigen::Vector3d(0, -0.0, 1), Eigen::Vector3d(0.6, -0.8, 0)})
      qs.emplace_back(w, v.x(), v.y(), v.z());
  while (qs.size() % N) qs.push_back(Quat(-1, 0, 0, 0));
  double worst = 0.0;
  for (std::size_t at = 0; at < qs.size(); at += N) {
    const QuatLanes<N> a = QuatLanes<N>::load(&qs[at], N), c = a.canonical();
    const QuatLanes<N> b = QuatLanes<N>::load(&qs[(at + N) % qs.size()], N), ab = a * b;
    for (int i = 0; i < N; ++i) {
      const Quat want = canonical(qs[at + i]);
      EXPECT_EQ(c.at(i).coeffs(), want.coeffs()) << at + i;
      worst = std::max(worst, (ab.at(i).coeffs() - (qs[at + i] * qs[(at + N) % qs.size() + i]).coeffs()).cwiseAbs().maxCoeff());
    }
  }
  EXPECT_LE(worst, 4 * 0x1p-52);
  const QuatLanes<N> few = QuatLanes<N>::load(qs.data(), 3);
  for (int i = 3; i < N; ++i) EXPECT_EQ(few.at(i).coeffs(), Quat::Identity().coeffs());
}

// The angles as euler_from_quat computed them with libm's atan2, before the lanes.
Eigen::Vector3d libm_euler(const Quat& q, const EulerOrder& order) {
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  const int i = static_cast<int>(order.axes[0]), j = static_cast<int>(order.axes[1]), k = static_cast<int>(order.axes[2]);
  const double s = ((j - i + 3) % 3 == 1) ? 1.0 : -1.0;
  const double cos_b = std::sqrt(r(i, i) * r(i, i) + r(i, j) * r(i, j));
  const double b = std::atan2(s * r(i, k), cos_b);
  if (cos_b <= 1e-9) return {std::atan2(s * r(k, j), r(j, j)), b, 0.0};
  return {std::atan2(-s * r(j, k), r(k, k)), b, std::atan2(-s * r(i, j), r(i, i))};
}

TEST(Quaternion, EulerAnglesAreLibmsWithinAFewUnitsInTheLastPlace) {
  std::mt19937 rng(11);
  double worst = 0.0;
  for (const EulerOrder& order : EulerOrder::all())
    for (int n = 0; n < 5000; ++n) {
      const Quat q = random_quat(rng);
      const Eigen::Vector3d got = euler_from_quat(q, order), want = libm_euler(q, order);
      for (int a = 0; a < 3; ++a) worst = std::max(worst, std::abs(got[a] - want[a]) / 0x1p-52);
    }
  EXPECT_LE(worst, 8.0);  // absolute, in units of 2^-52 radians: below 2e-15
}

TEST(Quaternion, EulerOfManyAtOnceIsEachOneAloneBitForBit) {
  // A BVH line converts its joints together (32 lanes); one rotation alone takes 8 lanes.
  std::mt19937 rng(13);
  const std::array<EulerOrder, 6> orders = EulerOrder::all();
  const int count = 71;  // two whole blocks of 32 and a part
  std::vector<Quat> q;
  std::vector<EulerOrder> o;
  std::vector<Eigen::Vector3d> previous, together(count), principal(count);
  std::normal_distribution<double> jitter(0.0, 3.0);
  for (int n = 0; n < count; ++n) {
    q.push_back(random_quat(rng));
    o.push_back(orders[n % 6]);
    previous.push_back(Eigen::Vector3d(jitter(rng), jitter(rng), jitter(rng)));
  }
  q[5] = quat_from_euler(Eigen::Vector3d(0.4, kPi / 2, -0.9), o[5]);  // gimbal lock
  euler_from_quats(q.data(), o.data(), count, previous.data(), together.data());
  euler_from_quats(q.data(), o.data(), count, nullptr, principal.data());
  for (int n = 0; n < count; ++n) {
    const Eigen::Vector3d alone = euler_from_quat_near(q[n], o[n], previous[n]);
    EXPECT_EQ(std::memcmp(alone.data(), together[n].data(), sizeof alone), 0) << n;
    const Eigen::Vector3d principal_alone = euler_from_quat(q[n], o[n]);
    EXPECT_EQ(std::memcmp(principal_alone.data(), principal[n].data(), sizeof principal_alone), 0) << n;
    EXPECT_LT(angle_between(q[n], quat_from_euler(together[n], o[n])), 1e-9) << n;
  }
}

TEST(Quaternion, CanonicalMapsBothSignsToOneQuaternion) {
  std::mt19937 rng(3);
  for (int i = 0; i < 100; ++i) {
    const Quat q = random_quat(rng);
    const Quat neg(-q.coeffs());
    EXPECT_EQ(canonical(q).coeffs(), canonical(neg).coeffs());
    EXPECT_GE(canonical(q).w(), 0.0);
  }
  // w == 0: the first non-zero vector component decides.
  const Quat a(0.0, 0.0, -1.0, 0.0), b(0.0, 0.0, 1.0, 0.0);
  EXPECT_EQ(canonical(a).coeffs(), canonical(b).coeffs());
  EXPECT_GT(canonical(a).y(), 0.0);
}

TEST(Quaternion, MakeContinuousFlipsToThePreviousHemisphere) {
  std::vector<Quat> track;
  for (int i = 0; i < 50; ++i) {
    Quat q = quat_from_axis_angle(Axis::Y, i * 0.1);
    if (i % 3 == 1) q.coeffs() = -q.coeffs();
    track.push_back(q);
  }
  make_continuous(track.data(), track.size());
  for (std::size_t i = 1; i < track.size(); ++i) {
    EXPECT_GE(track[i].dot(track[i - 1]), 0.0) << i;
    EXPECT_LT(angle_between(track[i], quat_from_axis_angle(Axis::Y, i * 0.1)), 1e-12);
  }
}

TEST(Quaternion, MakeContinuousHonoursStride) {
  // Two joints interleaved frame-major: each joint's track is fixed on its own.
  std::vector<Quat> data;
  for (int f = 0; f < 10; ++f) {
    Quat a = quat_from_axis_angle(Axis::X, 0.2 * f), b = quat_from_axis_angle(Axis::Z, -0.3 * f);
    if (f % 2) a.coeffs() = -a.coeffs();
    if (f % 3 == 2) b.coeffs() = -b.coeffs();
    data.push_back(a);
    data.push_back(b);
  }
  make_continuous(data.data(), 10, 2);
  make_continuous(data.data() + 1, 10, 2);
  for (int f = 1; f < 10; ++f) {
    EXPECT_GE(data[2 * f].dot(data[2 * f - 2]), 0.0);
    EXPECT_GE(data[2 * f + 1].dot(data[2 * f - 1]), 0.0);
  }
}

TEST(Quaternion, LogExpAreInverseAndLogIsHalfAngleAxis) {
  std::mt19937 rng(11);
  for (int i = 0; i < 500; ++i) {
    const Quat q = random_quat(rng);
    EXPECT_LT(angle_between(q, quat_exp(quat_log(q))), 1e-12);
  }
  const Eigen::Vector3d v = quat_log(quat_from_axis_angle(Axis::X, 1.2));
  EXPECT_NEAR(v.x(), 0.6, 1e-12);
  EXPECT_NEAR(v.tail<2>().norm(), 0.0, 1e-12);
  EXPECT_LT(quat_log(Quat::Identity()).norm(), 1e-15);
}

TEST(Quaternion, PowerScalesTheAngleOnTheShortestArc) {
  const Quat q = quat_from_axis_angle(Axis::Z, 1.0);
  EXPECT_NEAR(quat_angle(quat_pow(q, 0.5)), 0.5, 1e-12);
  EXPECT_NEAR(quat_angle(quat_pow(q, 1.5)), 1.5, 1e-12);
  EXPECT_LT(angle_between(quat_pow(q, 0.0), Quat::Identity()), 1e-12);
  EXPECT_LT(angle_between(quat_pow(q, 1.0), q), 1e-12);
  // The negated quaternion is the same rotation and must give the same power.
  EXPECT_LT(angle_between(quat_pow(Quat(-q.coeffs()), 0.5), quat_pow(q, 0.5)), 1e-12);
  // Axis kept.
  const Quat half = quat_pow(q, 0.5);
  EXPECT_NEAR(std::abs(half.z()) / half.vec().norm(), 1.0, 1e-12);
}

TEST(Quaternion, AngleIsInZeroToPi) {
  EXPECT_NEAR(quat_angle(quat_from_axis_angle(Axis::Y, 0.3)), 0.3, 1e-12);
  EXPECT_NEAR(quat_angle(quat_from_axis_angle(Axis::Y, 2 * kPi - 0.3)), 0.3, 1e-12);
  EXPECT_NEAR(quat_angle(Quat(-quat_from_axis_angle(Axis::Y, 0.3).coeffs())), 0.3, 1e-12);
  EXPECT_NEAR(angle_between(quat_from_axis_angle(Axis::X, 0.2), quat_from_axis_angle(Axis::X, -0.5)), 0.7, 1e-12);
}

TEST(Quaternion, SlerpEndpointsMidpointAndShortestArc) {
  const Quat a = quat_from_axis_angle(Axis::Y, 0.2), b = quat_from_axis_angle(Axis::Y, 1.4);
  EXPECT_LT(angle_between(quat_slerp(a, b, 0.0), a), 1e-12);
  EXPECT_LT(angle_between(quat_slerp(a, b, 1.0), b), 1e-12);
  EXPECT_LT(angle_between(quat_slerp(a, b, 0.25), quat_from_axis_angle(Axis::Y, 0.5)), 1e-12);
  // b given with the other sign: still the short way.
  EXPECT_LT(angle_between(quat_slerp(a, Quat(-b.coeffs()), 0.5), quat_from_axis_angle(Axis::Y, 0.8)), 1e-12);
  // Nearly equal inputs take the linear path without dividing by ~0.
  const Quat c = quat_from_axis_angle(Axis::Y, 0.2 + 1e-9);
  EXPECT_NEAR(quat_slerp(a, c, 0.5).norm(), 1.0, 1e-15);
}

TEST(Quaternion, WeightedMeanIsSlerpForTwoAndExactForOneWeight) {
  const Quat a = quat_from_euler(Eigen::Vector3d(0.3, -0.5, 0.9), EulerOrder{});
  const Quat b = quat_from_euler(Eigen::Vector3d(-0.4, 0.2, 0.1), EulerOrder{});
  const Quat both[] = {a, b};
  for (double t : {0.0, 0.3, 0.5, 0.7}) {
    const double w[] = {1.0 - t, t};
    EXPECT_LT(angle_between(quat_mean(both, w, 2), quat_slerp(a, b, t)), 1e-12) << t;
  }
  const double first[] = {1.0, 0.0};
  const Quat m = quat_mean(both, first, 2);
  EXPECT_EQ(m.coeffs(), a.coeffs());              // bit for bit: no step is taken
  const Quat same[] = {b, b, Quat(-b.coeffs())};  // a sign flip is the same rotation
  const double thirds[] = {1.0 / 3, 1.0 / 3, 1.0 / 3};
  EXPECT_LT(angle_between(quat_mean(same, thirds, 3), b), 1e-14);
  // Rotations about one axis: the mean angle is the weighted mean of the angles.
  const Quat about[] = {quat_from_axis_angle(Axis::Y, 0.2), quat_from_axis_angle(Axis::Y, 0.8), quat_from_axis_angle(Axis::Y, -0.4)};
  const double w3[] = {0.5, 0.3, 0.2};
  EXPECT_LT(angle_between(quat_mean(about, w3, 3), quat_from_axis_angle(Axis::Y, 0.5 * 0.2 + 0.3 * 0.8 - 0.2 * 0.4)), 1e-13);
  // Three general rotations: the mean zeroes the weighted sum of logarithms.
  const Quat c = quat_from_euler(Eigen::Vector3d(1.0, 0.4, -0.6), EulerOrder{});
  const Quat three[] = {a, b, c};
  const Quat mean = quat_mean(three, w3, 3);
  Eigen::Vector3d residual = Eigen::Vector3d::Zero();
  for (int i = 0; i < 3; ++i) residual += w3[i] * quat_log(mean.conjugate() * three[i]);
  EXPECT_LT(residual.norm(), 1e-12);
}

TEST(Quaternion, NormalizeAndDegenerateInput) {
  const Quat q(2.0, 0.0, 0.0, 0.0);
  EXPECT_NEAR(quat_normalize(q).w(), 1.0, 1e-15);
  EXPECT_EQ(quat_normalize(Quat(0, 0, 0, 0)).coeffs(), Quat::Identity().coeffs());
  EXPECT_EQ(quat_normalize(Quat(NAN, 0, 0, 0)).coeffs(), Quat::Identity().coeffs());
}

TEST(Quaternion, EulerOrderNamesAndValidity) {
  std::vector<std::string> names;
  for (const EulerOrder& o : EulerOrder::all()) {
    EXPECT_TRUE(o.valid());
    names.push_back(o.name());
  }
  EXPECT_EQ(names, (std::vector<std::string>{"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}));
  EXPECT_FALSE((EulerOrder{{Axis::X, Axis::X, Axis::Z}}).valid());
}

}  // namespace
}  // namespace decouple
