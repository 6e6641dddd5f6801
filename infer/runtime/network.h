#pragma once
// The runtime network: the stacked network of the model file evaluated with Eigen, one frame at a
// time (streaming, allocation-free) or many frames at once (matrix products over the batch).
// Immutable once built, so one Network serves any number of streams.

#include "runtime/model_file.h"

#include <Eigen/Core>

#include <memory>
#include <vector>

namespace decouple {

class Network {
 public:
  using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

  /// Builds from a decoded model file (shapes were checked by decode_model).
  static std::shared_ptr<const Network> from(const ModelData& model);

  int input_dim() const { return static_cast<int>(mean_.size()); }
  int output_dim() const { return static_cast<int>(layers_.back().bias.size()); }

  /// Per-stream scratch buffers, sized once; a stream owns one.
  struct Workspace {
    Eigen::VectorXf input;
    std::vector<Eigen::VectorXf> outputs;
  };
  Workspace make_workspace() const;

  /// One frame: `features` [input_dim] raw (this normalises them with the training statistics),
  /// `out` [output_dim] the raw network output (unnormalised quaternion components). Does not
  /// allocate.
  void run(const float* features, float* out, Workspace& workspace) const noexcept;

  /// Many frames: `features` [frames, input_dim] raw, returns [frames, output_dim].
  RowMatrix run_batch(const RowMatrix& features) const;

 private:
  struct Layer {
    Eigen::MatrixXf weight;  // [out, in]
    RowMatrix weight_t;      // [in, out], for batches: Y = X * W^T with both row-major
    Eigen::VectorXf bias;    // [out]
    bool tanh = false;
  };
  std::vector<Layer> layers_;
  Eigen::VectorXf mean_, inv_std_;
};

/// Reruns the model's reference inputs and returns the largest absolute difference from the
/// LibTorch outputs stored beside them.
double reference_error(const ModelData& model, const Network& network);

}  // namespace decouple
