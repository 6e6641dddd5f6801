#include "epoch_runner.h"

#include "modules.h"
#include "optimizers.h"

#include <cmath>
#include <tuple>

namespace decouple::train {

double evaluate(Problem& p, const torch::Tensor& x, const torch::Tensor& y, std::int64_t chunk, bool training, bool accumulate_gradient,
                const torch::Tensor& weights) {
  const std::int64_t n = x.size(0);
  if (n == 0) return std::nan("");
  const double scale = 1.0 / static_cast<double>(n * y.size(1));
  // The rows go in whole chunks of the whole set, the same chunks on any number of ranks (a rank
  // takes a run of them), and the chunks' gradients are summed in double: then the sum rounds to
  // the same float32 gradient whatever the order of the additions, and N ranks follow one
  // process's full-batch optimisation (SCG, L-BFGS, whose line searches turn any difference into
  // other steps) step for step.
  // At least kPieces pieces (of kMinRows rows or more) however large `chunk` allows them, so that
  // the ranks' shares are even: the pieces cannot depend on the number of ranks, and a set of one
  // or two chunks left a rank idle.
  constexpr std::int64_t kPieces = 32, kMinRows = 64;
  chunk = std::min(chunk, std::max(kMinRows, (n + kPieces - 1) / kPieces));
  const std::int64_t chunks = (n + chunk - 1) / chunk;
  std::int64_t first = 0, last = chunks;
  if (p.group) std::tie(first, last) = shard(chunks, p.group->rank(), p.group->world());
  std::vector<torch::Tensor> parameters, sums;  // sums: each parameter's gradient so far, in double
  if (accumulate_gradient) {
    parameters = p.module->parameters();
    for (torch::Tensor& w : parameters) {
      sums.push_back(w.grad().defined() ? w.grad().to(torch::kFloat64) : torch::zeros(w.sizes(), torch::kFloat64));
      w.mutable_grad() = torch::Tensor();
    }
  }
  double total = 0.0;
  for (std::int64_t k = first; k < last; ++k) {
    const std::int64_t at = k * chunk, end = std::min(n, at + chunk);
    const torch::Tensor xs = x.slice(0, at, end), ys = y.slice(0, at, end);
    auto squares = [&](const torch::Tensor& out) {
      const torch::Tensor s = (out - ys).pow(2);
      return weights.defined() ? (s * weights.slice(0, at, end)).sum() : s.sum();
    };
    if (accumulate_gradient) {
      const torch::Tensor sum = squares(p.forward(xs, training));
      (sum * scale).backward();
      total += sum.item<double>();
      torch::NoGradGuard no_grad;
      for (std::size_t i = 0; i < parameters.size(); ++i) {
        if (parameters[i].grad().defined()) sums[i].add_(parameters[i].grad());
        parameters[i].mutable_grad() = torch::Tensor();
      }
    } else {
      torch::NoGradGuard no_grad;
      total += squares(p.forward(xs, training)).item<double>();
    }
  }
  if (accumulate_gradient) {
    if (p.group) sum_doubles(*p.group, sums, &total);
    torch::NoGradGuard no_grad;
    for (std::size_t i = 0; i < parameters.size(); ++i) parameters[i].mutable_grad() = sums[i].to(torch::kFloat32);
  } else if (p.group) {
    total = sum_value(*p.group, total);
  }
  return total * scale;
}

double angle_error(Problem& p, const torch::Tensor& x, const torch::Tensor& y) {
  if (!p.pose_targets || x.size(0) == 0) return std::nan("");
  torch::NoGradGuard no_grad;
  return mean_joint_angle_error_deg(p.forward(x, false), y);
}

namespace {

// adam and sgd: shuffled mini-batches, fresh corruption in every batch (p.forward with training).
class MiniBatchRunner : public EpochRunner {
 public:
  MiniBatchRunner(Problem& p, const StageSettings& s, const Corruption& corruption) : p_(p), s_(s), corruption_(corruption) {
    if (s.optimizer == Optimizer::kAdam) {
      optimizer_ = std::make_unique<torch::optim::Adam>(p.module->parameters(),
                                                        torch::optim::AdamOptions(s.learning_rate).weight_decay(s.weight_decay));
    } else {
      optimizer_ = std::make_unique<torch::optim::SGD>(
          p.module->parameters(), torch::optim::SGDOptions(s.learning_rate).momentum(s.momentum).weight_decay(s.weight_decay));
    }
  }
  double run_epoch(long& samples) override {
    const std::int64_t n = p_.x_train.size(0);
    const torch::Tensor order = torch::randperm(n, torch::kInt64);
    double sum = 0.0;
    for (std::int64_t at = 0; at < n; at += s_.batch_size) {
      const torch::Tensor idx = order.slice(0, at, std::min(n, at + s_.batch_size));
      optimizer_->zero_grad();
      if (p_.group) {
        sum += distributed_batch(idx);
        optimizer_->step();
        continue;
      }
      const torch::Tensor out = p_.forward(p_.x_train.index_select(0, idx), true), y = p_.y_train.index_select(0, idx);
      const torch::Tensor loss =
          p_.w_train.defined() ? ((out - y).pow(2) * p_.w_train.index_select(0, idx)).mean() : torch::mse_loss(out, y);
      loss.backward();
      optimizer_->step();
      sum += loss.item<double>() * idx.size(0);
    }
    samples += n;
    return sum / n;
  }
  double shown_learning_rate() const override { return s_.learning_rate; }
  void save(torch::serialize::OutputArchive& a) const override { optimizer_->save(a); }
  void load(torch::serialize::InputArchive& a) override { optimizer_->load(a); }

