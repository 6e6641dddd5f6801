#pragma once
// Quaternion and rotation utilities: the one place that fixes the project's rotation convention.
//
// CONVENTION (used everywhere in Decouple):
//  - Type: Eigen::Quaterniond (alias Quat). Hamilton product, right-handed, active rotations:
//    `q * v` rotates vector v. Composing down a hierarchy: global_child = global_parent * local_child.
//  - When a quaternion is flattened into an array (pose vectors, files, network inputs) the order is
//    w, x, y, z: **w first**. Eigen's internal coeffs() order (x, y, z, w) never leaves this file.
//  - Angles are radians in this API. BVH files store degrees; the BVH reader/writer convert.
//  - An Euler triple is given in the order its axes are listed (BVH channel order): for the order
//    Z, Y, X the rotation is R = Rz(a0) * Ry(a1) * Rx(a2), i.e. intrinsic rotations applied in the
//    listed order (the rightmost acts on the vector first).

#include "core/enum_names.h"

#include <Eigen/Geometry>

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace decouple {

using Quat = Eigen::Quaterniond;

constexpr double kPi = 3.14159265358979323846;
/// Multiply degrees by this to get radians (files store degrees, this API radians).
constexpr double kRadiansPerDegree = kPi / 180.0;
/// Multiply radians by this to get degrees (for files, tables and messages).
constexpr double kDegreesPerRadian = 180.0 / kPi;

enum class Axis : std::uint8_t { X = 0, Y = 1, Z = 2 };
/// "x", "y", "z": how configs, feature names and model files spell the axes.
template <>
const std::vector<const char*>& enum_names<Axis>();

/// Three distinct axes in BVH channel order. R = R_axes[0](a0) * R_axes[1](a1) * R_axes[2](a2).
struct EulerOrder {
  std::array<Axis, 3> axes{Axis::Z, Axis::Y, Axis::X};

  /// All six orders (XYZ, XZY, YXZ, YZX, ZXY, ZYX).
  static std::array<EulerOrder, 6> all();
  /// "ZYX" style name.
  std::string name() const;
  /// True when the three axes are distinct (the only kind this API accepts).
  bool valid() const;
  bool operator==(const EulerOrder& o) const { return axes == o.axes; }
};

/// Rotation by `radians` about a principal axis.
Quat quat_from_axis_angle(Axis axis, double radians);
/// The heading of a global rotation: the turn about `up` that takes `forward` to where `global`
/// points it, flattened onto the plane normal to `up`. Identity when `global` points `forward`
/// straight along `up` (no heading: handstands, falls).
Quat heading_of(const Quat& global, Axis up, Axis forward);

/// Euler triple (radians, in `order`'s channel order) -> unit quaternion.
Quat quat_from_euler(const Eigen::Vector3d& radians, const EulerOrder& order);

/// Unit quaternion -> Euler triple (radians, channel order) in the principal range: a0, a2 in
/// (-pi, pi], a1 in [-pi/2, pi/2]. At gimbal lock (|a1| = pi/2) a2 is set to 0.
Eigen::Vector3d euler_from_quat(const Quat& q, const EulerOrder& order);

/// Like euler_from_quat, but of the equivalent triples (both Euler solutions, any multiple of 2*pi
/// added to each angle) returns the one closest to `previous`. Use it frame after frame to keep
/// curves continuous, as animators expect (no 360-degree jumps, no solution flips).
Eigen::Vector3d euler_from_quat_near(const Quat& q, const EulerOrder& order, const Eigen::Vector3d& previous);

/// euler_from_quat (when `previous` is null) or euler_from_quat_near (previous[i] for q[i]) of
/// `count` rotations at once, q[i] in orders[i]: out[count], radians. The angles of a whole BVH
/// line are computed together, as vector arithmetic (core/lane_math.h); one rotation at a time
/// gives the same bits.
void euler_from_quats(const Quat* q, const EulerOrder* orders, int count, const Eigen::Vector3d* previous, Eigen::Vector3d* out);

/// The same rotation with w >= 0; when w == 0, the first non-zero of x, y, z is made positive.
/// Two quaternions of one rotation always map to the same canonical quaternion.
Quat canonical(const Quat& q);

/// Flips signs (q vs -q, the same rotation) so each quaternion lies on the hemisphere of the one
/// before it: dot(q[i], q[i-1]) >= 0. `data` holds `count` quaternions `stride` elements apart
/// (stride = joints for a joint's track in a frame-major array). The first is left as it is.
void make_continuous(Quat* data, std::size_t count, std::size_t stride = 1);

/// Quaternion logarithm of a unit quaternion on the shortest arc: returns v = axis * angle / 2
/// (the vector part of log q; the rotation vector is 2 * v). Result norm is in [0, pi/2].
Eigen::Vector3d quat_log(const Quat& q);

/// Inverse of quat_log: exp of the pure quaternion (0, v) = (cos|v|, sin|v| * v/|v|).
Quat quat_exp(const Eigen::Vector3d& v);

/// q^t along the shortest arc from identity: the rotation about q's axis by t times q's angle
/// (angle in [0, pi]). t = 0 gives identity, t = 1 gives q (up to sign). Used for E^A.
Quat quat_pow(const Quat& q, double t);

/// Rotation angle of q on the shortest arc, radians in [0, pi].
double quat_angle(const Quat& q);

/// Angle of the rotation that takes a to b (angle of a^-1 * b), radians in [0, pi].
double angle_between(const Quat& a, const Quat& b);

/// Spherical linear interpolation on the shortest arc; t in [0, 1] goes from a to b.
/// Exact to rounding even for tiny angles; a and b within 1e-9 rad are interpolated linearly.
Quat quat_slerp(const Quat& a, const Quat& b, double t);

/// Weighted mean of `count` rotations on the sphere of rotations (the Karcher mean: the rotation m
/// that zeroes sum_i w_i log(m^-1 q_i), which minimises the weighted sum of squared geodesic
/// angles). `weights` are >= 0 and sum to 1 (callers check). Of two rotations it is the slerp by
/// the second's weight; sign flips of any q_i do not matter; a weight of 1 gives that rotation.
/// Starts from the heaviest rotation and converges in a few steps when the rotations lie within
/// a hemisphere of one another (always for the expression layers it averages).
Quat quat_mean(const Quat* rotations, const double* weights, int count);

/// q / |q|; a quaternion whose norm is not a positive finite number becomes identity (a network
/// output of all zeros has no rotation to keep). Inline: the live frame normalizes every joint's
/// prediction.
inline Quat quat_normalize(const Quat& q) {
  const double n = q.norm();
  if (!(n > 1e-300) || !std::isfinite(n)) return Quat::Identity();
  return Quat(q.coeffs() / n);
}

/// The mean of a growing set of rotations, one at a time: after pushing q_1..q_n, value() is the
/// normalised sum of their quaternions with signs matched to q_1 (mean_rotation, motion/retarget.h,
/// is this over a whole array). Close to the rotation nearest them all when they are spread by less
/// than a right angle. What a stream knows of a take's mean at frame n, so the whole-clip split can
/// compute the same thing frame by frame and agree with it to the bit. Does not allocate.
class RunningRotationMean {
 public:
  /// Adds `q` (a unit quaternion) and returns the mean so far.
  Quat push(const Quat& q) {
    const Eigen::Vector4d c = q.coeffs();
    if (count_ == 0) first_ = c;
    sum_ += c.dot(first_) < 0 ? -c : c;
    ++count_;
    return value();
  }
  /// The mean of the rotations pushed since the last reset; identity before any.
  Quat value() const {
    if (sum_.norm() < 1e-12) return Quat::Identity();
    Quat out;
    out.coeffs() = sum_.normalized();
    return out;
  }
  long count() const { return count_; }
  void reset() { *this = RunningRotationMean(); }

 private:
  Eigen::Vector4d sum_ = Eigen::Vector4d::Zero(), first_ = Eigen::Vector4d::Zero();
  long count_ = 0;
};

}  // namespace decouple
