#pragma once
// Splitting a take too long to hold (a 20-minute capture is 144,000 frames at 120 Hz): two
// streaming passes over its BVH file, in memory that does not grow with the take's length but for
// the floor estimate's 8 bytes a frame.
//  1. The floor: the FloorContact height of every frame, whose 5th percentile is the floor the
//     whole-clip split estimates (features/clip_features.h). Only the values up to the toes of
//     each line are read (BvhLineReader::only_joints); pass 2 checks every value.
//  2. The layers, as a live session computes them (runtime/live_session.h, on that floor):
//     features frame by frame, the network on four frames at once (the same outputs), with the
//     foot fix's whole-clip look-ahead kept by holding an ease's worth of frames (0.1 s) back. A
//     second thread formats and writes the layers' BVH lines as their frames are done.
// The files are those of `decouple split` for the same take, to rounding (the tests hold them to
// 1e-6 against the whole-clip split).

#include "decoupling/layers.h"
#include "motion/bvh.h"
#include "runtime/clip_split.h"
#include "runtime/decoupler.h"
#include "runtime/foot_fix.h"

#include <string>
#include <vector>

namespace decouple {

struct TakeSplitOptions {
  ActivityFilter filter;
  bool foot_fix = true;                  ///< mechanics keeps the take's planted feet (runtime/foot_fix.h)
  ActorConstants actor;                  ///< the actor's constant per joint (runtime/actor_constants.h), or empty for none
  bool finger_posture_from_take = true;  ///< SplitSettings::finger_posture_from_take
};

/// Where each output goes: the files of a split folder (runtime/clip_split.h), and the output
/// folder the user named, for messages.
struct TakeSplitFiles : SplitFiles {
  std::string shown_folder;
};

struct TakeSplit {
  int frames = 0;
  double floor_height = 0.0;            ///< file units
  std::vector<JointActivity> activity;  ///< per joint, as activity_summary gives it
  std::vector<int> global_joints;       ///< root and hips: O in every layer
  double speed = 0.0;                   ///< how fast it moves: motion_speed of its mean motion features (runtime/actor.h)
};

/// Whether `take` can be split by split_take: it is on the model's hierarchy (Decoupler::
/// check_skeleton) and its rest pose stands upright, which a stream measures the actor on (the
/// whole-clip split can also measure a crouching rest pose's actor on the motion). The error says
/// which.
Status take_split_applies(const Decoupler& model, const BvhHeader& take, const std::string& source);

/// Splits `take` (opened, at its first frame) in the two passes above. Errors name the take's file
/// and line, or the output file.
Result<TakeSplit> split_take(const Decoupler& model, BvhFileReader& take, const TakeSplitOptions& options, const TakeSplitFiles& files);

}  // namespace decouple
