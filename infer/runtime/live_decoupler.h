#pragma once
// Live decoupling: one pose in, its two layers out, as a capture system delivers frames. This is
// what `decouple stream` runs, and what a program embedding the runtime (a game engine, a capture
// tool) uses directly. Eigen only.

#include "features/feature_extractor.h"
#include "runtime/actor_constants.h"
#include "runtime/decoupler.h"

#include <cmath>
#include <optional>
#include <string>
#include <vector>

namespace decouple {

class LiveDecoupler {
 public:
  /// A stream of poses on `skeleton` (the model's hierarchy: Decoupler::check_skeleton; bone
  /// lengths may differ) at `frame_time` seconds per frame. `floor_height` is the floor along the
  /// model's up axis in file units; without one the stream takes the FloorContact height of its
  /// first frame (the offline split estimates it over the whole clip, which a stream cannot see). The
  /// actor's size comes from the rest pose, which must stand upright. Errors name `source`.
  /// The model is shared, not copied: one Decoupler serves any number of LiveDecouplers.
  static Result<LiveDecoupler> create(const Decoupler& model, const Skeleton& skeleton, double frame_time,
                                      std::optional<double> floor_height, const ActivityFilter& filter, const std::string& source);

  /// One frame. `rotations` [joints] local unit quaternions and `translations` one per joint with
  /// position channels, in skeleton order (the Clip layout of one frame). Writes every joint's B'
  /// to `mechanics` and E* to `expression` ([joints] each, may be null to skip one); the root and
  /// hips are O in both, as in ClipLayers. Does not allocate.
  void push(const Quat* rotations, const Eigen::Vector3d* translations, Quat* mechanics, Quat* expression) noexcept;

  /// The first step of push alone: the features of the next frame of the stream into `out`
  /// [the network's input size], to run through model.network() elsewhere, e.g. several frames at
  /// once (Network::run_frames), then given to layers. contact() then tells this frame's feet.
  /// Does not allocate.
  void features(const Quat* rotations, const Eigen::Vector3d* translations, float* out) noexcept;

  /// The last step of push alone: the layers of one pose from a raw network output `pose`
  /// ([model output size], unnormalised quaternion components in the pose layout) computed
  /// elsewhere, e.g. by another engine running the same network (the benchmark runs LibTorch's).
  /// Same outputs as push; frames go in their order, since the posture joints' running means
  /// (set_posture_joints) take each one in. `frame_features` are the frame's features (from
  /// features()), which an actor calibrated on several takes follows (set_actor); null: that
  /// actor's overall constant on this frame, as for an actor of one take. Does not allocate.
  void layers(const Quat* rotations, const float* pose, Quat* mechanics, Quat* expression, const float* frame_features = nullptr) noexcept;

  /// After a push or layers: the network's body mechanics B of the frame, `rotations` (that
  /// frame's input) with every predicted joint replaced by its prediction, renormalised as
  /// ClipLayers::network is. `out` [joints]. Does not allocate.
  void network_pose(const Quat* rotations, Quat* out) const noexcept;
  /// After a push or layers: the activity A of every joint ([joints]; 0 for the root and hips, as
  /// ClipLayers::activity holds it). Does not allocate.
  void activity(float* out) const noexcept;

  /// Removes an actor's constant from every frame's residual before the activity filter
  /// (split_joints): `actor` C_j per skeleton joint (runtime/actor_constants.h: frame by frame from
  /// the frame's features when it follows the motion), or empty for none.
  void set_actor(const ActorConstants& actor);
  /// Joints (skeleton indices; the root and hips are ignored) whose constant is the take's own
  /// posture: the running mean of their raw residual over the frames so far, this one included,
  /// in place of the actor's (split_clip's `posture_joints`, so a stream and the whole-clip split
  /// agree). Empty for none; reset() starts the means again.
  void set_posture_joints(const std::vector<int>& joints);

  /// Starts a new take: forgets the feature history (velocities, contacts, air time) and the
  /// posture joints' means. A floor taken from the first frame is taken again from the next one.
  void reset();

  /// The floor in use (file units); before the first push of a stream without a given floor, NaN.
  double floor_height() const { return floor_known_ ? extractor_.floor_height() : std::nan(""); }
  /// The actor's standing height the features are normalised by (file units).
  double actor_height() const { return extractor_.actor_height(); }
  long frames() const { return frames_; }
  /// Whether foot 0 (left) or 1 (right) was on the ground in the last pushed frame (the
  /// features' footsteps, filtered): what runtime/foot_fix.h pins a stream's feet by.
  bool contact(int foot) const { return extractor_.contact(foot); }

 private:
  LiveDecoupler(const Decoupler& model, FeatureExtractor extractor) : model_(model), extractor_(std::move(extractor)) {}

  Decoupler model_;  // shares the immutable model and network
  FeatureExtractor extractor_;
  Network::Workspace workspace_;
  ActivityFilter filter_;
  bool fixed_floor_ = false, floor_known_ = false;
  long frames_ = 0;
  int joints_ = 0;
  std::vector<int> pose_joints_;  // pose layout entry k -> skeleton joint
  std::vector<float> features_, pose_;
  std::vector<Quat> originals_, predictions_, actor_inverse_;  // the last [pose joints], or empty
  ActorConstants actor_;                                       // when it follows the motion (else in actor_inverse_)
  std::vector<Quat> actor_frame_;                              // [skeleton joints] its C_j of the frame
  std::vector<double> actor_weights_;                          // [takes] actor_at's scratch
  std::vector<int> posture_;                                   // pose layout entries of the posture joints
  std::vector<RunningRotationMean> posture_means_;             // one per posture_ entry
  std::vector<JointLayers> joint_layers_;
};

}  // namespace decouple
