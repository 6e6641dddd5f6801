// `decouple-train`: trains Decouple's networks. Exceptions from train/ are caught here, once, and
// printed as one line.
//
//   decouple-train CONFIG [--set key=value]... [--stages a,b,c] [--nproc N]
//   decouple-train --resume RUN [--stages ...] [--nproc N]
//   decouple-train export RUN [-o model.dcm] [--float16]
//   decouple-train env [--json] [--threads N]
//   decouple-train sweep CONFIG --hidden 300,150,50,15 [--set key=value]...
//   decouple-train style TABLE.tsv [--window S] [--hop S] [--json FILE]

#include "core/file_io.h"
#include "core/text.h"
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

}  // namespace

int main(int argc, char** argv) {
  decouple::train::sleep_idle_threads(argv);
  decouple::train::keep_freed_memory();
  CLI::App app{"decouple-train: train Decouple's networks (LibTorch)"};
  app.set_version_flag("--version", "decouple-train 0.1.0");
  app.require_subcommand(0, 1);

  std::string config, resume, stages;
  std::vector<std::string> sets;
  app.add_option("config", config, "Experiment config (YAML), e.g. configs/quickstart.yaml");
  app.add_option("--set", sets, "Override a config key, e.g. --set stages.autoencoder.epochs=5");
  app.add_option("--resume", resume, "Continue the run in this folder from its last checkpoint");
  app.add_option("--stages", stages, "Stages to run, comma-separated: autoencoder,correlation,finetune");
  int nproc = 1;
  app.add_option("--nproc", nproc,
                 "Train with N processes on this machine, data parallel (c10d, Gloo); across machines set WORLD_SIZE, RANK, "
                 "MASTER_ADDR and MASTER_PORT instead (README)")
      ->check(CLI::Range(1, 256));

  bool json = false;
  int threads = 0;
  CLI::App* env = app.add_subcommand("env", "Print LibTorch version, threads and the BLAS in use, with a matmul speed check");
  env->add_flag("--json", json, "Print JSON (as recorded in run metadata)");
  env->add_option("--threads", threads, "Set the intra-op thread count first (capped at the cores this process may use)")
      ->check(CLI::Range(1, 1 << 20));

  std::string export_run, export_output;
  bool float16 = false;
  CLI::App* exporter = app.add_subcommand("export", "Write a trained run's model file (checked against LibTorch on reload)");
  exporter->add_option("run", export_run, "Run folder, e.g. runs/train/quickstart")->required();
  exporter->add_option("-o,--output", export_output, "Model file to write (default RUN/model.dcm)");
  exporter->add_flag("--float16", float16, "Store weights as float16 (half the size)");

  std::string sweep_config, sweep_sizes;
  std::vector<std::string> sweep_sets;
  CLI::App* sweep = app.add_subcommand(
      "sweep", "Train CONFIG once per autoencoder size, then a table (CSV, Markdown) and a plot of the test errors in one folder");
  sweep->add_option("config", sweep_config, "Experiment config (YAML)")->required();
  sweep->add_option("--hidden", sweep_sizes, "Sizes, comma-separated (network.hidden and network.correlation_hidden of each run)")
      ->required();
  sweep->add_option("--set", sweep_sets, "Override a config key in every run, e.g. --set data.split.by=frame");

  std::string style_table, style_json_path;
  decouple::train::StyleOptions style_options;
  int style_threads = 1;
  CLI::App* style = app.add_subcommand(
      "style", "Style recognition accuracy of each layer in TABLE.tsv (file, content, style, layer), leave-one-content-out");
  style->add_option("table", style_table, "Tab-separated table with the header: file content style layer (layer O = the originals)")
      ->required();
  style->add_option("--window", style_options.window_s, "Window length in seconds")->capture_default_str()->check(CLI::Range(0.05, 60.0));
  style->add_option("--hop", style_options.hop_s, "Seconds between windows")->capture_default_str()->check(CLI::Range(0.01, 60.0));
  style->add_option("--hidden", style_options.hidden, "Hidden units of the classifier")->capture_default_str()->check(CLI::Range(1, 4096));
  style->add_option("--epochs", style_options.epochs, "Full-batch Adam steps")->capture_default_str()->check(CLI::Range(1, 100000));
  style->add_option("--seed", style_options.seed, "Seed of the classifier's initial weights")->capture_default_str();
  style->add_option("--threads", style_threads, "LibTorch threads (the result is the same for a seed and thread count)")
      ->capture_default_str()
      ->check(CLI::Range(1, 1024));
  style->add_option("--json", style_json_path, "Also write the accuracies, per held-out content too, as JSON");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    if (env->parsed()) {
      print_env(json, threads);
      return finish();
    }
    if (style->parsed()) {
      decouple::train::set_threads(style_threads);
      const decouple::Result<std::vector<decouple::train::StyleSample>> table = decouple::train::read_style_table(style_table);
      if (!table) throw decouple::train::TrainError(table.message());
      const std::string folder = std::filesystem::path(style_table).parent_path().string();
      const auto rows = decouple::train::style_accuracy(table.value(), folder.empty() ? "." : folder, style_options,
                                                        [](const std::string& line) { std::cerr << line << '\n'; });
      if (!rows) throw decouple::train::TrainError(rows.message());
      if (!style_json_path.empty()) {
        const decouple::Status s =
            decouple::write_file_atomically(style_json_path, decouple::train::style_json(rows.value(), style_options));
        if (!s.ok()) throw decouple::train::TrainError(s.message());
      }
      std::cout << decouple::train::style_markdown(rows.value());
      return finish();
    }
    if (sweep->parsed()) {
      decouple::train::SweepOptions so;
      so.config = sweep_config;
      so.sets = sweep_sets;
      so.hidden = decouple::train::parse_sizes(sweep_sizes);
      so.progress = isatty(STDERR_FILENO);
      so.log = [](const std::string& line) { std::cerr << line << '\n'; };
      const std::string folder = decouple::train::run_sweep(so);
      const decouple::Result<std::string> table = decouple::read_file(folder + "/sweep.md");
      if (table) std::cout << table.value();
      std::cout << "sweep folder: " << folder << '\n';
      return finish();
    }
    if (exporter->parsed()) {
      std::cout << decouple::train::export_model(export_run, export_output, float16) << '\n';
      return finish();
    }
    if (config.empty() && resume.empty())
      throw decouple::train::TrainError(decouple::error_at("decouple-train", "give a CONFIG or --resume RUN (see --help)").message);
    if (nproc > 1) {
      if (std::getenv("WORLD_SIZE"))
        throw decouple::train::TrainError(
            decouple::error_at("--nproc", "WORLD_SIZE is set already: this process is a rank; start ranks one way, not both").message);
      return decouple::train::run_local_ranks(argc, argv, nproc);
    }
    const decouple::Result<decouple::train::Rendezvous> rendezvous = decouple::train::rendezvous_from_environment();
    if (!rendezvous) throw decouple::train::TrainError(rendezvous.message());
    std::shared_ptr<decouple::train::ProcessGroup> group;
    if (rendezvous.value().world > 1) {
      decouple::Result<std::shared_ptr<decouple::train::ProcessGroup>> joined = decouple::train::ProcessGroup::join(rendezvous.value());
      if (!joined) throw decouple::train::TrainError(joined.message());
      group = joined.value();
    }
    const bool lead = !group || group->rank() == 0;
    if (!config.empty() && !resume.empty())
      throw decouple::train::TrainError(
          decouple::error_at("decouple-train", "give a CONFIG or --resume RUN, not both (a run resumes with its own config.yaml)").message);
    decouple::train::TrainOptions options;
    std::stringstream list(stages);
    for (std::string s; std::getline(list, s, ',');) {
      const std::optional<decouple::Stage> stage = decouple::enum_from_name<decouple::Stage>(s);
      if (!stage)
        throw decouple::train::TrainError(
            decouple::error_at("decouple-train", "--stages: unknown stage '" + s + "' (stages: autoencoder, correlation, finetune)")
                .message);
      options.stages.push_back(*stage);
    }
    std::string path = config;
    if (!resume.empty()) {
      options.resume = true;
      path = (std::filesystem::path(resume) / "config.yaml").string();
      if (!std::filesystem::exists(path))
        throw decouple::train::TrainError(decouple::error_at(resume, "not a run folder (no config.yaml)").message);
    }
    decouple::Result<decouple::ExperimentConfig> loaded = decouple::load_experiment(path, sets);
    if (!loaded) throw decouple::train::TrainError(loaded.message());
    decouple::ExperimentConfig c = loaded.value();
    if (!resume.empty()) {  // the folder may have moved since it was written
      const std::filesystem::path folder = std::filesystem::path(resume).lexically_normal();
      c.run.output = folder.parent_path().string();
      c.run.name = folder.filename().string();
    }
    options.progress = lead && isatty(STDERR_FILENO);
    if (lead) options.log = [](const std::string& line) { std::cerr << line << '\n'; };  // rank 0 speaks for all
    options.group = group;
    options.local_ranks = rendezvous.value().local_world;
    if (group && lead) std::cerr << "decouple-train: " << group->world() << " ranks\n";
    const auto results = decouple::train::run_experiment(c, options);
    if (!lead) return finish();
    auto cell = [](double v, int digits) { return std::isfinite(v) ? decouple::number_text(v, digits) : std::string("-"); };
    std::cout
        << "| stage | optimizer | epochs | train MSE | test MSE | test angle error (deg) | seconds |\n|---|---|---|---|---|---|---|\n";
    for (const auto& r : results)
      std::cout << "| " << decouple::enum_name(r.stage) << " | " << decouple::enum_name(r.optimizer) << " | " << r.epochs << " | "
                << cell(r.train_mse, 4) << " | " << cell(r.test_mse, 4) << " | " << cell(r.test_angle_deg, 3) << " | " << cell(r.seconds, 3)
                << " |\n";
    std::cout << "run folder: " << decouple::train::run_folder(c) << '\n';
  } catch (const std::exception& e) {
    const char* rank = std::getenv("RANK");
    std::cerr << (std::getenv("WORLD_SIZE") && rank ? std::string("[rank ") + rank + "] " : std::string()) << e.what() << '\n';
    return 1;
  }
  return finish();
}
