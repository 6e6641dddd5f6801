#pragma once
// What one stage trains (a Problem) and how each optimiser family runs one epoch of it: mini-batch
// (adam, sgd), L-BFGS and scaled conjugate gradient, chosen once from the stage's settings.
// Includes LibTorch: train/*.cpp and the training tests only.

#include "data/experiment.h"
#include "distributed.h"

#include <torch/torch.h>

#include <functional>
#include <memory>

namespace decouple::train {

/// A stage's module, the function from inputs to outputs (with corruption when training), and the
/// inputs and targets of each part ([rows, dim] float32).
struct Problem {
  Stage stage = Stage::kAutoencoder;
  std::shared_ptr<torch::nn::Module> module;
  std::function<torch::Tensor(const torch::Tensor&, bool training)> forward;
  torch::Tensor x_train, y_train, x_val, y_val, x_test, y_test;
  /// [training rows, 1] each training row's weight in the loss (data.balance_subjects), mean 1;
  /// undefined: every row alike.
  torch::Tensor w_train;
  bool pose_targets = true;  ///< outputs are poses (angle errors make sense), not codes
  bool corrupted = false;    ///< the training inputs are corrupted (the autoencoder)
  /// The ranks training together (train/distributed.h): each evaluates its share of the rows and
  /// the sums are taken over all. Null for a process on its own.
  std::shared_ptr<ProcessGroup> group;
};

/// Mean squared error of `p.forward` over the rows of `x` against `y`, computed at most `chunk`
/// rows at a time to bound memory, and in at least 32 pieces (of 64 rows or more) so that ranks
/// share them evenly; NaN for no rows. With `accumulate_gradient`, the gradients of that mean
/// are added to the module's .grad. The chunks' gradients are summed in double, and with a process
/// group each rank evaluates a run of the same chunks and the loss (and the gradients) are summed
/// over the ranks, so any number of ranks gives one process's gradient (to float32 rounding of
/// a double sum). `weights` [rows, 1] (undefined: none) weigh each row's squared error.
double evaluate(Problem& p, const torch::Tensor& x, const torch::Tensor& y, std::int64_t chunk, bool training, bool accumulate_gradient,
                const torch::Tensor& weights = {});

/// Mean joint angle error in degrees of `p.forward(x)` against poses `y`; NaN when the outputs are
/// not poses or there are no rows.
double angle_error(Problem& p, const torch::Tensor& x, const torch::Tensor& y);

/// One optimiser family's epochs over a Problem (which must outlive it).
class EpochRunner {
 public:
  virtual ~EpochRunner() = default;
  /// One epoch (mini-batch: a pass over the training part; full batch: one iteration). Returns the
  /// training loss; adds the samples it evaluated to `samples`.
  virtual double run_epoch(long& samples) = 0;
  /// The learning rate metrics.jsonl shows: NaN for the optimisers that choose their own steps.
  virtual double shown_learning_rate() const = 0;
  /// True once the optimiser has converged by its own test (scg: gradient below min_gradient).
  virtual bool converged() const { return false; }
  /// The optimiser's state, for checkpoints; load() continues bit for bit.
  virtual void save(torch::serialize::OutputArchive& archive) const = 0;
  virtual void load(torch::serialize::InputArchive& archive) = 0;
};

/// The runner for `settings.optimizer`. Full-batch optimisers need one fixed objective, so a
/// corrupted problem's training inputs are corrupted once here (drawing from LibTorch's
/// generator); mini-batch ones draw new corruption for every batch.
std::unique_ptr<EpochRunner> make_epoch_runner(Problem& problem, const StageSettings& settings, const Corruption& corruption);

}  // namespace decouple::train
