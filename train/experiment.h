#pragma once
// An experiment config (YAML) read strictly into plain settings. No LibTorch here, so the command
// line and tests can include it cheaply. Keys are documented in configs/README.md.

#include "data/dataset.h"

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace decouple::train {

/// How the autoencoder's inputs are corrupted in training (never at evaluation).
struct Corruption {
  std::string kind = "mask";  ///< mask: zero a `level` fraction of values; gaussian: add N(0, level^2); none
  double level = 0.1;
};

/// One stage's optimiser and schedule.
struct StageSettings {
  std::string optimizer = "adam";  ///< adam, sgd (with momentum), lbfgs, scg (scaled conjugate gradient)
  double learning_rate = 1e-3;     ///< adam, sgd, lbfgs
  double momentum = 0.9;           ///< sgd
  double weight_decay = 0.0;       ///< adam, sgd
  int epochs = 30;                 ///< passes over the data (mini-batch) or iterations (full batch)
  int batch_size = 256;            ///< adam, sgd
  int patience = 6;                ///< stop after this many validation checks without improvement
  double validation_fraction = 0.1;  ///< of the training part, for early stopping (whole clips when the split is by clip)
  int chunk = 8192;                ///< frames per gradient chunk in full-batch optimisers (memory bound)
  double scg_sigma = 5e-5;         ///< scg: step for the curvature estimate
  double scg_lambda = 5e-7;        ///< scg: initial scale
  double min_gradient = 1e-6;      ///< scg, lbfgs: stop when the gradient norm falls below
};

struct ExperimentConfig {
  std::string source;  ///< the config file ("" when built in code)
  FeatureSettings features;
  DataConfig data;
  int hidden = 300;              ///< autoencoder code size
  int correlation_hidden = 300;  ///< correlation network hidden layer
  Corruption corruption;
  std::map<std::string, StageSettings> stages;  ///< "autoencoder", "correlation", "finetune"
  std::uint64_t seed = 1;
  int threads = 0;  ///< intra-op threads; 0 = one per core
  std::string output = "runs";
  std::string name;  ///< run folder name under output; default: the config file's stem

  /// The fully resolved settings as YAML (written to the run folder; loadable again).
  std::string to_yaml() const;
};

/// The stage names in training order.
const std::vector<std::string>& stage_names();

/// Reads `path` with `overrides` ("a.b=value") applied; every error is one line naming the key.
Result<ExperimentConfig> load_experiment(const std::string& path, const std::vector<std::string>& overrides = {});

}  // namespace decouple::train
