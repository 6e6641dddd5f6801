#include "runtime/foot_fix.h"

#include "features/clip_features.h"
#include "motion/kinematics.h"
#include "motion/rest_pose.h"
#include "motion/two_bone_ik.h"

#include <algorithm>
#include <cmath>

namespace decouple {

Result<FootFix> FootFix::create(const Skeleton& skeleton, const FeatureSettings& settings, double frame_time, const FootFixOptions& options,
                                const std::string& source) {
  if (!(options.ease_s >= 0.0 && options.ease_s <= 10.0))
    return error_at(source, "the foot fix's ease time must be from 0 to 10 seconds, got " + std::to_string(options.ease_s));
  if (!(options.floor_band >= 0.0 && options.floor_band <= 1.0))
    return error_at(source, "the foot fix's floor band must be from 0 to 1 actor heights, got " + std::to_string(options.floor_band));
  FootFix x;
  x.skeleton_ = skeleton;
  x.slot_ = skeleton.translation_slots();
  x.options_ = options;
  // At least one frame of easing; an ease of 0 s switches the pin on and off in one frame.
  x.step_ = 1.0 / std::max(1.0, std::round(options.ease_s / frame_time));
  x.hips_ = skeleton.find(settings.joints.hips);
  if (x.hips_ < 0)
    return error_at(source, "the foot fix needs the hips joint " + quoted(settings.joints.hips) + ", which the skeleton lacks");
  const std::string* ankles[2] = {&settings.joints.left_ankle, &settings.joints.right_ankle};
  for (int side = 0; side < 2; ++side) {
    Foot& foot = x.feet_[side];
    foot.ankle = skeleton.find(*ankles[side]);
    foot.knee = foot.ankle < 0 ? -1 : skeleton.joints[foot.ankle].parent;
    foot.thigh = foot.knee < 0 ? -1 : skeleton.joints[foot.knee].parent;
    if (foot.thigh < 0 || foot.thigh == x.hips_ || foot.knee == x.hips_ || skeleton.joints[foot.thigh].parent < 0)
      return error_at(source,
                      "the foot fix needs a thigh and a knee above the ankle " + quoted(*ankles[side]) + ", which the skeleton lacks");
    // The point held on the floor is the ball of the foot (the toe joint below the ankle), which
    // the foot turns about as the heel lifts; a foot without one is held at the ankle.
    const int toe = skeleton.find(side == 0 ? settings.joints.left_toe : settings.joints.right_toe);
    if (toe >= 0 && skeleton.joints[toe].parent == foot.ankle) foot.toe_offset = skeleton.joints[toe].offset;
    foot.toe = toe >= 0 && skeleton.joints[toe].parent == foot.ankle ? toe : foot.ankle;
  }
  const std::vector<Eigen::Vector3d> rest = rest_positions(skeleton);
  const Eigen::Vector3d right = rest[x.feet_[1].thigh] - rest[x.feet_[0].thigh];
  if (right.norm() > 1e-9) x.rest_right_ = right.normalized();
  x.positions_.resize(skeleton.size());
  x.source_positions_.resize(skeleton.size());
  x.globals_.resize(skeleton.size());
  x.source_globals_.resize(skeleton.size());
  return x;
}

void FootFix::set_floor(Axis up, double floor_height, double actor_height) {
  floor_known_ = std::isfinite(floor_height) && std::isfinite(actor_height) && actor_height > 0.0;
  up_ = static_cast<int>(up);
  floor_ = floor_height;
  band_ = options_.floor_band * actor_height;
}

void FootFix::reset() {
  started_ = false;
  for (Foot& f : feet_) {
    f.ramp = f.weight = 0.0;
  }
}

std::array<FootFix::FootState, 2> FootFix::feet_of(const Quat* rotations, const Eigen::Vector3d* translations) noexcept {
  forward_kinematics_local(skeleton_, slot_, rotations, translations, source_positions_.data(), source_globals_.data());
  std::array<FootState, 2> feet;
  for (int side = 0; side < 2; ++side) feet[side] = {source_positions_[feet_[side].toe], source_globals_[feet_[side].ankle]};
  return feet;
}

void FootFix::push(Quat* rotations, const Eigen::Vector3d* translations, const Quat* source_rotations,
                   const Eigen::Vector3d* source_translations, const std::array<bool, 2>& contact) noexcept {
  push(rotations, translations, feet_of(source_rotations, source_translations), contact);
}

std::array<double, 2> FootFix::wanted(const std::array<FootState, 2>& source_feet, const std::array<bool, 2>& contact) const noexcept {
  std::array<double, 2> w{0.0, 0.0};
  for (int side = 0; side < 2; ++side) {
    if (!options_.legs[side]) continue;
    w[side] = contact[side] ? 1.0 : 0.0;
    if (floor_known_ && band_ > 0.0)
      w[side] = std::max(w[side], 1.0 - std::clamp(((source_feet[side].point[up_] - floor_) - 0.5 * band_) / (0.5 * band_), 0.0, 1.0));
  }
  return w;
}

void FootFix::push(Quat* rotations, const Eigen::Vector3d* translations, const std::array<FootState, 2>& source_feet,
                   const std::array<bool, 2>& contact) noexcept {
  push_toward(rotations, translations, source_feet, wanted(source_feet, contact));
}

void FootFix::push_toward(Quat* rotations, const Eigen::Vector3d* translations, const std::array<FootState, 2>& source_feet,
                          const std::array<double, 2>& wanted) noexcept {
  forward_kinematics_local(skeleton_, slot_, rotations, translations, positions_.data(), globals_.data());
  const Eigen::Vector3d bend_axis = globals_[hips_] * rest_right_;
  for (int side = 0; side < 2; ++side) {
    Foot& foot = feet_[side];
    const Eigen::Vector3d& free_ankle = positions_[foot.ankle];
    const Quat& free_orientation = globals_[foot.ankle];
    const Eigen::Vector3d& source_point = source_feet[side].point;
    const Quat& source_orientation = source_feet[side].orientation;
    const bool fixing = options_.legs[side];
    const bool near = floor_known_ && band_ > 0.0 && fixing;
    // The clearance: the edit's ball of the foot and heel no lower than the source's, up to the
    // band; where one would be, the whole foot is lifted by the shortfall.
    double lift = 0.0;
    if (near) {
      const Eigen::Vector3d source_ankle = source_point - source_orientation * foot.toe_offset;
      auto shortfall = [&](const Eigen::Vector3d& source_at, const Eigen::Vector3d& edit_at) {
        return std::min(source_at[up_] - floor_, band_) - (edit_at[up_] - floor_);
      };
      lift = std::max({0.0, shortfall(source_point, positions_[foot.toe]), shortfall(source_ankle, free_ankle)});
    }
    Eigen::Vector3d free_point = positions_[foot.toe];
    free_point[up_] += lift;

    // The ramp follows the wanted weight at most one ease's worth per frame, so the weight never
    // changes faster than an ease in or out.
    // A take's first frame has nothing to ease from: it starts where the source asks.
    const double want = fixing ? wanted[side] : 0.0;
    foot.ramp = started_ ? std::clamp(want, foot.ramp - step_, foot.ramp + step_) : want;
    const double w = foot.ramp * foot.ramp * (3.0 - 2.0 * foot.ramp);
    foot.weight = w;
    if (w <= 0.0 && lift <= 0.0) continue;
    // The foot goes to the source's by w (on the floor where the mechanics puts it), the ankle
    // where the ball of the foot, turned with the foot, puts it.
    const Eigen::Vector3d target = free_point + w * (source_point - free_point);
    const Quat goal_orientation = quat_slerp(free_orientation, source_orientation, w);
    const Eigen::Vector3d goal = target - goal_orientation * foot.toe_offset;
    const LegPose leg{positions_[foot.thigh], positions_[foot.knee], free_ankle, globals_[foot.thigh], globals_[foot.knee]};
    const LegSolution solved = solve_two_bone_ik(leg, goal, bend_axis);
    const int parent = skeleton_.joints[foot.thigh].parent;
    rotations[foot.thigh] = (globals_[parent].conjugate() * solved.hip_rotation).normalized();
    rotations[foot.knee] = (solved.hip_rotation.conjugate() * solved.knee_rotation).normalized();
    rotations[foot.ankle] = (solved.knee_rotation.conjugate() * goal_orientation).normalized();
  }
  started_ = true;
}

int look_ahead_frames(const FootFixOptions& options, double frame_time) {
  return options.look_ahead ? static_cast<int>(std::round(options.ease_s / frame_time)) : 0;
}

Result<Clip> fix_feet(const Clip& edit, const Clip& source, const FeatureSettings& settings, const FootFixOptions& options,
                      const std::string& source_name) {
  return fix_feet(edit, source, source, std::vector<double>(std::max(0, edit.num_frames), 0.0), settings, options, source_name);
}

Result<Clip> fix_feet(const Clip& edit, const Clip& source, const ClipFeatures& source_features, const FeatureSettings& settings,
                      const FootFixOptions& options, const std::string& source_name) {
  return fix_feet(edit, source, source, source_features, source_features, std::vector<double>(std::max(0, edit.num_frames), 0.0), settings,
                  options, source_name);
}

Result<Clip> fix_feet(const Clip& edit, const Clip& a, const Clip& b, const std::vector<double>& b_weight, const FeatureSettings& settings,
                      const FootFixOptions& options, const std::string& source_name) {
  Result<ClipFeatures> fa = extract_clip_features(a, settings);
  if (!fa) return located(source_name, fa.status()).error();
  Result<ClipFeatures> fb = &a != &b ? extract_clip_features(b, settings) : fa;
  if (!fb) return located(source_name, fb.status()).error();
  return fix_feet(edit, a, b, fa.value(), fb.value(), b_weight, settings, options, source_name);
}

Result<Clip> fix_feet(const Clip& edit, const Clip& a, const Clip& b, const ClipFeatures& a_features, const ClipFeatures& b_features,
                      const std::vector<double>& b_weight, const FeatureSettings& settings, const FootFixOptions& options,
                      const std::string& source_name) {
  for (const Clip* c : {&a, &b})
    if (edit.num_frames != c->num_frames || !edit.skeleton.same_hierarchy(c->skeleton))
      return error_at(source_name, "the foot fix needs the edit and its sources on one skeleton with the same frames");
  if (static_cast<int>(b_weight.size()) != edit.num_frames) return error_at(source_name, "the foot fix needs a blend weight per frame");
  for (const ClipFeatures* c : {&a_features, &b_features})
    if (c->frames != edit.num_frames || c->contact.size() != 2 * static_cast<std::size_t>(c->frames))
      return error_at(source_name, "the foot fix needs the features of every frame of its sources");
  const bool two = &a != &b;
  Result<FootFix> fix = FootFix::create(edit.skeleton, settings, edit.frame_time, options, source_name);
  if (!fix) return fix.status().error();
  FootFix& x = fix.value();
  x.set_floor(settings.up, a_features.floor_height, a_features.scale.height);
  Clip out = edit;
  const int joints = edit.num_joints();
  const int up = static_cast<int>(settings.up);
  // The source's feet at frame f: its own (one source), or for a transition the two clips' feet
  // weighted (`blended`), which the pass below refines while a foot is held.
  auto clip_feet = [&](int f) {
    const std::size_t i = static_cast<std::size_t>(f);
    const std::array<FootFix::FootState, 2> now_a = x.feet_of(&a.rotations[i * joints], a.translations.data() + i * a.num_translated);
    const std::array<FootFix::FootState, 2> now_b =
        two ? x.feet_of(&b.rotations[i * joints], b.translations.data() + i * b.num_translated) : now_a;
    return std::pair{now_a, now_b};
  };
  auto contacts = [&](int f) {
    const std::size_t i = static_cast<std::size_t>(f);
    const ClipFeatures& c = b_weight[i] < 0.5 ? a_features : b_features;
    return std::array<bool, 2>{c.contact[2 * i] != 0, c.contact[2 * i + 1] != 0};
  };
  // First pass: the weight the source asks for at each frame, from its contacts and how near the
  // floor its feet are. With the look-ahead the whole clip allows, each frame takes the largest of
  // the next ease's worth, so the ease in is done when the foot lands rather than starting then.
  std::vector<std::array<double, 2>> wanted(static_cast<std::size_t>(std::max(0, edit.num_frames)));
  for (int f = 0; f < edit.num_frames; ++f) {
    const auto [now_a, now_b] = clip_feet(f);
    const double w = b_weight[static_cast<std::size_t>(f)];
    std::array<FootFix::FootState, 2> feet = now_a;
    for (int side = 0; side < 2; ++side) feet[side].point = (1.0 - w) * now_a[side].point + w * now_b[side].point;
    wanted[static_cast<std::size_t>(f)] = x.wanted(feet, contacts(f));
  }
  const int ahead = look_ahead_frames(options, edit.frame_time);
  for (int f = 0; f < edit.num_frames; ++f)
    wanted[static_cast<std::size_t>(f)] =
        wanted_ahead(f, edit.num_frames - 1, ahead, [&](long k) { return wanted[static_cast<std::size_t>(k)]; });
  // Second pass: the fix, frame by frame as a stream would run it.
  std::array<FootFix::FootState, 2> source{}, last_a{}, last_b{};
  for (int f = 0; f < edit.num_frames; ++f) {
    const std::size_t i = static_cast<std::size_t>(f);
    const double w = b_weight[i];
    const auto [now_a, now_b] = clip_feet(f);
    for (int side = 0; side < 2; ++side) {
      if (!two) {
        source[side] = now_a[side];
        continue;
      }
      // Where the two clips have the foot, weighted: its height always (each clip stands on its
      // floor), and all of it while the fix leaves the foot free.
      const FootFix::FootState blended{(1.0 - w) * now_a[side].point + w * now_b[side].point,
                                       quat_slerp(now_a[side].orientation, now_b[side].orientation, w)};
      if (f == 0 || x.weight(side) <= 0.0) {
        source[side] = blended;
        continue;
      }
      // Held, the foot moves by the weighted motions of the two clips' feet, so a foot planted in
      // both stays planted where the whole-pose blend slides it.
      source[side].point += (1.0 - w) * (now_a[side].point - last_a[side].point) + w * (now_b[side].point - last_b[side].point);
      source[side].point[up] = blended.point[up];
      const Quat turn_a = now_a[side].orientation * last_a[side].orientation.conjugate();
      const Quat turn_b = now_b[side].orientation * last_b[side].orientation.conjugate();
      source[side].orientation = (quat_slerp(turn_a, turn_b, w) * source[side].orientation).normalized();
    }
    last_a = now_a;
    last_b = now_b;
    x.push_toward(&out.rotations[i * joints], out.translations.data() + i * out.num_translated, source, wanted[i]);
  }
  return out;
}

}  // namespace decouple
