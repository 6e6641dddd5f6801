#include "runtime/adapt.h"

#include "core/quaternion.h"
#include "runtime/actor.h"
#include "runtime/network.h"

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <sstream>

namespace decouple {

namespace {

using RowMatrixD = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Frames a take's rows are gathered in: bounds the scratch of a long take to a few megabytes.
constexpr int kChunkFrames = 2048;

// The output layer's raw rows and what a take asks of them: per frame the last hidden layer (and a
// 1 for the bias) and the difference between the target and the layer's output.
struct Rows {
  RowMatrixD inputs;    // [frames, hidden + 1]
  RowMatrixD residual;  // [frames, outputs]
  double angle_sum = 0.0;
};

// The skeleton joint of each pose joint of `take`, or -1 where the take says nothing of it: no rig
// joint plays it (the mapped clip holds no capture there), or the take holds it off throughout
// (held_off_throughout, as calibrate_actor leaves it out); those keep the model's output. The
// names of the latter go to `left_out`.
std::vector<int> fitted_joints(const ClipSplit& take, const ModelData& m, std::vector<std::string>& left_out) {
  std::vector<int> joints;
  for (const std::string& name : m.pose_joints) {
    const int j = take.mapped.clip.skeleton.find(name);
    const bool played = j >= 0 && take.mapped.rig_joint(j) >= 0;
    const bool held_off = played && held_off_throughout(take_mean_residual(take, j));
    if (held_off) left_out.push_back(name);
    joints.push_back(played && !held_off ? j : -1);
  }
  return joints;
}

// Rows of `frames` frames of `take` from `first`, with the output layer (`weight` [out, in], `bias`);
// `joints` from fitted_joints (a -1 asks for the layer's own output).
Rows take_rows(const ClipSplit& take, const Network& hidden, const Eigen::MatrixXd& weight, const Eigen::VectorXd& bias,
               const std::vector<int>& joints, int first, int frames) {
  const int dim = take.features.dimension;
  const Network::RowMatrix x =
      Eigen::Map<const Network::RowMatrix>(take.features.values.data() + static_cast<std::size_t>(first) * dim, frames, dim);
  const Network::RowMatrix h = hidden.run_batch(x);
  Rows rows;
  rows.inputs.resize(frames, h.cols() + 1);
  rows.inputs.leftCols(h.cols()) = h.cast<double>();
  rows.inputs.col(h.cols()).setOnes();
  const RowMatrixD y = (rows.inputs.leftCols(h.cols()) * weight.transpose()).rowwise() + bias.transpose();
  rows.residual = RowMatrixD::Zero(frames, y.cols());
  for (int f = 0; f < frames; ++f)
    for (std::size_t k = 0; k < joints.size(); ++k) {
      if (joints[k] < 0) continue;
      const Eigen::Index c = 4 * static_cast<Eigen::Index>(k);
      const Eigen::Vector4d out = y.row(f).segment<4>(c).transpose();
      const Quat& o = take.mapped.clip.rotation(first + f, joints[k]);
      Eigen::Vector4d target(o.w(), o.x(), o.y(), o.z());
      // The runtime normalises the output and q and -q are one rotation: the target keeps the
      // output's length and hemisphere, so only its direction is asked to change.
      const double length = out.norm();
      if (target.dot(out) < 0) target = -target;
      target *= length;
      rows.residual.row(f).segment<4>(c) = (target - out).transpose();
      rows.angle_sum += length > 0 ? 2.0 * std::acos(std::min(1.0, std::abs(target.dot(out)) / (length * length))) : 0.0;
    }
  return rows;
}

}  // namespace

Result<ModelData> adapt_model(const Decoupler& model, const std::vector<const ClipSplit*>& takes, const AdaptSettings& settings,
                              WeightStorage storage, const std::string& description, const std::string& source, AdaptReport* report) {
  if (!std::isfinite(settings.strength) || settings.strength <= 0)
    return error_at(source, "the adaptation strength must be a finite number above 0");
  const ModelData& m = model.model();
  ModelData body = m;  // every layer but the output layer: the last hidden layer's activations
  body.layers.pop_back();
  body.activations.pop_back();
  const std::shared_ptr<const Network> hidden = Network::from(body);
  const NamedTensor& w = *m.find(m.layers.back() + ".weight");
  const NamedTensor& b = *m.find(m.layers.back() + ".bias");
  const int outputs = static_cast<int>(w.shape[0]), inputs = static_cast<int>(w.shape[1]);
  const Eigen::MatrixXd weight = Eigen::Map<const Network::RowMatrix>(w.data.data(), outputs, inputs).cast<double>();
  const Eigen::VectorXd bias = Eigen::Map<const Eigen::VectorXf>(b.data.data(), outputs).cast<double>();

  Eigen::MatrixXd gram = Eigen::MatrixXd::Zero(inputs + 1, inputs + 1), cross = Eigen::MatrixXd::Zero(inputs + 1, outputs);
  long frames = 0, cells = 0;
  double before = 0.0;
  std::vector<std::vector<int>> fitted;
  std::vector<std::vector<std::string>> left_out(takes.size());
  for (const ClipSplit* take : takes) {
    if (!take->mapped.clip.skeleton.same_hierarchy(m.skeleton) || take->features.dimension != hidden->input_dim() ||
        take->features.frames != take->mapped.clip.num_frames)
      return error_at(source, "a take was not split with this model");
    fitted.push_back(fitted_joints(*take, m, left_out[fitted.size()]));
    const std::vector<int>& joints = fitted.back();
    cells += static_cast<long>(std::count_if(joints.begin(), joints.end(), [](int j) { return j >= 0; })) * take->features.frames;
    for (int first = 0; first < take->features.frames; first += kChunkFrames) {
      const int n = std::min(kChunkFrames, take->features.frames - first);
      const Rows rows = take_rows(*take, *hidden, weight, bias, fitted.back(), first, n);
      gram.selfadjointView<Eigen::Lower>().rankUpdate(rows.inputs.transpose());
      cross.noalias() += rows.inputs.transpose() * rows.residual;
      before += rows.angle_sum;
      frames += n;
    }
  }
  if (frames == 0 || cells == 0) return error_at(source, "no frames to adapt to");
  gram = gram.selfadjointView<Eigen::Lower>();
  gram.diagonal().head(inputs).array() += settings.strength * static_cast<double>(frames);
  gram(inputs, inputs) += 1e-9 * static_cast<double>(frames);  // the bias is free; this only keeps the solve defined
  const Eigen::MatrixXd delta = gram.ldlt().solve(cross);      // [inputs + 1, outputs]
  if (!delta.allFinite()) return error_at(source, "the adaptation has no finite solution (takes whose features are not finite?)");

  ModelData adapted = m;
  NamedTensor& aw = *adapted.find(m.layers.back() + ".weight");
  NamedTensor& ab = *adapted.find(m.layers.back() + ".bias");
  const Eigen::MatrixXd new_weight = weight + delta.topRows(inputs).transpose();
  const Eigen::VectorXd new_bias = bias + delta.row(inputs).transpose();
  // Rounded as the file will store them, so the reference outputs below are the file's.
  auto stored = [&](double v) {
    return storage == WeightStorage::kFloat16 ? half_to_float(float_to_half(static_cast<float>(v))) : static_cast<float>(v);
  };
  for (int o = 0; o < outputs; ++o) {
    for (int i = 0; i < inputs; ++i) aw.data[static_cast<std::size_t>(o) * inputs + i] = stored(new_weight(o, i));
    ab.data[static_cast<std::size_t>(o)] = stored(new_bias(o));
  }
  const std::shared_ptr<const Network> net = Network::from(adapted);
  const NamedTensor& ref_in = *adapted.find("reference.features");
  NamedTensor& ref_out = *adapted.find("reference.poses");
  const Network::RowMatrix refs =
      net->run_batch(Eigen::Map<const Network::RowMatrix>(ref_in.data.data(), ref_in.shape[0], ref_in.shape[1]));
  std::copy(refs.data(), refs.data() + refs.size(), ref_out.data.begin());
  adapted.description = description;

  if (report) {
    report->frames = frames;
    report->left_out = left_out;
    report->before_deg = before / static_cast<double>(cells) * kDegreesPerRadian;
    double after = 0.0;
    const Eigen::MatrixXd aw_d = Eigen::Map<const Network::RowMatrix>(aw.data.data(), outputs, inputs).cast<double>();
    const Eigen::VectorXd ab_d = Eigen::Map<const Eigen::VectorXf>(ab.data.data(), outputs).cast<double>();
    for (std::size_t t = 0; t < takes.size(); ++t)
      for (int first = 0; first < takes[t]->features.frames; first += kChunkFrames)
        after += take_rows(*takes[t], *hidden, aw_d, ab_d, fitted[t], first, std::min(kChunkFrames, takes[t]->features.frames - first))
                     .angle_sum;
    report->after_deg = after / static_cast<double>(cells) * kDegreesPerRadian;
    report->weight_change = (new_weight - weight).norm() / std::max(1e-12, weight.norm());
  }
  // How fast each take moves, so that a split warns of a clip unlike every one (kAdaptationSpeeds);
  // a model adapted again keeps the new takes' only. Last: adding a tensor moves the others, which
  // `aw`, `ab` and `ref_out` refer to.
  if (!actor_motion_columns(m.features).empty()) {
    NamedTensor speeds{std::string(kAdaptationSpeeds), {static_cast<std::uint32_t>(takes.size())}, {}};
    for (const ClipSplit* take : takes) speeds.data.push_back(static_cast<float>(motion_speed(take_motion(*take, model))));
    if (NamedTensor* kept = adapted.find(kAdaptationSpeeds))
      *kept = std::move(speeds);
    else
      adapted.tensors.push_back(std::move(speeds));
  }
  return adapted;
}

Result<ModelData> adapt_clips(const Decoupler& model, const std::vector<Clip>& clips, const std::vector<std::string>& names,
                              const MapRequest& request, const AdaptSettings& settings, const ActivityFilter& filter,
                              const std::string& source, AdaptReport* report) {
  if (clips.size() != names.size()) return error_at(source, "give one name per take");
  std::vector<ClipSplit> splits;
  std::string listed;
  for (std::size_t t = 0; t < clips.size(); ++t) {
    Result<ClipSplit> s = split_whole_clip(model, clips[t], request, SplitSettings{filter, false, {}}, names[t]);
    if (!s) return s.status().error();
    splits.push_back(std::move(s).value());
    listed += (listed.empty() ? "" : ", ") + std::filesystem::path(names[t]).filename().string();
  }
  std::vector<const ClipSplit*> held;
  for (const ClipSplit& s : splits) held.push_back(&s);
  const ModelData& m = model.model();
  std::ostringstream strength;
  strength << settings.strength;
  Result<ModelData> adapted =
      adapt_model(model, held, settings, m.storage,
                  m.description + "; adapted to " + listed + " (decouple adapt, strength " + strength.str() + ")", source, report);
  if (!adapted || !report) return adapted;
  // Judged as a calibration judges its takes; takes on two rigs are not compared.
  if (Result<ActorCalibration> c = calibrate_actor(model, held, names, filter); c.ok()) {
    for (const CalibrationTake& t : c.value().takes) report->activity.push_back(t.activity);
    for (const NotNeutralTake& n : not_neutral_takes(c.value())) report->not_neutral.push_back(n.take);
  }
  return adapted;
}

std::vector<std::string> adapt_warnings(const AdaptReport& report, const std::vector<std::string>& names) {
  std::vector<std::string> lines;
  for (std::size_t t = 0; t < report.left_out.size() && t < names.size(); ++t)
    for (const std::string& joint : report.left_out[t])
      lines.push_back(names[t] + ": " + joint + " is more than " + std::to_string(static_cast<int>(kMaxPostureDeg)) +
                      " degrees from the model's prediction throughout the take (a flipped or mislabelled segment, or a take "
                      "that is not neutral); the model's own output kept for it");
  for (const int t : report.not_neutral) {
    std::ostringstream activity;
    activity.precision(2);
    activity << std::fixed << report.activity[static_cast<std::size_t>(t)];
    lines.push_back(names[static_cast<std::size_t>(t)] + " does not look neutral (activity " + activity.str() +
                    " once the person's constants are removed): adapt to neutral takes only (walks, stands, turns)");
  }
  return lines;
}

}  // namespace decouple
