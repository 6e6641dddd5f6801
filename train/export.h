#pragma once
// Building a model file's contents from a trained stacked network. Includes LibTorch (through
// modules.h): train/*.cpp, the training tests and the runtime benchmark only.

#include "modules.h"
#include "runtime/model_file.h"

#include <string>
#include <vector>

namespace decouple::train {

/// What the model file says besides the weights.
struct ExportInfo {
  std::vector<std::string> joint_names;
  std::vector<int> joint_parents;
  std::vector<std::string> pose_joints;
  FeatureSettings features;
  std::vector<float> feature_mean, feature_std;  ///< [feature_dim] training statistics
  std::string description;
};

/// The model file contents for `net`: its weights by name, the normalisation, and the reference
/// inputs `reference_features` ([n, feature_dim], raw) with LibTorch's outputs for them.
ModelData model_data(StackedNet& net, const ExportInfo& info, const torch::Tensor& reference_features);

}  // namespace decouple::train
