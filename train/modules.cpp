#include "modules.h"

namespace decouple::train {

torch::Tensor corrupt(const torch::Tensor& x, const Corruption& c) {
  if (c.level <= 0.0) return x;
  switch (c.kind) {
    case CorruptionKind::kMask:
      return x * (torch::rand_like(x) >= c.level).to(x.dtype());
    case CorruptionKind::kGaussian:
      return x + c.level * torch::randn_like(x);
    case CorruptionKind::kNone:
      break;
  }
  return x;
}

DenoisingAutoencoderImpl::DenoisingAutoencoderImpl(const AutoencoderOptions& o) : options(o) {
  encoder = register_module("encoder", torch::nn::Linear(o.inputs, o.hidden));
  decoder = register_module("decoder", torch::nn::Linear(o.hidden, o.inputs));
}

torch::Tensor DenoisingAutoencoderImpl::encode(const torch::Tensor& poses) { return torch::tanh(encoder(poses)); }
torch::Tensor DenoisingAutoencoderImpl::decode(const torch::Tensor& codes) { return decoder(codes); }
torch::Tensor DenoisingAutoencoderImpl::forward(const torch::Tensor& poses) { return decode(encode(poses)); }

CorrelationNetImpl::CorrelationNetImpl(const CorrelationOptions& o) : options(o) {
  input = register_module("input", torch::nn::Linear(o.inputs, o.hidden));
  hidden = register_module("hidden", torch::nn::Linear(o.hidden, o.outputs));
}

torch::Tensor CorrelationNetImpl::forward(const torch::Tensor& features) { return torch::tanh(hidden(torch::tanh(input(features)))); }
torch::Tensor CorrelationNetImpl::forward_dropping(const torch::Tensor& features, double dropout) {
  return torch::tanh(hidden(torch::dropout(torch::tanh(input(features)), dropout, true)));
}

namespace {
torch::nn::Linear copy_of(const torch::nn::Linear& from) {
  torch::nn::Linear to(from->options);
  torch::NoGradGuard no_grad;
  to->weight.copy_(from->weight);
  to->bias.copy_(from->bias);
  return to;
}
}  // namespace

StackedNetImpl::StackedNetImpl(const CorrelationNet& correlation, const DenoisingAutoencoder& autoencoder) {
  input = register_module("input", copy_of(correlation->input));
  hidden = register_module("hidden", copy_of(correlation->hidden));
  decoder = register_module("decoder", copy_of(autoencoder->decoder));
}

torch::Tensor StackedNetImpl::forward(const torch::Tensor& features) { return decoder(torch::tanh(hidden(torch::tanh(input(features))))); }
torch::Tensor StackedNetImpl::forward_dropping(const torch::Tensor& features, double dropout) {
  return decoder(torch::tanh(hidden(torch::dropout(torch::tanh(input(features)), dropout, true))));
}

double mean_joint_angle_error_deg(const torch::Tensor& predicted, const torch::Tensor& truth) {
  torch::NoGradGuard no_grad;
  const auto p = predicted.reshape({-1, 4});
  const auto t = truth.reshape({-1, 4});
  const auto unit = p / p.norm(2, 1, true).clamp_min(1e-12);
  const auto dot = (unit * t).sum(1).abs().clamp_max(1.0);
  return (2.0 * torch::acos(dot)).mean().item<double>() * 180.0 / kPi;
}

}  // namespace decouple::train
