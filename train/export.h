#pragma once
// Building a model file's contents from a trained stacked network. Includes LibTorch (through
// modules.h): train/*.cpp, the training tests and the runtime benchmark only.

#include "data/dataset.h"
#include "modules.h"
#include "runtime/model_file.h"

#include <functional>

#include <string>
#include <vector>

namespace decouple::train {

/// What the model file says besides the weights.
struct ExportInfo {
  Skeleton skeleton;  ///< the training set's skeleton with its first clip's rest pose
  std::vector<std::string> pose_joints;
  FeatureSettings features;
  std::vector<float> feature_mean, feature_std;  ///< [feature_dim] training statistics
  std::string description;
};

/// The model file contents for `net`: its weights by name, the normalisation, and the reference
/// inputs `reference_features` ([n, feature_dim], raw) with LibTorch's outputs for them.
ModelData model_data(StackedNet& net, const ExportInfo& info, const torch::Tensor& reference_features);

/// Writes the model file of `net`, trained on the neutral set `neutral` with feature settings
/// `features`, to `path` atomically: up to 8 frames spread over the set become its reference
/// inputs, and the file is loaded back by the runtime and its references checked before it is
/// written (a TrainError otherwise). `description` goes into the file; `log` (may be empty) gets
/// one line with the size and the reference error. Returns `path`.
std::string write_model_file(StackedNet& net, const PreparedSet& neutral, const FeatureSettings& features, const std::string& description,
                             const std::string& path, bool float16, const std::function<void(const std::string&)>& log);

}  // namespace decouple::train
