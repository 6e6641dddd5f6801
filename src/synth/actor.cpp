#include "synth/actor.h"

#include <cmath>

namespace decouple::synth {
namespace {

const std::vector<Channel> kRootChannels = {Channel::Xposition, Channel::Yposition, Channel::Zposition,
                                            Channel::Zrotation, Channel::Yrotation, Channel::Xrotation};
const std::vector<Channel> kZyx = {Channel::Zrotation, Channel::Yrotation, Channel::Xrotation};

}  // namespace

Skeleton make_cmu_skeleton(const ActorShape& a) {
  const double h = a.stature_cm;
  const double leg = a.leg_scale * h, arm = a.arm_scale * h, torso = a.torso_scale * h, width = a.width_scale * h;
  Skeleton s;
  auto add = [&](const std::string& name, const std::string& parent, Eigen::Vector3d offset) {
    Joint j;
    j.name = name;
    j.parent = parent.empty() ? -1 : s.find(parent);
    j.offset = offset;
    j.channels = parent.empty() ? kRootChannels : kZyx;
    s.joints.push_back(j);
  };
  auto end_site = [&](Eigen::Vector3d offset) { s.joints.back().end_site = offset; };

  add("Hips", "", Eigen::Vector3d::Zero());
  // CMU puts each joint at the start of its bone: a joint's OFFSET is its parent bone.
  // Legs splay 20 degrees out in the rest pose, as in CMU's ASF bind pose.
  const double splay = 20.0 * kRadiansPerDegree;
  for (double side : {1.0, -1.0}) {
    const std::string L = side > 0 ? "Left" : "Right";
    add(side > 0 ? "LHipJoint" : "RHipJoint", "Hips", Eigen::Vector3d::Zero());
    // Pelvis bone: from the root (pelvis centre) to the hip joint centre.
    add(L + "UpLeg", side > 0 ? "LHipJoint" : "RHipJoint", Eigen::Vector3d(side * 0.055 * width, -0.060 * h, 0.020 * h));
    const Eigen::Vector3d down_out(side * std::sin(splay), -std::cos(splay), 0.0);
    add(L + "Leg", L + "UpLeg", 0.245 * leg * down_out);                                       // thigh
    add(L + "Foot", L + "Leg", 0.246 * leg * down_out);                                        // shank
    add(L + "ToeBase", L + "Foot", Eigen::Vector3d(side * 0.004 * h, -0.030 * h, 0.085 * h));  // ankle to ball
    end_site(Eigen::Vector3d(0.0, 0.0, 0.040 * h));                                            // toes
  }
  add("LowerBack", "Hips", Eigen::Vector3d::Zero());
  add("Spine", "LowerBack", Eigen::Vector3d(0, 0.080 * torso, -0.004 * torso));
  add("Spine1", "Spine", Eigen::Vector3d(0, 0.080 * torso, -0.002 * torso));
  const Eigen::Vector3d thorax(0, 0.080 * torso, 0.0);
  add("Neck", "Spine1", thorax);
  add("Neck1", "Neck", Eigen::Vector3d(0, 0.050 * torso, 0.004 * torso));
  add("Head", "Neck1", Eigen::Vector3d(0, 0.050 * torso, -0.002 * torso));
  end_site(Eigen::Vector3d(0, 0.079 * torso, 0.0));
  for (double side : {1.0, -1.0}) {
    const std::string L = side > 0 ? "Left" : "Right";
    const std::string T = side > 0 ? "LThumb" : "RThumb";
    add(L + "Shoulder", "Spine1", thorax);
    add(L + "Arm", L + "Shoulder", Eigen::Vector3d(side * 0.120 * width, -0.010 * h, -0.005 * h));  // clavicle
    const Eigen::Vector3d out(side, 0.0, 0.0);                                                      // arms straight out in the rest pose
    add(L + "ForeArm", L + "Arm", 0.186 * arm * out);                                               // upper arm
    add(L + "Hand", L + "ForeArm", 0.146 * arm * out);                                              // forearm
    add(L + "FingerBase", L + "Hand", 0.045 * arm * out);                                           // wrist to knuckles
    add(L + "HandIndex1", L + "FingerBase", 0.020 * arm * out);
    end_site(0.020 * arm * out);
    add(T, L + "Hand", 0.045 * arm * out);
    end_site(Eigen::Vector3d(side * 0.014 * arm, 0.0, 0.014 * arm));
  }
  // The order above is CMU's file order: Hips, left leg, right leg, spine and head, left arm,
  // right arm (a test compares the hierarchy with the real clips').
  return s;
}

double standing_height(const Skeleton& s) {
  auto len = [&](const char* name) { return s.joints[s.find(name)].offset.norm(); };
  auto y = [&](const char* name) { return s.joints[s.find(name)].offset.y(); };
  const double sole_to_root = -y("LeftToeBase") + len("LeftFoot") + len("LeftLeg") - y("LeftUpLeg");
  const double root_to_top = y("Spine") + y("Spine1") + y("Neck") + y("Neck1") + y("Head") + s.joints[s.find("Head")].end_site->y();
  return sole_to_root + root_to_top;
}

}  // namespace decouple::synth
