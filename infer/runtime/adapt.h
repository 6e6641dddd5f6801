#pragma once
// A small per-person adaptation of the network (issue 26: "a small per-actor adaptation of the
// network, if plain offsets fall short"): the output layer of the stacked network refitted to one
// person's neutral takes, the rest of the network as trained. A neutral take has no expression, so
// its body mechanics is its own pose O; the output layer is a linear map of the last hidden layer,
// so the refit is a ridge regression, solved in closed form, that pulls the output toward O and
// the weights toward the model's. What it can follow that a constant offset (runtime/actor.h)
// cannot: a person's pose that changes with the gait the hidden units encode (an arm swing wider
// or an elbow straighter than the training people's). The result is an ordinary model file, so
// every command, the stream, Python and Blender take it. Eigen only.

#include "core/result.h"
#include "runtime/clip_split.h"
#include "runtime/decoupler.h"
#include "runtime/model_file.h"

#include <string>
#include <vector>

namespace decouple {

struct AdaptSettings {
  /// The ridge weight per frame that holds the output layer's weights to the model's (the
  /// penalty is strength * frames * |W - W_model|^2 against the summed squared output error over
  /// the takes' frames, in raw output units): larger keeps more of the model. The bias moves
  /// freely: it is the person's constant, what a calibration removes. 0.03 was chosen on the
  /// shipped recipe's first draw of subject folds (experiments/generalisation/adapt.md): weaker
  /// fits the take's own noise, stronger keeps the training people's arms.
  double strength = 0.03;
};

/// What adapt_model did, for its report.
struct AdaptReport {
  long frames = 0;             ///< takes' frames fitted
  double before_deg = 0.0;     ///< mean angle between B and O over those frames and the pose joints, before
  double after_deg = 0.0;      ///< the same with the adapted output layer
  double weight_change = 0.0;  ///< |W - W_model| / |W_model| (Frobenius) of the output layer
  /// Per take, the model joints it says nothing of that a rig joint plays: held more than
  /// kMaxPostureDeg (runtime/actor.h) off the model's prediction throughout, as a calibration
  /// leaves them out; they keep the model's output.
  std::vector<std::vector<std::string>> left_out;
  /// adapt_clips only: the takes (indices) that do not look neutral as a calibration judges them
  /// (not_neutral_takes, runtime/actor.h), with each take's activity once the person's constants
  /// are removed; a busy take teaches the person's model its gestures as mechanics.
  std::vector<int> not_neutral;
  std::vector<double> activity;
};

/// `model`'s file data with its last layer refitted to `takes` (whole-clip splits of neutral takes
/// of one person with `model`, e.g. split_whole_clip; their mapped clips on the model's skeleton
/// are the targets, their features the inputs). The last layer's raw output is 4 quaternion
/// components (w x y z) per pose joint, whose length the runtime normalises away: each target is
/// O's rotation with the sign and length of the model's own output for that joint and frame; a
/// joint no rig joint plays, or one the take holds more than kMaxPostureDeg off the model
/// throughout (AdaptReport::left_out), asks for the model's own output. The
/// reference outputs are recomputed, in `storage`'s rounding, so the file checks as any other;
/// `description` replaces the model's. Error, naming `source`, when there are no frames, the
/// settings are not finite and positive, or the solve is not finite.
Result<ModelData> adapt_model(const Decoupler& model, const std::vector<const ClipSplit*>& takes, const AdaptSettings& settings,
                              WeightStorage storage, const std::string& description, const std::string& source,
                              AdaptReport* report = nullptr);

/// adapt_model on whole-clip splits of `clips` (neutral takes of one person on any rig, mapped as
/// `request` says; `names` name them in errors and in the description), with the model's own
/// weight storage. The description is the model's with the takes and the strength added; `filter`
/// is the one the takes are judged neutral by (AdaptReport::not_neutral). What `decouple adapt`
/// and Python's Model.adapt run.
Result<ModelData> adapt_clips(const Decoupler& model, const std::vector<Clip>& clips, const std::vector<std::string>& names,
                              const MapRequest& request, const AdaptSettings& settings, const ActivityFilter& filter,
                              const std::string& source, AdaptReport* report = nullptr);

/// The report's warnings, one line each (no prefix): a joint left out of a take, a take that does
/// not look neutral; `names` name the takes.
std::vector<std::string> adapt_warnings(const AdaptReport& report, const std::vector<std::string>& names);

}  // namespace decouple
