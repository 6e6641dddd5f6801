#include "runtime/decoupler.h"

#include "core/file_io.h"
#include "features/clip_features.h"
#include "motion/rest_pose.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <utility>

namespace decouple {

Result<Decoupler> Decoupler::load(const std::string& path, const NetworkOptions& options) {
  Result<std::string> bytes = read_file(path);
  if (!bytes) return Error{bytes.message()};
  return from_bytes(bytes.value(), path, options);
}

Result<Decoupler> Decoupler::from_bytes(std::string_view bytes, const std::string& source, const NetworkOptions& options) {
  Result<ModelData> m = decode_model(bytes, source);
  if (!m) return Error{m.message()};
  Decoupler d;
  d.model_ = std::make_shared<const ModelData>(std::move(m).value());
  d.network_ = Network::from(*d.model_, options);
  d.reference_error_ = decouple::reference_error(*d.model_, *d.network_);
  const double tolerance = reference_tolerance(d.model_->storage, d.network_->precision());
  if (!(d.reference_error_ <= tolerance))
    return error_at(source, "the model's reference outputs differ from the runtime's by " + std::to_string(d.reference_error_) +
                                " (more than " + std::to_string(tolerance) + ")");
  return d;
}

Status Decoupler::check_skeleton(const Skeleton& s, const std::string& source) const {
  const ModelData& m = *model_;
  std::string differences;
  int count = 0;
  auto note = [&](const std::string& what) {
    if (count++ < 8) differences += (differences.empty() ? "" : "; ") + what;
  };
  const std::vector<Joint>& model = m.skeleton.joints;
  const int n = std::max<int>(s.size(), m.skeleton.size());
  for (int j = 0; j < n; ++j) {
    if (j >= s.size()) {
      note("missing " + quoted(model[j].name));
    } else if (j >= m.skeleton.size()) {
      note("extra " + quoted(s.joints[j].name));
    } else if (s.joints[j].name != model[j].name) {
      note(quoted(s.joints[j].name) + " where the model has " + quoted(model[j].name));
    } else if (s.joints[j].parent != model[j].parent) {
      note(quoted(s.joints[j].name) + " has another parent");
    }
  }
  if (count == 0) return Status::success();
  if (count > 8) differences += "; and " + std::to_string(count - 8) + " more";
  return error_at(source, "the clip's skeleton is not the model's: " + differences);
}

namespace {
// Mean angles (radians) below which the model keeps a joint at rest, and above which a rig moves it.
// (The network puts a joint it never saw move within a degree or two of rest.)
bool leg_or_hips(const std::string& name) {
  const std::string role = joint_role(name);
  return role == "hips" || role.find("upper leg") != std::string::npos || role.find("lower leg") != std::string::npos ||
         role.find("foot") != std::string::npos;
}
constexpr int kCalibrationFrames = 2000;

}  // namespace

Status Decoupler::check_body(const Skeleton& s, const std::string& source) const {
  const Axis up = model_->features.up;
  const RestPoseFacts facts = rest_pose_facts(s, up);
  if (!(facts.height > 0)) return error_at(source, "the rig's rest pose has no height (its bones have length 0)");
  const std::vector<Eigen::Vector3d> rest = rest_positions(s);
  int head = -1;
  for (int j = 0; j < s.size(); ++j) {
    const std::string role = joint_role(s.joints[j].name);
    if (role == "head") head = j;
    // A lower leg's OFFSET is its thigh, a foot's its shin.
    const bool leg_bone = role.find("lower leg") != std::string::npos || role.find("foot") != std::string::npos;
    if (leg_bone && s.joints[j].offset.norm() < 0.02 * facts.height)
      return error_at(source, "the rig's bone to " + quoted(s.joints[j].name) + " has length " + std::to_string(s.joints[j].offset.norm()) +
                                  ": a leg needs a thigh and a shin to be read");
  }
  if (head >= 0 && (rest[head] - rest[facts.hips_joint]).norm() < 0.1 * facts.height)
    return error_at(source, "the rig's spine from the hips to " + quoted(s.joints[head].name) + " has no length");
  // A model trained on a rig whose zero pose lies folded (experiments/styles' Bandai model) read
  // its training clips that way: only a model whose own rest pose stands asks it of a clip.
  if (!facts.upright && rest_pose_facts(model_->skeleton, up).upright)
    return error_at(source, "the rig's rest pose does not stand along the model's up axis (hips " +
                                std::to_string(static_cast<int>(std::lround(100 * facts.hips_height / facts.height))) +
                                "% of its height above its lowest point; a standing body has them between its feet and head)");
  return Status::success();
}

namespace {
constexpr double kModelAtRest = 3.0 * kRadiansPerDegree, kRigMoves = 10.0 * kRadiansPerDegree;
}  // namespace

Result<ModelClip> Decoupler::on_model(const Clip& clip, const MapRequest& request, const std::string& source) const {
  if (request.joints.empty() && check_skeleton(clip.skeleton, source).ok()) {
    DECOUPLE_RETURN_IF_ERROR(check_body(clip.skeleton, source));
    return ModelClip{clip, std::nullopt};
  }
  if (!model_->has_rest_pose)
    return error_at(source,
                    "the clip is not on the model's skeleton, and this model file (format 1) has no rest pose to map it onto; "
                    "export the model again (decouple-train export RUN)");
  Result<JointMap> map = map_joints(model_->skeleton, clip.skeleton, source, request.joints);
  if (!map) return map.status().error();
  if (request.frozen) {  // made before, on the whole clip: every decision is in it
    Result<RigMapping> restored = RigMapping::restore(model_->skeleton, map.value(), clip.skeleton, *request.frozen, source);
    if (!restored) return restored.status().error();
    DECOUPLE_RETURN_IF_ERROR(check_body(restored.value().skeleton(), source));
    Clip mapped = restored.value().to_model(clip);
    return ModelClip{std::move(mapped), std::move(restored).value()};
  }
  Result<RigMapping> made = RigMapping::make(model_->skeleton, model_->features.up, map.value(), clip, request.rig, source);
  if (!made) return made.status().error();
  DECOUPLE_RETURN_IF_ERROR(check_body(made.value().skeleton(), source));
  Clip mapped = made.value().to_model(clip);

  // A joint the model keeps at rest (CMU's clavicles never move in its training clips) cannot
  // take a rig's motion there: the model would call all of it expressive. When the rig moves such
  // a joint (Mixamo's shoulders carry part of the arm's lift), the model's joint stays at rest and
  // its child takes the whole turn; the rig's joint passes through edits unchanged. The user's
  // joint map has the last word.
  // A rig that is the model's skeleton (up to names, order, units, leaf joints) is the native
  // path's clip already: nothing below may change its split.
  if (made.value().direct()) return ModelClip{std::move(mapped), std::move(made).value()};
  Result<std::vector<Quat>> b = predict(mapped, source);
  if (!b) return b.status().error();
  {
    const int joints = mapped.num_joints();
    std::vector<JointPair> pairs = request.joints;
    for (const std::string& name : model_->pose_joints) {
      const int j = mapped.skeleton.find(name);
      if (j <= 0 || made.value().rig_joint(j) < 0 || leg_or_hips(name)) continue;  // the mapping needs those
      if (std::any_of(request.joints.begin(), request.joints.end(), [&](const JointPair& p) { return p.model == name; })) continue;
      // Only a joint whose child can take the turn (a mapped child joint).
      const std::vector<int> children = mapped.skeleton.children(j);
      if (std::none_of(children.begin(), children.end(), [&](int c) { return made.value().rig_joint(c) >= 0; })) continue;
      double predicted = 0, rig = 0;
      for (int f = 0; f < mapped.num_frames; ++f) {
        predicted += quat_angle(b.value()[static_cast<std::size_t>(f) * joints + j]);
        rig += quat_angle(mapped.rotation(f, j));
      }
      const double n = std::max(1, mapped.num_frames);
      if (predicted / n < kModelAtRest && rig / n > kRigMoves) pairs.push_back({name, "", ""});
    }
    if (pairs.size() > request.joints.size()) {
      map = map_joints(model_->skeleton, clip.skeleton, source, pairs);
      if (!map) return map.status().error();
      made = RigMapping::make(model_->skeleton, model_->features.up, map.value(), clip, request.rig, source);
      if (!made) return made.status().error();
      mapped = made.value().to_model(clip);
      b = predict(mapped, source);  // the features may have moved with the joints left at rest
      if (!b) return b.status().error();
    }
  }
  RigMapping& mapping = made.value();
  if (mapping.twist_from_motion()) {
    // The rig's zero pose says nothing of how its bones twist (nor, for a joint with no bone to
    // aim, of its frame at all), so what it leaves open is matched to the model's own body
    // mechanics: the mean residual B^-1 O of each predicted joint (its twist about the bone, or
    // the whole rotation) goes. Parents first: a joint's rotation depends on its parent's mapping.
    const int joints = mapped.num_joints();
    const int step = std::max(1, mapped.num_frames / kCalibrationFrames);
    std::vector<Quat> residual(static_cast<std::size_t>(mapped.num_frames / step + 1)), frame(joints);
    std::vector<Eigen::Vector3d> root(1);
    RigMapping::Workspace workspace = mapping.make_workspace();
    for (int j = 1; j < joints; ++j) {
      const RigMapping::Open open = mapping.open(j);
      if (open == RigMapping::Open::kNothing ||
          std::find(model_->pose_joints.begin(), model_->pose_joints.end(), mapped.skeleton.joints[j].name) == model_->pose_joints.end())
        continue;
      // At most kCalibrationFrames frames, evenly spread: the means settle long before that.
      int count = 0;
      for (int f = 0; f < clip.num_frames; f += step, ++count) {
        const std::size_t i = static_cast<std::size_t>(f);
        mapping.to_model_frame(&clip.rotations[i * clip.num_joints()], clip.translations.data() + i * clip.num_translated, frame.data(),
                               root.data(), workspace);
        residual[count] = b.value()[i * joints + j].conjugate() * frame[j];
      }
      const Eigen::Vector3d& axis = mapping.twist_axis(j);
      mapping.turn(j, open == RigMapping::Open::kTwist ? Quat(Eigen::AngleAxisd(mean_twist(residual.data(), count, 1, axis), axis))
                                                       : mean_rotation(residual.data(), count));
    }
    mapped = mapping.to_model(clip);
  }
  return ModelClip{std::move(mapped), std::move(made).value()};
}

Result<std::vector<Quat>> Decoupler::predict(const Clip& clip, const std::string& source) const {
  DECOUPLE_RETURN_IF_ERROR(check_skeleton(clip.skeleton, source));
  Result<ClipFeatures> f = extract_clip_features(clip, model_->features);
  if (!f) return located(source, f.status().error());
  return run_network(clip, f.value());
}

Result<std::vector<Quat>> Decoupler::predict(const Clip& clip, const ClipFeatures& features, const std::string& source) const {
  DECOUPLE_RETURN_IF_ERROR(check_skeleton(clip.skeleton, source));
  if (features.frames != clip.num_frames || features.dimension != network_->input_dim())
    return error_at(source, "the features do not belong to the clip or the model (" + std::to_string(features.frames) + " frames of " +
                                std::to_string(features.dimension) + " values)");
  return run_network(clip, features);
}

std::vector<Quat> Decoupler::run_network(const Clip& clip, const ClipFeatures& features) const {
  const Network::RowMatrix x = Eigen::Map<const Network::RowMatrix>(features.values.data(), features.frames, features.dimension);
  const Network::RowMatrix y = network_->run_batch(x);
  std::vector<int> index;  // pose layout -> skeleton joint
  for (const std::string& name : model_->pose_joints) index.push_back(clip.skeleton.find(name));
  std::vector<Quat> out = clip.rotations;
  const int joints = clip.num_joints();
  for (int fr = 0; fr < clip.num_frames; ++fr)
    for (std::size_t k = 0; k < index.size(); ++k) {
      const float* q = &y(fr, 4 * static_cast<Eigen::Index>(k));
      out[static_cast<std::size_t>(fr) * joints + index[k]] = quat_normalize(Quat(q[0], q[1], q[2], q[3]));
    }
  return out;
}

Result<ClipLayers> Decoupler::split(const Clip& clip, const std::string& source, const ActivityFilter& filter) const {
  Result<std::vector<Quat>> b = predict(clip, source);
  if (!b) return Error{b.message()};
  const std::vector<int> global = global_joints(clip.skeleton);
  return split_clip(clip, b.value(), global, filter);
}

std::vector<int> Decoupler::global_joints(const Skeleton& skeleton) const {
  std::vector<int> global;
  for (int j = 0; j < skeleton.size(); ++j)
    if (std::find(model_->pose_joints.begin(), model_->pose_joints.end(), skeleton.joints[j].name) == model_->pose_joints.end())
      global.push_back(j);
  return global;
}

std::vector<std::pair<std::string, int>> ModelClip::rig_names(const Skeleton& rig) const {
  std::vector<std::pair<std::string, int>> names;
  if (!mapping) return names;
  for (int j = 0; j < clip.num_joints(); ++j)
    if (const int r = mapping->rig_joint(j); r >= 0) names.emplace_back(rig.joints[r].name, j);
  return names;
}

void ModelClip::keep_unedited(Clip& edit, const Clip& input, const std::vector<char>& edited) const {
  assert(edit.num_frames == input.num_frames && edit.num_joints() == input.num_joints());
  const int joints = input.num_joints();
  for (int j = 0; j < static_cast<int>(edited.size()); ++j) {
    const int r = rig_joint(j);
    if (edited[j] || r < 0) continue;
    for (int f = 0; f < input.num_frames; ++f) edit.rotations[static_cast<std::size_t>(f) * joints + r] = input.rotation(f, r);
  }
}

}  // namespace decouple
