#include "data/experiment.h"

#include "data/config_readers.h"

#include <algorithm>
#include <filesystem>

namespace decouple {

template <>
const std::vector<const char*>& enum_names<Stage>() {
  static const std::vector<const char*> names = {"autoencoder", "correlation", "finetune"};
  return names;
}
template <>
const std::vector<const char*>& enum_names<Optimizer>() {
  static const std::vector<const char*> names = {"adam", "sgd", "lbfgs", "scg"};
  return names;
}
template <>
const std::vector<const char*>& enum_names<CorruptionKind>() {
  static const std::vector<const char*> names = {"mask", "gaussian", "none"};
  return names;
}

void Corruption::visit(SettingsVisitor& v) {
  v.choice("kind", kind,
           "how autoencoder inputs are corrupted in training: mask zeroes a fraction of the values, gaussian adds noise, none");
  v.number("level", level, Range::closed(0, 1), "", "mask: fraction dropped; gaussian: standard deviation (quaternion units)");
}

void StageSettings::visit(SettingsVisitor& v) {
  v.choice("optimizer", optimizer,
           "adam, sgd (with momentum), lbfgs (strong Wolfe line search, 20 inner iterations per epoch), scg (Moller's scaled "
           "conjugate gradient, full batch)");
  v.number("learning_rate", learning_rate, Range::closed(1e-8, 10), "", "step size (adam, sgd); initial step (lbfgs)");
  v.number("momentum", momentum, Range::closed(0, 0.999), "", "sgd momentum");
  v.number("weight_decay", weight_decay, Range::closed(0, 1), "", "L2 penalty (adam, sgd)");
  v.whole("epochs", epochs, Range::closed(0, 1000000), "passes over the training data (adam, sgd); iterations (lbfgs, scg)");
  v.whole("batch_size", batch_size, Range::closed(1, 1 << 20), "frames per mini-batch (adam, sgd)");
  v.whole("patience", patience, Range::closed(1, 1000000),
          "stop after this many validation checks (one per epoch) without improvement; the best weights are kept (MATLAB's "
          "max_fail is 6)");
  v.number("min_improvement", min_improvement, Range::closed(0, 0.5), "",
           "a validation check counts as an improvement for patience only when it is below the best so far by this share (0: any "
           "decrease, MATLAB's rule); the best weights are kept either way. 0.001 stops a stage whose validation creeps down by less "
           "than 0.1 % per epoch for `patience` epochs");
  v.number("validation_fraction", validation_fraction, Range::closed(0, 0.5), "",
           "share of the training part held out for those checks (never the test part): cut as data.split.validation_by says (by "
           "default as the test part is: whole clips, whole people or frames)");
  v.whole("chunk", chunk, Range::closed(1, 1 << 24),
          "most frames per piece when full-batch losses and gradients are accumulated, bounding memory (a set is cut into at least "
          "32 pieces of 64 frames or more, which the ranks of --nproc share)");
  v.number("scg_sigma", scg_sigma, Range::closed(1e-12, 1), "", "scg: finite-difference step for the curvature (scaled by 1/|p|)");
  v.number("scg_lambda", scg_lambda, Range::closed(1e-15, 1), "", "scg: initial scale of the Levenberg-Marquardt term");
  v.number("min_gradient", min_gradient, Range::closed(0, 1), "", "scg, lbfgs: stop when the gradient norm falls below");
}

void NetworkSettings::visit(SettingsVisitor& v) {
  v.whole("hidden", hidden, Range::closed(1, 100000), "the autoencoder's code size (tanh units); the benchmark set is 300, 150, 50, 15");
  v.whole("correlation_hidden", correlation_hidden, Range::closed(1, 100000),
          "hidden layer of the correlation network (features -> hidden -> code)");
  v.section("corruption", corruption, "how the autoencoder's inputs are corrupted in training");
  v.number("dropout", dropout, Range::closed(0, 0.9), "",
           "share of the correlation network's hidden units dropped in each training batch of the correlation and fine-tuning stages "
           "(needs a mini-batch optimiser there: adam or sgd); 0: none. Not in the model file: inference uses every unit");
}

void RunSettings::visit(SettingsVisitor& v) {
  v.whole("seed", seed, Range::closed(0, 2147483647),
          "seeds LibTorch for each stage (and the validation split); same seed and thread count give the same metrics");
  v.whole("threads", threads, Range::closed(0, 1024),
          "intra-op threads for LibTorch and OpenBLAS; 0 = one per core; capped at the cores the process may use (its affinity "
          "mask); ranks on one machine (--nproc) split them");
  v.text("output", output, "folder that holds run folders");
  v.text("name", name,
         "the run folder's name under run.output (\"\": the config file's stem); an existing run is never overwritten (continue it "
         "with --resume)");
}

void ExperimentConfig::visit(SettingsVisitor& v) {
  v.section("data", data, "the data sets");
  v.section("features", features, "the dynamics features");
  v.section("network", network, "the network sizes");
  v.enter("stages", "each stage's optimiser and schedule", nullptr);
  for (const Stage s : kStages) v.section(enum_name(s), stage(s), "the stage's optimiser and schedule");
  v.leave();
  v.section("run", run, "seeds, threads and the run folder");
}

std::string experiment_reference(const std::string& section) {
  std::vector<SettingReference> rows;
  for (SettingReference& r : settings_reference(ExperimentConfig{}, ""))
    if (r.key.compare(0, section.size() + 1, section + ".") == 0) rows.push_back(std::move(r));
  return rows.empty() ? "" : reference_markdown(rows);
}

Result<std::string> update_key_reference(const std::string& text, const std::string& source) {
  const std::string open = "<!-- keys: ", close = "<!-- /keys -->";
  std::string out;
  std::size_t at = 0;
  auto line_of = [&](std::size_t pos) { return std::to_string(1 + std::count(text.begin(), text.begin() + static_cast<long>(pos), '\n')); };
  for (std::size_t start; (start = text.find(open, at)) != std::string::npos;) {
    const std::size_t name_end = text.find(" -->", start);
    const std::size_t block = name_end == std::string::npos ? name_end : text.find('\n', name_end);
    const std::size_t end = block == std::string::npos ? block : text.find(close, block);
    if (end == std::string::npos) return error_at(source + ":" + line_of(start), "a keys block without its '" + close + "' line");
    const std::string section = text.substr(start + open.size(), name_end - start - open.size());
    const std::string table = experiment_reference(section);
    if (table.empty()) return error_at(source + ":" + line_of(start), "no config section " + decouple::quoted(section));
    out += text.substr(at, block + 1 - at) + table;
    at = end;
  }
  return out + text.substr(at);
}

Result<ExperimentConfig> read_experiment(ConfigMap& root) {
  ExperimentConfig c;
  c.source = root.source();
  read_settings(root, c);
  // Unknown keys first: a misspelled section explains any complaint about what it would hold.
  DECOUPLE_RETURN_IF_ERROR(root.finish());
  DECOUPLE_RETURN_IF_ERROR(located(c.source, c.features.validate()));
  const SplitSpec& split = c.data.split;
  ConfigMap split_map = root.map("data").map("split");
  if (split.folds == 1) return split_map.error_at("folds", "must be 0 (one split by test_fraction) or at least 2, found 1");
  if (split.folds >= 2 && split.fold >= split.folds)
    return split_map.error_at("fold", "must be below folds (" + std::to_string(split.folds) + "), found " + std::to_string(split.fold));
  if (c.network.dropout > 0.0)
    for (const Stage stage : {Stage::kCorrelation, Stage::kFinetune})
      if (const Optimizer o = c.stage(stage).optimizer; o == Optimizer::kScg || o == Optimizer::kLbfgs)
        return root.map("network").error_at("dropout", std::string("needs a mini-batch optimiser (adam, sgd) in the ") + enum_name(stage) +
                                                           " stage, which uses " + enum_name(o) +
                                                           " (a full-batch optimiser's line search needs the same loss at every step)");
  c.run.output = expand_variables(c.run.output);
  if (!root.map("run").has("name")) c.run.name = std::filesystem::path(c.source).stem().string();
  // One plain path component: "..", "." or a slash would put the run beside or above run.output.
  const std::string& name = c.run.name;
  if (name.empty() || name == "." || name == ".." || name.find_first_of("/\\") != std::string::npos || name.find('\0') != std::string::npos)
    return root.map("run").error_at("name", "must be a plain folder name (no '/', not '.' or '..'), found " + decouple::quoted(name));
  return c;
}

Result<ExperimentConfig> load_experiment(const std::string& path, const std::vector<std::string>& overrides) {
  Result<ConfigMap> loaded = ConfigMap::load_file(path, overrides);
  if (!loaded) return Error{loaded.message()};
  Result<ExperimentConfig> c = read_experiment(loaded.value());
  if (!c) return c;
  DECOUPLE_RETURN_IF_ERROR(resolve_data_config(loaded.value().map("data"), c.value().data));
  return c;
}

std::string ExperimentConfig::to_yaml() const {
  // Clips as absolute paths: the config in a run folder reads back the same files from anywhere.
  ExperimentConfig resolved = *this;
  for (SetSpec* s : {&resolved.data.neutral, &resolved.data.unlabeled})
    for (std::string& f : s->files) f = std::filesystem::absolute(f).lexically_normal().string();
  resolved.data.root = "";
  return "# Fully resolved experiment config (every default filled in).\n" + settings_yaml(resolved);
}

}  // namespace decouple
