#include "optimizers.h"

#include <cmath>

namespace decouple::train {

torch::Tensor flat_parameters(torch::nn::Module& module) {
  std::vector<torch::Tensor> parts;
  for (const auto& p : module.parameters()) parts.push_back(p.detach().reshape({-1}));
  return torch::cat(parts).clone();
}

void set_flat_parameters(torch::nn::Module& module, const torch::Tensor& flat) {
  torch::NoGradGuard no_grad;
  int64_t at = 0;
  for (auto& p : module.parameters()) {
    const int64_t n = p.numel();
    p.copy_(flat.slice(0, at, at + n).view_as(p));
    at += n;
  }
  TORCH_CHECK(at == flat.numel(), "flat parameter vector has ", flat.numel(), " values, the module ", at);
}

torch::Tensor flat_gradients(torch::nn::Module& module) {
  std::vector<torch::Tensor> parts;
  for (const auto& p : module.parameters())
    parts.push_back(p.grad().defined() ? p.grad().reshape({-1}) : torch::zeros({p.numel()}, p.options()));
  return torch::cat(parts).clone();
}

ScaledConjugateGradient::ScaledConjugateGradient(Objective objective, torch::Tensor w0, double sigma, double lambda)
    : objective_(std::move(objective)), w_(std::move(w0)), sigma_(sigma), lambda_(lambda) {
  torch::Tensor g = torch::zeros_like(w_);
  loss_ = objective_(w_, &g);
  r_ = -g;
  p_ = r_.clone();
}

double ScaledConjugateGradient::step() {
  auto dot = [](const torch::Tensor& a, const torch::Tensor& b) { return (a * b).sum().item<double>(); };
  const double p2 = dot(p_, p_);
  if (p2 == 0.0) return loss_;  // at a stationary point
  const double p_norm = std::sqrt(p2);
  if (success_) {
    // Curvature along p from a finite difference of gradients.
    const double sigma_k = sigma_ / p_norm;
    torch::Tensor g_plus = torch::zeros_like(w_);
    objective_(w_ + sigma_k * p_, &g_plus);
    const torch::Tensor s = (g_plus + r_) / sigma_k;  // r = -E'(w)
    delta_ = dot(p_, s);
  }
  double delta = delta_ + (lambda_ - lambda_bar_) * p2;  // lambda_bar_ is 0 after a success
  if (delta <= 0.0) {                                    // make the Hessian estimate positive definite
    lambda_bar_ = 2.0 * (lambda_ - delta / p2);
    delta = -delta + lambda_ * p2;
    lambda_ = lambda_bar_;
  }
  // Kept scaled: after a rejected step the next iteration adds only the increase of lambda
  // (lambda - lambda_bar), as in Moller's step 3.
  delta_ = delta;
  const double mu = dot(p_, r_);
  const double alpha = mu / delta;
  const torch::Tensor w_new = w_ + alpha * p_;
  const double loss_new = objective_(w_new, nullptr);
  // Comparison of the actual decrease with the quadratic model's prediction.
  double Delta = 2.0 * delta * (loss_ - loss_new) / (mu * mu);
  if (!std::isfinite(loss_new) || !std::isfinite(Delta)) Delta = -1.0;
  if (Delta >= 0.0) {
    w_ = w_new;
    torch::Tensor g = torch::zeros_like(w_);
    loss_ = objective_(w_, &g);
    const torch::Tensor r_new = -g;
    lambda_bar_ = 0.0;
    success_ = true;
    if (k_ % w_.numel() == 0) {
      p_ = r_new.clone();  // restart
    } else {
      const double beta = (dot(r_new, r_new) - dot(r_new, r_)) / mu;
      p_ = r_new + beta * p_;
    }
    r_ = r_new;
    if (Delta >= 0.75) lambda_ = lambda_ / 4.0;
    ++k_;
  } else {
    lambda_bar_ = lambda_;
    success_ = false;
  }
  if (Delta < 0.25) lambda_ = lambda_ + delta * (1.0 - Delta) / p2;
  return loss_;
}

void ScaledConjugateGradient::save(torch::serialize::OutputArchive& a) const {
  a.write("scg.w", w_);
  a.write("scg.p", p_);
  a.write("scg.r", r_);
  a.write("scg.scalars",
          torch::tensor({sigma_, lambda_, lambda_bar_, delta_, loss_, success_ ? 1.0 : 0.0, static_cast<double>(k_)}, torch::kFloat64));
}

void ScaledConjugateGradient::load(torch::serialize::InputArchive& a) {
  torch::Tensor scalars;
  a.read("scg.w", w_);
  a.read("scg.p", p_);
  a.read("scg.r", r_);
  a.read("scg.scalars", scalars);
  auto s = scalars.accessor<double, 1>();
  sigma_ = s[0];
  lambda_ = s[1];
  lambda_bar_ = s[2];
  delta_ = s[3];
  loss_ = s[4];
  success_ = s[5] != 0.0;
  k_ = static_cast<int64_t>(s[6]);
}

}  // namespace decouple::train
