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

void FootFix::reset() {
  started_ = false;
  for (Foot& f : feet_) {
    f.active = false;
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

void FootFix::push(Quat* rotations, const Eigen::Vector3d* translations, const std::array<FootState, 2>& source_feet,
                   const std::array<bool, 2>& contact) noexcept {
  forward_kinematics_local(skeleton_, slot_, rotations, translations, positions_.data(), globals_.data());
  const Eigen::Vector3d bend_axis = globals_[hips_] * rest_right_;
  for (int side = 0; side < 2; ++side) {
    Foot& foot = feet_[side];
    const Eigen::Vector3d& free_ankle = positions_[foot.ankle];
    const Eigen::Vector3d& free_point = positions_[foot.toe];
    const Quat& free_orientation = globals_[foot.ankle];
    const Eigen::Vector3d& source_point = source_feet[side].point;
    const Quat& source_orientation = source_feet[side].orientation;
    if (!started_) {
      foot.target = free_point;
      foot.orientation = free_orientation;
    } else {
      // The target moves as the source's foot moves since the last frame.
      foot.target += source_point - foot.last_source.point;
      foot.orientation = (source_orientation * foot.last_source.orientation.conjugate() * foot.orientation).normalized();
    }
    foot.last_source = source_feet[side];
    const bool down = contact[side] && options_.legs[side];
    if (down && !foot.active) {
      // A contact starts: the pin starts where the foot is shown now (the edit's own foot, or the
      // pose still easing out of the last contact), so it starts without a jump.
      foot.target = free_point + foot.weight * (foot.target - free_point);
      foot.orientation = quat_slerp(free_orientation, foot.orientation, foot.weight);
    }
    foot.active = down;
    foot.ramp = std::clamp(foot.ramp + (down ? step_ : -step_), 0.0, 1.0);
    foot.weight = foot.ramp * foot.ramp * (3.0 - 2.0 * foot.ramp);
    if (foot.weight <= 0.0) continue;

    // The ankle goes where the held point, turned with the foot, puts it.
    const Quat goal_orientation = quat_slerp(free_orientation, foot.orientation, foot.weight);
    const Eigen::Vector3d goal = free_point + foot.weight * (foot.target - free_point) - goal_orientation * foot.toe_offset;
    const LegPose leg{positions_[foot.thigh], positions_[foot.knee], free_ankle, globals_[foot.thigh], globals_[foot.knee]};
    const LegSolution solved = solve_two_bone_ik(leg, goal, bend_axis);
    const int parent = skeleton_.joints[foot.thigh].parent;
    rotations[foot.thigh] = (globals_[parent].conjugate() * solved.hip_rotation).normalized();
    rotations[foot.knee] = (solved.hip_rotation.conjugate() * solved.knee_rotation).normalized();
    rotations[foot.ankle] = (solved.knee_rotation.conjugate() * goal_orientation).normalized();
  }
  started_ = true;
}

Result<Clip> fix_feet(const Clip& edit, const Clip& source, const FeatureSettings& settings, const FootFixOptions& options,
                      const std::string& source_name) {
  return fix_feet(edit, source, source, std::vector<double>(std::max(0, edit.num_frames), 0.0), settings, options, source_name);
}

Result<Clip> fix_feet(const Clip& edit, const Clip& a, const Clip& b, const std::vector<double>& b_weight, const FeatureSettings& settings,
                      const FootFixOptions& options, const std::string& source_name) {
  for (const Clip* c : {&a, &b})
    if (edit.num_frames != c->num_frames || !edit.skeleton.same_hierarchy(c->skeleton))
      return error_at(source_name, "the foot fix needs the edit and its sources on one skeleton with the same frames");
  if (static_cast<int>(b_weight.size()) != edit.num_frames) return error_at(source_name, "the foot fix needs a blend weight per frame");
  Result<ClipFeatures> fa = extract_clip_features(a, settings);
  if (!fa) return located(source_name, fa.status()).error();
  const bool two = &a != &b;
  Result<ClipFeatures> fb = two ? extract_clip_features(b, settings) : fa;
  if (!fb) return located(source_name, fb.status()).error();
  Result<FootFix> fix = FootFix::create(edit.skeleton, settings, edit.frame_time, options, source_name);
  if (!fix) return fix.status().error();
  FootFix& x = fix.value();
  Clip out = edit;
  const int joints = edit.num_joints();
  std::array<FootFix::FootState, 2> source{}, last_a{}, last_b{};
  for (int f = 0; f < edit.num_frames; ++f) {
    const std::size_t i = static_cast<std::size_t>(f);
    const double w = b_weight[i];
    const std::array<FootFix::FootState, 2> now_a = x.feet_of(&a.rotations[i * joints], a.translations.data() + i * a.num_translated);
    const std::array<FootFix::FootState, 2> now_b =
        two ? x.feet_of(&b.rotations[i * joints], b.translations.data() + i * b.num_translated) : now_a;
    for (int side = 0; side < 2; ++side) {
      if (f == 0 || !two) {  // one source: its own feet, as a live stream gives them
        source[side] = now_a[side];
        continue;
      }
      // The transition's foot moves by the weighted motions of the two clips' feet.
      source[side].point += (1.0 - w) * (now_a[side].point - last_a[side].point) + w * (now_b[side].point - last_b[side].point);
      const Quat turn_a = now_a[side].orientation * last_a[side].orientation.conjugate();
      const Quat turn_b = now_b[side].orientation * last_b[side].orientation.conjugate();
      source[side].orientation = (quat_slerp(turn_a, turn_b, w) * source[side].orientation).normalized();
    }
    last_a = now_a;
    last_b = now_b;
    const ClipFeatures& c = w < 0.5 ? fa.value() : fb.value();
    x.push(&out.rotations[i * joints], out.translations.data() + i * out.num_translated, source,
           {c.contact[2 * i] != 0, c.contact[2 * i + 1] != 0});
  }
  return out;
}

}  // namespace decouple
