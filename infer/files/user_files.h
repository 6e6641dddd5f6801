#pragma once
// The files a user gives the runtime besides clips and models, read and written in one place for
// the command line and the Python module: joint maps (how a rig maps onto the model's skeleton,
// `--joint-map`, README "Decoupling your own clips") and actor calibrations (`decouple calibrate`,
// `--actor`, runtime/actor.h). Both are YAML; every error names the file, line and key.

#include "runtime/actor.h"
#include "runtime/decoupler.h"

#include <functional>
#include <string>
#include <vector>

namespace decouple {

class ConfigMap;  // config/config_reader.h

/// Reads a joint map (`--joint-map FILE`, YAML): `joints` (model joint: rig joint, "" to leave a
/// model joint at rest), `rest` (auto, zero-pose, from-motion), `units` (model units per rig unit,
/// 0 = from the actor's height), `up` (auto, x, -x, y, -y, z, -z: the rig's world up), and what
/// joint_map_yaml adds. "" gives the empty request (everything found from the rig).
Result<MapRequest> read_joint_map(const std::string& path);
/// The same from the file's text (`source` names it in messages).
Result<MapRequest> parse_joint_map(const std::string& text, const std::string& source);
/// A joint map that holds all of mapping `m` of a clip (named `clip`) onto `model`: the joints,
/// its rest, units, the offline split's `floor` (model units), and a `mapping:` section with every
/// decision (RigMapping::frozen), which read_joint_map gives back as MapRequest::frozen.
std::string joint_map_yaml(const Skeleton& model, const Skeleton& rig, const RigMapping& m, double floor, const std::string& clip);

/// The YAML text of an actor calibration: model checksum, rig, per judged joint the offset in
/// degrees and as a quaternion (w, x, y, z, every bit) with its spread, and the takes.
std::string actor_yaml(const ActorCalibration& actor);
/// Reads what actor_yaml wrote; joints in the file's order (load_actor puts them in the model's).
Result<ActorCalibration> read_actor(const std::string& path);
/// The same from the file's text (`source` names it in messages).
Result<ActorCalibration> parse_actor(const std::string& text, const std::string& source);
/// What a split removes of the actor for a clip named `clip` on `rig`, from the calibration file
/// `path` ("" = none: empty): per model joint C_j (identity where the file has none) and, from a
/// calibration on several takes, the takes' keys (runtime/actor_constants.h); checked against
/// `model` and the rig (check_actor).
Result<ActorConstants> load_actor(const std::string& path, const Decoupler& model, const Skeleton& rig, const std::string& clip);

/// split_whole_clip with the performer's calibration file `actor` ("" for none) read and checked
/// for `input`'s rig (load_actor); `settings.actor` is replaced by the file's constants. When the
/// clip moves unlike every calibration take (unlike_every_take), `warn` (if set) gets one line
/// naming `source`.
Result<ClipSplit> split_with_actor(const Decoupler& model, Clip input, const MapRequest& request, const std::string& actor,
                                   SplitSettings settings, const std::string& source,
                                   const std::function<void(const std::string&)>& warn = nullptr);

/// `count` finite numbers from the YAML list at `key` of `map`; errors name the file and line.
Result<std::vector<double>> numbers_at(ConfigMap& map, const std::string& key, std::size_t count);

}  // namespace decouple
