// `decouple-train`: trains Decouple's networks. Exceptions from train/ are caught here, once, and
// printed as one line.
//
//   decouple-train CONFIG [--set key=value]... [--stages a,b,c] [--nproc N]
//   decouple-train --resume RUN [--stages ...] [--nproc N]
//   decouple-train export RUN [-o model.dcm] [--float16]
//   decouple-train env [--json] [--threads N]
//   decouple-train sweep CONFIG --hidden 300,150,50,15 [--set key=value]...
//   decouple-train cv CONFIG [--folds 4] [--set key=value]...
//   decouple-train style TABLE.tsv [--window S] [--hop S] [--json FILE]

#include "core/file_io.h"
#include "core/text.h"
#include "cross_validation.h"
#include "distributed.h"
#include "launcher.h"
#include "runtime_info.h"
#include "style_classifier.h"
#include "sweep.h"
#include "trainer.h"

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <optional>
#include <sstream>

#include <unistd.h>

namespace {

void print_env(bool json, int threads) {
  if (threads > 0) {
    const int set = decouple::train::set_threads(threads);
    if (set < threads)
      std::cerr << "decouple-train: note: --threads " << threads << " capped at the " << set << " cores this process may use\n";
  }
  const decouple::train::RuntimeInfo info = decouple::train::runtime_info();
  if (json) {
    std::cout << decouple::train::to_json(info) << '\n';
    return;
  }
  std::cout << "LibTorch      " << info.torch_version << '\n'
            << "threads       " << info.intra_op_threads << " intra-op, " << info.inter_op_threads << " inter-op\n"
            << "BLAS          " << info.blas_name << " (" << (info.blas_path.empty() ? "not found" : info.blas_path) << ")\n";
  if (!info.blas_config.empty()) std::cout << "BLAS config   " << info.blas_config << ", " << info.blas_threads << " threads\n";
  std::cout << "matmul 512^3  " << std::fixed << std::setprecision(1) << decouple::train::matmul_gflops(512, 5) << " GFLOP/s (float32)\n";
}

// The exit code once everything is printed: 1 when standard output lost what was written to it.
int finish() {
  const decouple::Status out = decouple::finish_standard_output();
  if (out.ok()) return 0;
  std::cerr << out.message() << '\n';
  return 1;
}

// Every option of the command line, filled by CLI11.
struct Args {
  std::string config, resume, stages;
  std::vector<std::string> sets;
  int nproc = 1;
  bool json = false;
  int threads = 0;
  std::string export_run, export_output;
  bool float16 = false;
  std::string sweep_config, sweep_sizes;
  std::vector<std::string> sweep_sets;
  std::string cv_config;
  std::vector<std::string> cv_sets;
  int cv_folds = 4;
  std::string style_table, style_json_path;
  decouple::train::StyleOptions style_options;
  int style_threads = 1;
};

struct Commands {
  CLI::App *env, *exporter, *sweep, *cv, *style;
};

Commands add_options(CLI::App& app, Args& a) {
  app.add_option("config", a.config, "Experiment config (YAML), e.g. configs/quickstart.yaml");
  app.add_option("--set", a.sets, "Override a config key, e.g. --set stages.autoencoder.epochs=5");
  app.add_option("--resume", a.resume, "Continue the run in this folder from its last checkpoint");
  app.add_option("--stages", a.stages, "Stages to run, comma-separated: autoencoder,correlation,finetune");
  app.add_option("--nproc", a.nproc,
                 "Train with N processes on this machine, data parallel (c10d, Gloo); across machines set WORLD_SIZE, RANK, "
                 "MASTER_ADDR and MASTER_PORT instead (README)")
      ->check(CLI::Range(1, 256));
  Commands c{};
  c.env = app.add_subcommand("env", "Print LibTorch version, threads and the BLAS in use, with a matmul speed check");
  c.env->add_flag("--json", a.json, "Print JSON (as recorded in run metadata)");
  c.env->add_option("--threads", a.threads, "Set the intra-op thread count first (capped at the cores this process may use)")
      ->check(CLI::Range(1, 1 << 20));
  c.exporter = app.add_subcommand("export", "Write a trained run's model file (checked against LibTorch on reload)");
  c.exporter->add_option("run", a.export_run, "Run folder, e.g. runs/train/quickstart")->required();
  c.exporter->add_option("-o,--output", a.export_output, "Model file to write (default RUN/model.dcm)");
  c.exporter->add_flag("--float16", a.float16, "Store weights as float16 (half the size)");
  c.sweep = app.add_subcommand(
      "sweep", "Train CONFIG once per autoencoder size, then a table (CSV, Markdown) and a plot of the test errors in one folder");
  c.sweep->add_option("config", a.sweep_config, "Experiment config (YAML)")->required();
  c.sweep->add_option("--hidden", a.sweep_sizes, "Sizes, comma-separated (network.hidden and network.correlation_hidden of each run)")
      ->required();
  c.sweep->add_option("--set", a.sweep_sets, "Override a config key in every run, e.g. --set data.split.by=frame");
  c.cv = app.add_subcommand("cv",
                            "Subject-wise cross-validation: train CONFIG once per fold of people held out, score their clips "
                            "(mean E* of neutral clips, calibrated and not; AUC of expressive against neutral), write cv.md, cv.json "
                            "and cv.png in one folder");
  c.cv->add_option("config", a.cv_config, "Experiment config (YAML) with clip files")->required();
  c.cv->add_option("--folds", a.cv_folds, "Folds: every person of the config's clips is held out in exactly one")
      ->capture_default_str()
      ->check(CLI::Range(2, 64));
  c.cv->add_option("--set", a.cv_sets, "Override a config key in every fold, e.g. --set stages.finetune.epochs=200");
  CLI::App* style = c.style = app.add_subcommand(
      "style", "Style recognition accuracy of each layer in TABLE.tsv (file, content, style, layer), leave-one-content-out");
  decouple::train::StyleOptions& so = a.style_options;
  style->add_option("table", a.style_table, "Tab-separated table with the header: file content style layer (layer O = the originals)")
      ->required();
  style->add_option("--window", so.window_s, "Window length in seconds")->capture_default_str()->check(CLI::Range(0.05, 60.0));
  style->add_option("--hop", so.hop_s, "Seconds between windows")->capture_default_str()->check(CLI::Range(0.01, 60.0));
  style->add_option("--hidden", so.hidden, "Hidden units of the classifier")->capture_default_str()->check(CLI::Range(1, 4096));
  style->add_option("--epochs", so.epochs, "Full-batch Adam steps")->capture_default_str()->check(CLI::Range(1, 100000));
  style->add_option("--seed", so.seed, "Seed of the classifier's initial weights")->capture_default_str();
  style->add_option("--threads", a.style_threads, "LibTorch threads (the result is the same for a seed and thread count)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024));
  style->add_option("--json", a.style_json_path, "Also write the accuracies, per held-out content too, as JSON");
  return c;
}

namespace train = decouple::train;

int run_style(const Args& a) {
  train::set_threads(a.style_threads);
  const std::vector<train::StyleSample> table = train::value_or_throw(train::read_style_table(a.style_table));
  const std::string folder = std::filesystem::path(a.style_table).parent_path().string();
  const std::vector<train::StyleAccuracy> rows = train::value_or_throw(train::style_accuracy(
      table, folder.empty() ? "." : folder, a.style_options, [](const std::string& line) { std::cerr << line << '\n'; }));
  if (!a.style_json_path.empty())
    train::throw_if_error(decouple::write_file_atomically(a.style_json_path, train::style_json(rows, a.style_options)));
  std::cout << train::style_markdown(rows);
  return finish();
}

// A finished study's table (FOLDER/NAME.md) and where it is, on stdout.
int show_study(const std::string& folder, const std::string& name) {
  const decouple::Result<std::string> table = decouple::read_file(folder + "/" + name + ".md");
  if (table) std::cout << table.value();
  std::cout << name << " folder: " << folder << '\n';
  return finish();
}

int run_sweep_command(const Args& a) {
  train::SweepOptions so;
  so.config = a.sweep_config;
  so.sets = a.sweep_sets;
  so.hidden = train::parse_sizes(a.sweep_sizes);
  so.progress = isatty(STDERR_FILENO);
  so.log = [](const std::string& line) { std::cerr << line << '\n'; };
  return show_study(train::run_sweep(so), "sweep");
}

int run_cv_command(const Args& a) {
  train::CvOptions o;
  o.config = a.cv_config;
  o.sets = a.cv_sets;
  o.folds = a.cv_folds;
  o.progress = isatty(STDERR_FILENO);
  o.log = [](const std::string& line) { std::cerr << line << '\n'; };
  return show_study(train::run_cv(o), "cv");
}

// The stages of --stages, in the order given.
std::vector<decouple::Stage> parse_stages(const std::string& stages) {
  std::vector<decouple::Stage> out;
  std::stringstream list(stages);
  for (std::string s; std::getline(list, s, ',');) {
    const std::optional<decouple::Stage> stage = decouple::enum_from_name<decouple::Stage>(s);
    if (!stage)
      throw train::TrainError(
          decouple::error_at("decouple-train", "--stages: unknown stage '" + s + "' (stages: autoencoder, correlation, finetune)").message);
    out.push_back(*stage);
  }
  return out;
}

// The experiment of CONFIG, or of the run folder --resume names (its own config.yaml, wherever
// the folder has moved since).
decouple::ExperimentConfig experiment_of(const Args& a) {
  if (!a.config.empty() && !a.resume.empty())
    throw train::TrainError(
        decouple::error_at("decouple-train", "give a CONFIG or --resume RUN, not both (a run resumes with its own config.yaml)").message);
  std::string path = a.config;
  if (!a.resume.empty()) {
    path = (std::filesystem::path(a.resume) / "config.yaml").string();
    if (!std::filesystem::exists(path)) throw train::TrainError(decouple::error_at(a.resume, "not a run folder (no config.yaml)").message);
  }
  decouple::ExperimentConfig c = train::value_or_throw(decouple::load_experiment(path, a.sets));
  if (!a.resume.empty()) {
    const std::filesystem::path folder = std::filesystem::path(a.resume).lexically_normal();
    c.run.output = folder.parent_path().string();
    c.run.name = folder.filename().string();
  }
  return c;
}

// A training run: this process alone, or one rank of several (the environment's rendezvous).
int run_training(const Args& a) {
  const train::Rendezvous rendezvous = train::value_or_throw(train::rendezvous_from_environment());
  std::shared_ptr<train::ProcessGroup> group;
  if (rendezvous.world > 1) group = train::value_or_throw(train::ProcessGroup::join(rendezvous));
  const bool lead = !group || group->rank() == 0;
  const decouple::ExperimentConfig c = experiment_of(a);
  train::TrainOptions options;
  options.stages = parse_stages(a.stages);
  options.resume = !a.resume.empty();
  options.progress = lead && isatty(STDERR_FILENO);
  if (lead) options.log = [](const std::string& line) { std::cerr << line << '\n'; };  // rank 0 speaks for all
  options.group = group;
  options.local_ranks = rendezvous.local_world;
  if (group && lead) std::cerr << "decouple-train: " << group->world() << " ranks\n";
  const auto results = train::run_experiment(c, options);
  if (!lead) return finish();
  auto cell = [](double v, int digits) { return std::isfinite(v) ? decouple::number_text(v, digits) : std::string("-"); };
  std::cout << "| stage | optimizer | epochs | train MSE | test MSE | test angle error (deg) | seconds |\n|---|---|---|---|---|---|---|\n";
  for (const auto& r : results)
    std::cout << "| " << decouple::enum_name(r.stage) << " | " << decouple::enum_name(r.optimizer) << " | " << r.epochs << " | "
              << cell(r.train_mse, 4) << " | " << cell(r.test_mse, 4) << " | " << cell(r.test_angle_deg, 3) << " | " << cell(r.seconds, 3)
              << " |\n";
  std::cout << "run folder: " << train::run_folder(c) << '\n';
  return finish();
}

}  // namespace

int main(int argc, char** argv) {
  train::sleep_idle_threads(argv);
  train::keep_freed_memory();
  CLI::App app{"decouple-train: train Decouple's networks (LibTorch)"};
  app.set_version_flag("--version", "decouple-train 0.1.0");
  app.require_subcommand(0, 1);
  Args a;
  const Commands commands = add_options(app, a);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    if (commands.env->parsed()) {
      print_env(a.json, a.threads);
      return finish();
    }
    if (commands.style->parsed()) return run_style(a);
    if (commands.sweep->parsed()) return run_sweep_command(a);
    if (commands.cv->parsed()) return run_cv_command(a);
    if (commands.exporter->parsed()) {
      std::cout << train::export_model(a.export_run, a.export_output, a.float16) << '\n';
      return finish();
    }
    if (a.config.empty() && a.resume.empty())
      throw train::TrainError(decouple::error_at("decouple-train", "give a CONFIG or --resume RUN (see --help)").message);
    if (a.nproc > 1) {
      if (std::getenv("WORLD_SIZE"))
        throw train::TrainError(
            decouple::error_at("--nproc", "WORLD_SIZE is set already: this process is a rank; start ranks one way, not both").message);
      return train::run_local_ranks(argc, argv, a.nproc);
    }
    return run_training(a);
  } catch (const std::bad_alloc&) {
    const std::string& input = !a.config.empty() ? a.config : !a.resume.empty() ? a.resume : a.style_table;
    std::cerr << decouple::error_at("decouple-train", "out of memory" + (input.empty() ? "" : " (" + input + ")")).message << '\n';
    return 1;
  } catch (const std::exception& e) {
    const char* rank = std::getenv("RANK");
    std::cerr << (std::getenv("WORLD_SIZE") && rank ? std::string("[rank ") + rank + "] " : std::string()) << e.what() << '\n';
    return 1;
  }
}
