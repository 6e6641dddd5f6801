#pragma once
// Running an experiment: the greedy stages (autoencoder, correlation) then fine-tuning, with
// checkpoints after every epoch, metrics files, and resume. No LibTorch in this header.
//
// Errors throw TrainError with one printable line (caught once in main).

#include "experiment.h"

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace decouple::train {

struct TrainError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

struct TrainOptions {
  std::vector<std::string> stages;  ///< subset of stage_names() to run, in order; empty = all
  bool resume = false;              ///< continue the run folder's last checkpoint
  bool progress = false;            ///< a live progress line (terminals); plain log lines otherwise
  std::function<void(const std::string&)> log;  ///< one line per event; null = silent
};

/// Final metrics of one stage (MSE in raw units of its target: quaternion components for
/// autoencoder and finetune, code units for correlation).
struct StageResult {
  std::string stage;
  std::string optimizer;
  int epochs = 0;                    ///< epochs (or iterations) run
  double train_mse = 0, validation_mse = 0, test_mse = 0;
  double test_angle_deg = 0;         ///< mean joint angle error on the test part (pose outputs)
  double seconds = 0;
  double samples_per_second = 0;     ///< training throughput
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
