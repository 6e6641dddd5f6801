#pragma once
// Running an experiment: the greedy stages (autoencoder, correlation) then fine-tuning, with
// checkpoints after every epoch, metrics files, and resume. No LibTorch in this header.
//
// Errors throw TrainError with one printable line (caught once in main).

#include "data/experiment.h"
#include "run_record.h"
#include "train_error.h"

#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace decouple::train {

class ProcessGroup;  // train/distributed.h

struct TrainOptions {
  std::vector<Stage> stages;                    ///< the stages to run (each needs the ones before it trained); empty = all
  bool resume = false;                          ///< continue the run folder's last checkpoint
  bool progress = false;                        ///< a live progress line (terminals); plain log lines otherwise
  std::function<void(const std::string&)> log;  ///< one line per event; null = silent
  /// The ranks training this run together (train/distributed.h); null for one process. Rank 0
  /// writes the run folder (checkpoints, metrics, models); resuming needs that folder visible to
  /// every rank (one machine, or a shared file system).
  std::shared_ptr<ProcessGroup> group;
  int local_ranks = 1;  ///< ranks on this machine, which share its cores (threads = cores / ranks)
};

/// Runs `config` into `<output>/<name>/`. Returns the stage results (of the stages run now).
std::vector<StageResult> run_experiment(const ExperimentConfig& config, const TrainOptions& options);

/// The run folder for a config.
std::string run_folder(const ExperimentConfig& config);

/// Writes the trained stacked network of the run in `run_dir` as a model file (infer/FORMAT.md)
/// to `output` (default: run_dir/model.dcm), atomically, then loads it with the runtime and checks
/// the embedded reference outputs against LibTorch's. `float16` halves the weights' size. Returns
/// the path written.
std::string export_model(const std::string& run_dir, const std::string& output = "", bool float16 = false);

}  // namespace decouple::train