 private:
  // This rank's share of the global batch `idx`, with the gradient of the whole batch's mean
  // summed over the ranks; returns the batch's loss times its rows (as one process adds it up).
  // The corruption is drawn for the whole batch on every rank, as one process draws it, so every
  // rank's generator stays in step and the noise is the one-process run's.
  double distributed_batch(const torch::Tensor& idx) {
    torch::Tensor x = p_.x_train.index_select(0, idx);
    const torch::Tensor y = p_.y_train.index_select(0, idx);
    if (p_.corrupted) x = corrupt(x, corruption_);
    const std::int64_t rows = idx.size(0);
    const auto [first, last] = shard(rows, p_.group->rank(), p_.group->world());
    double part = 0.0;
    if (last > first) {
      torch::Tensor squares = (p_.forward(x.slice(0, first, last), false) - y.slice(0, first, last)).pow(2);
      squares = (p_.w_train.defined() ? squares * p_.w_train.index_select(0, idx).slice(0, first, last) : squares).sum();
      (squares / static_cast<double>(rows * y.size(1))).backward();
      part = squares.item<double>();
    }
    sum_gradients(*p_.group, *p_.module, &part);
    return part / static_cast<double>(y.size(1));
  }

  Problem& p_;
  StageSettings s_;
  Corruption corruption_;
  std::unique_ptr<torch::optim::Optimizer> optimizer_;
};

// The training inputs a full-batch optimiser sees: corrupted once when the problem corrupts them.
torch::Tensor full_batch_inputs(const Problem& p, const Corruption& corruption) {
  return p.corrupted ? corrupt(p.x_train, corruption) : p.x_train;
}

// L-BFGS with a strong Wolfe line search, 20 inner iterations per epoch.
class LbfgsRunner : public EpochRunner {
 public:
  LbfgsRunner(Problem& p, const StageSettings& s, const Corruption& corruption)
      : p_(p),
        chunk_(s.chunk),
        x_(full_batch_inputs(p, corruption)),
        optimizer_(p.module->parameters(), torch::optim::LBFGSOptions(s.learning_rate)
                                               .max_iter(20)
                                               .history_size(20)
                                               .tolerance_grad(s.min_gradient)
                                               .line_search_fn("strong_wolfe")) {}
  double run_epoch(long& samples) override {
    auto closure = [&]() {
      optimizer_.zero_grad();
      return torch::tensor(evaluate(p_, x_, p_.y_train, chunk_, false, true, p_.w_train));
    };
    samples += p_.x_train.size(0);
    return optimizer_.step(closure).item<double>();
  }
  double shown_learning_rate() const override { return std::nan(""); }
  void save(torch::serialize::OutputArchive& a) const override {
    // LibTorch 1.13 cannot write the undefined tensors LBFGS leaves in its scratch list `al`
    // (every step overwrites an entry before reading it), so they are written as zeros.
    for (auto& entry : optimizer_.state()) {
      auto& s = static_cast<torch::optim::LBFGSParamState&>(*entry.second);
      if (!s.al()) continue;
      std::vector<torch::Tensor> al = *s.al();
      for (torch::Tensor& t : al)
        if (!t.defined()) t = torch::zeros({1});
      s.al(al);
    }
    optimizer_.save(a);
  }
  void load(torch::serialize::InputArchive& a) override { optimizer_.load(a); }

 private:
  Problem& p_;
  std::int64_t chunk_;
  torch::Tensor x_;
  mutable torch::optim::LBFGS optimizer_;  // mutable: save() fills the scratch list it cannot write
};

// Moller's scaled conjugate gradient on the flat weights (the paper's MATLAB trainscg).
class ScgRunner : public EpochRunner {
 public:
  ScgRunner(Problem& p, const StageSettings& s, const Corruption& corruption)
      : p_(p),
        min_gradient_(s.min_gradient),
        x_(full_batch_inputs(p, corruption)),
        scg_(
            [this, chunk = static_cast<std::int64_t>(s.chunk)](const torch::Tensor& w, torch::Tensor* gradient) {
              set_flat_parameters(*p_.module, w);
              p_.module->zero_grad();
              const double loss = evaluate(p_, x_, p_.y_train, chunk, false, gradient != nullptr, p_.w_train);
              if (gradient) *gradient = flat_gradients(*p_.module);
              return loss;
            },
            flat_parameters(*p.module), s.scg_sigma, s.scg_lambda) {}
  double run_epoch(long& samples) override {
    const double loss = scg_.step();
    set_flat_parameters(*p_.module, scg_.weights());
    samples += 3 * p_.x_train.size(0);  // gradients at w + sigma p and at the new w, and the trial loss
    return loss;
  }
  double shown_learning_rate() const override { return std::nan(""); }
  bool converged() const override { return scg_.gradient_norm() < min_gradient_; }
  void save(torch::serialize::OutputArchive& a) const override { scg_.save(a); }
  void load(torch::serialize::InputArchive& a) override {
    scg_.load(a);
    set_flat_parameters(*p_.module, scg_.weights());
  }

 private:
  Problem& p_;
  double min_gradient_;
  torch::Tensor x_;
  ScaledConjugateGradient scg_;
};

}  // namespace

std::unique_ptr<EpochRunner> make_epoch_runner(Problem& problem, const StageSettings& settings, const Corruption& corruption) {
  switch (settings.optimizer) {
    case Optimizer::kAdam:
    case Optimizer::kSgd:
      return std::make_unique<MiniBatchRunner>(problem, settings, corruption);
    case Optimizer::kLbfgs:
      return std::make_unique<LbfgsRunner>(problem, settings, corruption);
    case Optimizer::kScg:
      return std::make_unique<ScgRunner>(problem, settings, corruption);
  }
  return nullptr;  // unreachable: every Optimizer is handled above
}

}  // namespace decouple::train
