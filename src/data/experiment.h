#pragma once
// An experiment config (YAML) read strictly into plain settings: every section, each setting
// declared once in a visit() table (core/settings.h; keys documented in configs/README.md). No
// LibTorch here: `decouple dataset` checks a whole config as `decouple-train` reads it.

#include "config/config_reader.h"
#include "data/dataset.h"

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace decouple {

/// The training stages, in training order.
enum class Stage { kAutoencoder, kCorrelation, kFinetune };
constexpr std::array<Stage, 3> kStages = {Stage::kAutoencoder, Stage::kCorrelation, Stage::kFinetune};
/// adam, sgd (with momentum): mini-batch; lbfgs, scg (scaled conjugate gradient): full batch.
enum class Optimizer { kAdam, kSgd, kLbfgs, kScg };
/// How the autoencoder's inputs are corrupted in training: mask zeroes a `level` fraction of the
/// values, gaussian adds N(0, level^2), none leaves them.
enum class CorruptionKind { kMask, kGaussian, kNone };
template <>
const std::vector<const char*>& enum_names<Stage>();
template <>
const std::vector<const char*>& enum_names<Optimizer>();
template <>
const std::vector<const char*>& enum_names<CorruptionKind>();

/// How the autoencoder's inputs are corrupted in training (never at evaluation).
struct Corruption {
  CorruptionKind kind = CorruptionKind::kMask;
  double level = 0.1;

  void visit(SettingsVisitor& v);
};

/// One stage's optimiser and schedule (`stages.<stage>`).
struct StageSettings {
  Optimizer optimizer = Optimizer::kAdam;
  double learning_rate = 1e-3;       ///< adam, sgd, lbfgs
  double momentum = 0.9;             ///< sgd
  double weight_decay = 0.0;         ///< adam, sgd
  int epochs = 30;                   ///< passes over the data (mini-batch) or iterations (full batch)
  int batch_size = 256;              ///< adam, sgd
  int patience = 6;                  ///< stop after this many validation checks without improvement
  double min_improvement = 0.0;      ///< a check improves only when it beats the best by this share
  double validation_fraction = 0.1;  ///< of the training part, for early stopping (whole clips when the split is by clip)
  int chunk = 8192;                  ///< most frames per piece of a full-batch loss and gradient (memory bound)
  double scg_sigma = 5e-5;           ///< scg: step for the curvature estimate
  double scg_lambda = 5e-7;          ///< scg: initial scale
  double min_gradient = 1e-6;        ///< scg, lbfgs: stop when the gradient norm falls below

  void visit(SettingsVisitor& v);
};

/// The network sizes (`network:`).
struct NetworkSettings {
  int hidden = 300;              ///< autoencoder code size
  int correlation_hidden = 300;  ///< correlation network hidden layer
  Corruption corruption;
  double dropout = 0.0;  ///< share of the correlation network's hidden units dropped in mini-batch training

  void visit(SettingsVisitor& v);
};

/// Seeds, threads and where the run goes (`run:`).
struct RunSettings {
  std::uint64_t seed = 1;
  int threads = 0;  ///< intra-op threads; 0 = one per core
  std::string output = "runs";
  std::string name;  ///< run folder name under output; "" in a config: the config file's stem

  void visit(SettingsVisitor& v);
};

struct ExperimentConfig {
  std::string source;  ///< the config file ("" when built in code)
  FeatureSettings features;
  DataConfig data;
  NetworkSettings network;
  std::array<StageSettings, kStages.size()> stages;  ///< by Stage
  RunSettings run;

  StageSettings& stage(Stage s) { return stages[static_cast<std::size_t>(s)]; }
  const StageSettings& stage(Stage s) const { return stages[static_cast<std::size_t>(s)]; }

  /// The settings table: every section.
  void visit(SettingsVisitor& v);
  /// The fully resolved settings as YAML (written to the run folder; loadable again): every key,
  /// clips as absolute paths.
  std::string to_yaml() const;
};

/// The key reference of one top-level section ("data", "features", "network", "stages", "run") as
/// a Markdown table (core/settings.h reference_markdown), from the settings tables; "" for an
/// unknown section.
std::string experiment_reference(const std::string& section);

/// `text` (configs/README.md) with every block between "<!-- keys: SECTION -->" and
/// "<!-- /keys -->" replaced by experiment_reference(SECTION). Error naming `source` and the line
/// for an unknown section or a block that is not closed.
Result<std::string> update_key_reference(const std::string& text, const std::string& source);

/// Reads a parsed config strictly: unknown keys first, then types and ranges, then the feature
/// settings' cross-checks and run.name. Data globs stay unresolved (resolve_data_config), so a
/// command that needs only the features does not need the clips.
Result<ExperimentConfig> read_experiment(ConfigMap& root);

/// Reads `path` with `overrides` ("a.b=value") applied; every error is one line naming the file,
/// line and key. Unknown keys are reported before anything else.
Result<ExperimentConfig> load_experiment(const std::string& path, const std::vector<std::string>& overrides = {});

}  // namespace decouple
