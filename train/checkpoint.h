#pragma once
// Checkpoints and LibTorch archives, written so that a full disk or a kill never leaves a damaged
// file in place. Includes LibTorch: train/*.cpp only.

#include "epoch_runner.h"

#include <torch/torch.h>

#include <string>
#include <vector>

namespace decouple::train {

/// Writes `content` to `path` atomically (core/file_io.h); throws TrainError with its one-line
/// message on failure.
void write_or_throw(const std::string& path, const std::string& content);

/// Serialises `archive` in memory, then writes it through write_or_throw, so a full disk is
/// reported as one line naming the path ("No space left on device") and the previous file stays
/// whole. (LibTorch's own save_to(path) throws a c10::Error with a backtrace instead, and leaves
/// its partial file behind.)
void save_archive_atomically(torch::serialize::OutputArchive& archive, const std::string& path);

/// Reads a LibTorch archive, turning LibTorch's multi-line c10::Error (a damaged or truncated
/// file) into one TrainError line naming the file, with `recovery` saying what to do about it.
void load_archive(torch::serialize::InputArchive& archive, const std::string& path, const std::string& recovery);

/// Where a stage's epoch loop stands: what a checkpoint holds besides the module and optimiser.
struct LoopState {
  int epoch = 0;  ///< epochs completed
  double best_validation = INFINITY;
  int bad_checks = 0;                     ///< validation checks since the last improvement
  torch::Tensor best_weights;             ///< flat parameters at the best validation loss (undefined before any)
  std::vector<std::string> metric_lines;  ///< the stage's metrics.jsonl lines so far
  double seconds = 0.0;                   ///< training time so far
};

/// One archive per stage in progress, replaced atomically after every epoch: the module, the
/// optimiser, LibTorch's RNG, the loop state (so metrics.jsonl can be rebuilt exactly on resume).
void save_checkpoint(const std::string& path, torch::nn::Module& module, const EpochRunner& runner, const LoopState& state);
/// Restores what save_checkpoint wrote into `module`, `runner`, LibTorch's RNG and `state`;
/// false when there is no checkpoint at `path`.
bool load_checkpoint(const std::string& path, torch::nn::Module& module, EpochRunner& runner, LoopState& state);

}  // namespace decouple::train
