#pragma once
// Full-batch optimisation helpers and scaled conjugate gradient (Moller 1993, the method of MATLAB's
// trainscg, which the paper used). Includes LibTorch: train/*.cpp and training tests only.

#include <torch/torch.h>

#include <functional>

namespace decouple::train {

/// All parameters of `module` as one flat vector (a copy), in named_parameters() order.
torch::Tensor flat_parameters(torch::nn::Module& module);
/// Writes a flat vector back into `module`'s parameters (sizes must match).
void set_flat_parameters(torch::nn::Module& module, const torch::Tensor& flat);
/// The parameters' gradients as one flat vector (zeros where a gradient is undefined).
torch::Tensor flat_gradients(torch::nn::Module& module);

/// A full-batch objective at weights `w` (flat): returns the loss and, when `gradient` is not null,
/// writes dE/dw there (same shape as w).
using Objective = std::function<double(const torch::Tensor& w, torch::Tensor* gradient)>;

/// Scaled conjugate gradient on a flat weight vector. Each step() is one iteration of Moller's
/// algorithm: a curvature estimate along the search direction by a finite difference of gradients
/// (step sigma / |p|), a Levenberg-Marquardt-like scale lambda that keeps the quadratic model
/// positive definite, and a comparison of actual and predicted decrease that accepts or rejects the
/// step. A trial point whose loss is not finite is rejected like a bad step.
class ScaledConjugateGradient {
 public:
  ScaledConjugateGradient(Objective objective, torch::Tensor w0, double sigma = 5e-5, double lambda = 5e-7);

  /// One iteration; returns the loss at the (possibly unchanged) current weights.
  double step();
  const torch::Tensor& weights() const { return w_; }
  double loss() const { return loss_; }
  /// Norm of the current gradient (training stops below min_gradient).
  double gradient_norm() const { return r_.norm().item<double>(); }

  /// The whole state, for checkpoints: resuming from it continues bit for bit.
  void save(torch::serialize::OutputArchive& archive) const;
  void load(torch::serialize::InputArchive& archive);

 private:
  Objective objective_;
  torch::Tensor w_, p_, r_;
  double sigma_, lambda_, lambda_bar_ = 0.0, delta_ = 0.0, loss_ = 0.0;
  bool success_ = true;
  int64_t k_ = 1;
};

}  // namespace decouple::train
