#pragma once
// Decoupling clips with a model: dynamics features -> network -> body mechanics B -> the layers
// (decoupling/layers.h). Eigen only: this is what deployment links.

#include "decoupling/layers.h"
#include "runtime/network.h"

#include <memory>
#include <string>

namespace decouple {

class Decoupler {
 public:
  /// Loads and verifies a model file (its reference outputs must reproduce within `tolerance`;
  /// float16 files are checked to 5e-3).
  static Result<Decoupler> load(const std::string& path);
  static Result<Decoupler> from_bytes(std::string_view bytes, const std::string& source);

  const ModelData& model() const { return *model_; }
  const Network& network() const { return *network_; }
  /// Largest difference between the runtime and LibTorch on the embedded references.
  double reference_error() const { return reference_error_; }

  /// Success when `skeleton` has the model's hierarchy (joint names and parents; bone lengths may
  /// differ). Otherwise the message names `source` and the joints that differ.
  Status check_skeleton(const Skeleton& skeleton, const std::string& source) const;

  /// The network's body mechanics for every frame: [frames * joints] local rotations, unit
  /// quaternions (renormalised), O's rotation for the joints the network does not predict.
  Result<std::vector<Quat>> predict(const Clip& clip, const std::string& source) const;

  /// predict, then the layers.
  Result<ClipLayers> split(const Clip& clip, const std::string& source, const ActivityFilter& filter = {}) const;

 private:
  std::shared_ptr<const ModelData> model_;
  std::shared_ptr<const Network> network_;
  double reference_error_ = 0.0;
};

}  // namespace decouple
