#pragma once
// A live split, the one place it is built: frames on the input's rig in, each frame's layers on
// that rig out, as `decouple stream` writes them and as the streaming take split (runtime/
// take_split.h) and a program embedding the runtime read them. Per frame: the rig's pose mapped
// onto the model's skeleton (a mapping decided beforehand, or none on the model's hierarchy), its
// features and the network's body mechanics (LiveDecoupler), the layers, the foot fix on B', and
// the layers mapped back to the rig.
//
// A session may hold frames back (`latency_frames`): the foot fix then looks as far ahead as the
// whole-clip fix_feet does (wanted_ahead, up to an ease), so with a latency of at least the
// look-ahead and the offline split's floor a session gives what split_whole_clip gives. It may
// also run the network on several frames at once (`group`), which changes the speed only: the
// outputs are those of one frame at a time. Eigen only.

#include "runtime/clip_split.h"
#include "runtime/decoupler.h"
#include "runtime/foot_fix.h"
#include "runtime/live_decoupler.h"

#include <array>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace decouple {

/// Which layers a session makes on the rig (each costs a mapping back per frame on another rig).
struct LiveLayers {
  bool mechanics = true, expression = true, network = false;
};

struct LiveSessionOptions {
  ActivityFilter filter;
  bool foot_fix = true;  ///< B' keeps the input's planted feet
  /// The floor along the model's up axis in model units (the offline split's, for its answer);
  /// without one the session takes its first frame's lower toe.
  std::optional<double> floor;
  int latency_frames = 0;  ///< frames held back before they come out (0: each comes out as it goes in)
  int group = 1;           ///< frames whose network runs at once, 1 to Network::kMaxFrames (more latency, same outputs)
  LiveLayers layers;
  ActorConstants actor;  ///< the actor's constant per model joint (runtime/actor_constants.h), or empty for none
  /// The fingers' posture from the take so far (SplitSettings::finger_posture_from_take).
  bool finger_posture_from_take = true;
};

/// One frame's layers as it comes out of a session; the pointers live until the next push.
struct LiveFrame {
  long index = 0;                                 ///< frame number in the take, from 0
  const Quat* input = nullptr;                    ///< [rig joints] the frame as it went in
  const Eigen::Vector3d* translations = nullptr;  ///< the rig's translations (Clip layout of one frame), every layer's
  const Quat* mechanics = nullptr;                ///< [rig joints] B', feet fixed; null unless LiveLayers::mechanics
  const Quat* expression = nullptr;               ///< [rig joints] E*; null unless LiveLayers::expression
  const Quat* network = nullptr;                  ///< [rig joints] B; null unless LiveLayers::network
  const float* activity = nullptr;                ///< [model joints] A (0 for the root and hips)
  const Quat* expression_model = nullptr;         ///< [model joints] E* on the model's skeleton (for summaries)
  const float* features = nullptr;                ///< [model features] the frame's features (one row of ClipFeatures::values)
};

/// Whether poses on `rig` go through a mapping before a live session can split them: the rig is
/// not the model's hierarchy, or `request` names joints.
bool live_needs_mapping(const Decoupler& model, const Skeleton& rig, const MapRequest& request);

/// The mapping of a live session on another rig (Decoupler::on_model's): the saved one when
/// `request` holds it (`decouple map --save-map`; `first` may then have no frames), else decided
/// from `first`, the stream's first frames (a second of motion reads the twists; the offline split
/// decides from the whole clip, so a saved mapping is how a stream gives split's answer).
Result<RigMapping> live_mapping(const Decoupler& model, const Clip& first, const MapRequest& request, const std::string& source);

class LiveSession {
 public:
  using Sink = std::function<void(const LiveFrame&)>;

  /// A session for poses on `rig` at `frame_time` seconds per frame. `mapping` takes the rig onto
  /// the model's skeleton (Decoupler::on_model's), or is empty when the rig has the model's
  /// hierarchy. Each frame that comes out goes to `sink`, in order. Errors name `source`.
  static Result<LiveSession> create(const Decoupler& model, const Skeleton& rig, double frame_time, std::optional<RigMapping> mapping,
                                    const LiveSessionOptions& options, Sink sink, const std::string& source);

  /// One frame on the rig: `rotations` [rig joints] local unit quaternions, `translations` the
  /// Clip layout of one frame. Frames whose look-ahead is complete come out through the sink (none
  /// while the latency fills). Allocates nothing once the session is made (but for the sink's own work).
  void push(const Quat* rotations, const Eigen::Vector3d* translations);
  /// The end of the take: every frame still held comes out. The next push starts a new take.
  void finish();

  long frames_in() const { return pushed_; }
  long frames_out() const { return released_; }
  /// The floor in use, model units (NaN before the first push of a session that takes its first frame's).
  double floor_height() const { return live_.floor_height(); }
  double actor_height() const { return live_.actor_height(); }
  const std::optional<RigMapping>& mapping() const { return mapping_; }
  /// Frames the foot fix looks ahead: an ease's worth, at most the latency.
  int look_ahead() const { return ahead_; }

 private:
  // A frame between push and sink: its input, its layers and what it asks of the foot fix.
  struct Held {
    std::vector<Quat> rig_rotations, model_rotations, mechanics, expression, network;
    std::vector<Eigen::Vector3d> rig_translations, model_translations;
    std::vector<float> features, pose, activity;
    std::array<bool, 2> contact{};
    std::array<FootFix::FootState, 2> feet{};
    std::array<double, 2> wanted{};
  };
  LiveSession(const Decoupler& model, LiveDecoupler live) : model_(model), live_(std::move(live)) {}
  Held& at(long frame) { return held_[static_cast<std::size_t>(frame % static_cast<long>(held_.size()))]; }
  void run_pending();
  void release(long g, long last);

  Decoupler model_;  // shares the immutable model and network
  LiveDecoupler live_;
  std::optional<RigMapping> mapping_;
  RigMapping::Workspace workspace_;
  std::optional<FootFix> fix_;
  Network::Workspace network_workspace_;
  LiveSessionOptions options_;
  Sink sink_;
  Axis up_ = Axis::Y;
  int delay_ = 0, ahead_ = 0;
  long pushed_ = 0, processed_ = 0, released_ = 0;
  std::vector<Held> held_;
  std::vector<const float*> feature_rows_;
  std::vector<float*> pose_rows_;
  std::vector<Quat> identity_, out_mechanics_, out_expression_, out_network_;
  std::vector<Eigen::Vector3d> out_translations_;
};

}  // namespace decouple
