#pragma once
// The paper's networks as LibTorch modules. Includes <torch/torch.h>: include this header only from
// train/*.cpp and the training tests, never from a header that many files include.
//
// Shapes: poses [batch, pose_dim] (unit quaternions, w x y z per joint, raw), features
// [batch, feature_dim] (normalised with the training statistics), codes [batch, hidden].

#include "data/experiment.h"

#include <torch/torch.h>

#include <string>

namespace decouple::train {

/// `x` corrupted as `c` says, drawing from LibTorch's global generator (seeded by the run).
torch::Tensor corrupt(const torch::Tensor& x, const Corruption& c);

struct AutoencoderOptions {
  int64_t inputs = 120;  ///< pose dimension
  int64_t hidden = 300;  ///< code size (the benchmark set: 300, 150, 50, 15)
};

/// Denoising autoencoder: code = tanh(W_e x + b_e), reconstruction = W_d code + b_d (linear output,
/// so the decoder can reach any quaternion component). Submodules "encoder" and "decoder".
struct DenoisingAutoencoderImpl : torch::nn::Module {
  explicit DenoisingAutoencoderImpl(const AutoencoderOptions& options);
  torch::Tensor encode(const torch::Tensor& poses);
  torch::Tensor decode(const torch::Tensor& codes);
  /// decode(encode(x)); corruption is the caller's (it applies only in training).
  torch::Tensor forward(const torch::Tensor& poses);

  AutoencoderOptions options;
  torch::nn::Linear encoder{nullptr}, decoder{nullptr};
};
TORCH_MODULE(DenoisingAutoencoder);

struct CorrelationOptions {
  int64_t inputs = 19;    ///< feature dimension
  int64_t hidden = 300;   ///< hidden layer
  int64_t outputs = 300;  ///< the autoencoder's code size
};

/// Correlation network: features -> tanh(hidden) -> tanh(code). The code layer is tanh because the
/// autoencoder's codes are. Submodules "input" and "hidden".
struct CorrelationNetImpl : torch::nn::Module {
  explicit CorrelationNetImpl(const CorrelationOptions& options);
  torch::Tensor forward(const torch::Tensor& features);
  /// forward in training: a share `dropout` of the hidden units zeroed (the rest scaled by
  /// 1 / (1 - dropout)), drawn from LibTorch's generator.
  torch::Tensor forward_dropping(const torch::Tensor& features, double dropout);

  CorrelationOptions options;
  torch::nn::Linear input{nullptr}, hidden{nullptr};
};
TORCH_MODULE(CorrelationNet);

/// The stacked network: the correlation network's two layers, then the autoencoder's decoder
/// (two hidden layers). Built from trained parts, whose weights it copies. Submodules "input",
/// "hidden", "decoder".
struct StackedNetImpl : torch::nn::Module {
  StackedNetImpl(const CorrelationNet& correlation, const DenoisingAutoencoder& autoencoder);
  torch::Tensor forward(const torch::Tensor& features);
  /// forward with the correlation part's hidden units dropped, as CorrelationNet's.
  torch::Tensor forward_dropping(const torch::Tensor& features, double dropout);

  torch::nn::Linear input{nullptr}, hidden{nullptr}, decoder{nullptr};
};
TORCH_MODULE(StackedNet);

/// Mean over frames and joints of the angle (degrees) between predicted and true rotations, each
/// prediction normalised to a unit quaternion first. Both [frames, 4 * joints].
double mean_joint_angle_error_deg(const torch::Tensor& predicted, const torch::Tensor& truth);

}  // namespace decouple::train
