#include "export.h"

#include "checkpoint.h"
#include "run_record.h"
#include "runtime/decoupler.h"
#include "train_error.h"

namespace decouple::train {

ModelData model_data(StackedNet& net, const ExportInfo& info, const torch::Tensor& reference_features) {
  net->eval();
  ModelData m;
  m.skeleton = info.skeleton;
  m.pose_joints = info.pose_joints;
  m.features = info.features;
  m.description = info.description;
  m.layers = {"input", "hidden", "decoder"};
  m.activations = {"tanh", "tanh", "linear"};
  auto tensor = [](const std::string& name, const torch::Tensor& t) {
    const torch::Tensor c = t.detach().to(torch::kFloat32).contiguous();
    NamedTensor out;
    out.name = name;
    for (std::int64_t d : c.sizes()) out.shape.push_back(static_cast<std::uint32_t>(d));
    out.data.assign(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
    return out;
  };
  // Weights by their register_module names, so the loader checks them by name and shape.
  for (const auto& p : net->named_parameters()) m.tensors.push_back(tensor(p.key(), p.value()));
  const torch::Tensor mean = torch::tensor(info.feature_mean), stddev = torch::tensor(info.feature_std);
  m.tensors.push_back(tensor("features.mean", mean));
  m.tensors.push_back(tensor("features.std", stddev));
  torch::Tensor y;
  {
    torch::NoGradGuard no_grad;
    y = net->forward((reference_features - mean.unsqueeze(0)) / stddev.unsqueeze(0));
  }
  m.tensors.push_back(tensor("reference.features", reference_features));
  m.tensors.push_back(tensor("reference.poses", y));
  return m;
}

std::string write_model_file(StackedNet& net, const PreparedSet& neutral, const FeatureSettings& features, const std::string& description,
                             const std::string& path, bool float16, const std::function<void(const std::string&)>& log) {
  ExportInfo info{neutral.skeleton, neutral.joint_names, features, neutral.feature_stats.mean, neutral.feature_stats.stddev, description};
  // References: a few frames spread over the set, raw.
  std::vector<std::int64_t> rows;
  for (int f = 0; f < neutral.frames && rows.size() < 8; f += std::max(1, neutral.frames / 8)) rows.push_back(f);
  const torch::Tensor all =
      torch::from_blob(const_cast<float*>(neutral.features.data()), {neutral.frames, neutral.feature_dim()}, torch::kFloat32);
  const ModelData m = model_data(net, info, all.index_select(0, torch::tensor(rows, torch::kInt64)));
  const std::string bytes = encode_model(m, float16 ? WeightStorage::kFloat16 : WeightStorage::kFloat32);
  const Decoupler check = value_or_throw(Decoupler::from_bytes(bytes, path));
  write_or_throw(path, bytes);
  if (log) log("model " + path + ": " + std::to_string(bytes.size()) + " bytes, reference error " + json_number(check.reference_error()));
  return path;
}

}  // namespace decouple::train
