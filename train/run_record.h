#pragma once
// What a run writes for people to read: a metrics line per epoch (metrics.jsonl), a result per
// finished stage and the summary (summary.json), and the progress line. No LibTorch here.

#include "data/experiment.h"

#include <string>

namespace decouple::train {

/// Final metrics of one stage (MSE in raw units of its target: quaternion components for
/// autoencoder and finetune, code units for correlation).
struct StageResult {
  Stage stage = Stage::kAutoencoder;
  Optimizer optimizer = Optimizer::kAdam;
  int epochs = 0;  ///< epochs (or iterations) run
  double train_mse = 0, validation_mse = 0, test_mse = 0;
  double test_angle_deg = 0;  ///< mean joint angle error on the test part (pose outputs); NaN for codes
  double seconds = 0;
  double samples_per_second = 0;  ///< training throughput
};

/// One epoch's metrics as it goes into metrics.jsonl. Every JSON text of a run is written by
/// nlohmann-json, metrics with 9 significant digits, NaN as null.
struct EpochMetrics {
  Stage stage = Stage::kAutoencoder;
  int epoch = 0;
  double train_mse = 0, validation_mse = 0, test_mse = 0;
  double learning_rate = 0;  ///< NaN when the optimiser has none to show (lbfgs, scg)
  double seconds = 0;
};

/// A metrics.jsonl line (no newline): one compact JSON object.
std::string metrics_line(const EpochMetrics& m);
/// A stage result as one JSON object (kept in the run folder, listed in summary.json).
std::string result_text(const StageResult& r);
/// Reads back result_text's JSON; error naming `source` when it is not that.
Result<StageResult> parse_result(const std::string& text, const std::string& source);

/// What summary.json says besides the stage results.
struct RunFacts {
  std::string config;
  std::uint64_t seed = 1;
  int threads = 1;           ///< per rank
  std::string runtime_json;  ///< train/runtime_info.h's to_json
  int neutral_frames = 0, neutral_test_frames = 0, unlabeled_frames = 0, unlabeled_test_frames = 0, pose_dim = 0, feature_dim = 0;
  std::vector<std::string> neutral_test_clips, unlabeled_test_clips;  ///< the clips held out, as the config named them
  int ranks = 1;                                                      ///< processes training together (train/distributed.h)
};
/// summary.json (indented): the facts and each finished stage's result_text, in stage order.
std::string summary_text(const RunFacts& facts, const std::vector<std::string>& results);

/// "m:ss" for a time left in seconds.
std::string eta_text(double seconds);
/// A number as the run's JSON writes it: 9 significant digits, "null" for NaN and infinities.
std::string json_number(double v);

}  // namespace decouple::train
