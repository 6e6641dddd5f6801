#include "sweep.h"

#include "study_runs.h"

#include "core/enum_names.h"
#include "core/file_io.h"
#include "core/text.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>
#include <sstream>

namespace decouple::train {
namespace fs = std::filesystem;
namespace {

constexpr Stage kStages[] = {Stage::kAutoencoder, Stage::kCorrelation, Stage::kFinetune};

const StageResult* find_stage(const SweepRow& row, Stage stage) {
  for (const StageResult& r : row.stages)
    if (r.stage == stage) return &r;
  return nullptr;
}

std::string cell(double v, int digits) { return std::isfinite(v) ? number_text(v, digits) : std::string(); }

// Test MSE of every stage against size on log-log axes (the data inline).
Status plot_sweep(const std::vector<SweepRow>& rows, const std::string& png, const std::string& gnuplot) {
  std::ostringstream script;
  script << "set title 'Test MSE against autoencoder size'\n"
         << "set xlabel 'hidden units'\nset ylabel 'test MSE'\nset logscale xy\nset grid\nset key top right\n"
         << "$data << EOD\n";
  for (const SweepRow& row : rows) {
    script << row.hidden;
    for (Stage s : kStages) {
      const StageResult* r = find_stage(row, s);
      script << ' ' << (r && std::isfinite(r->test_mse) ? number_text(r->test_mse, 9) : std::string("NaN"));
    }
    script << '\n';
  }
  script << "EOD\n"
         << "plot $data using 1:2 with linespoints lw 2 pt 7 title 'autoencoder', "
         << "$data using 1:3 with linespoints lw 2 pt 5 title 'correlation (code units)', "
         << "$data using 1:4 with linespoints lw 2 pt 9 title 'fine-tuned'\n";
  return draw_plot(script.str(), png, gnuplot);
}

}  // namespace

std::vector<int> parse_sizes(const std::string& text) {
  std::vector<int> sizes;
  std::set<int> seen;
  // getline drops a last empty item: "30,20," would pass as 30,20.
  if (!text.empty() && text.back() == ',')
    throw TrainError(error_at("decouple-train", "--hidden: '" + text + "' ends with a comma (sizes are comma-separated: 300,150)").message);
  std::stringstream list(text);
  for (std::string item; std::getline(list, item, ',');) {
    char* end = nullptr;
    const long v = std::strtol(item.c_str(), &end, 10);
    if (item.empty() || *end != '\0' || v < 1 || v > 100000)
      throw TrainError(error_at("decouple-train", "--hidden: '" + item + "' is not a whole number of units from 1 to 100000").message);
    if (!seen.insert(static_cast<int>(v)).second)
      throw TrainError(error_at("decouple-train", "--hidden: " + item + " is listed twice").message);
    sizes.push_back(static_cast<int>(v));
  }
  if (sizes.empty()) throw TrainError(error_at("decouple-train", "--hidden: give at least one size, e.g. 300,150,50,15").message);
  return sizes;
}

std::string sweep_csv(const std::vector<SweepRow>& rows) {
  std::string csv = "hidden";
  for (Stage s : kStages)
    for (const char* what : {"test_mse", "test_angle_error_deg", "epochs", "seconds"}) csv += std::string(",") + enum_name(s) + "_" + what;
  csv += '\n';
  for (const SweepRow& row : rows) {
    csv += std::to_string(row.hidden);
    for (Stage s : kStages) {
      const StageResult* r = find_stage(row, s);
      csv += r ? "," + cell(r->test_mse, 9) + "," + cell(r->test_angle_deg, 9) + "," + std::to_string(r->epochs) + "," + cell(r->seconds, 6)
               : std::string(",,,,");
    }
    csv += '\n';
  }
  return csv;
}

std::string sweep_markdown(const std::vector<SweepRow>& rows, const std::string& config) {
  std::string md = "# Autoencoder size sweep of " + config +
                   "\n\nTest MSE in raw units (quaternion components; code units for the correlation stage), angle errors in "
                   "degrees, times in seconds. Each size is its own run folder (hN) with its summary.json (data, BLAS, threads).\n\n"
                   "| hidden | autoencoder test MSE | autoencoder angle error | correlation test MSE | fine-tuned test MSE | fine-tuned "
                   "angle error | epochs (a / c / f) | seconds |\n|---|---|---|---|---|---|---|---|\n";
  for (const SweepRow& row : rows) {
    const StageResult* a = find_stage(row, Stage::kAutoencoder);
    const StageResult* c = find_stage(row, Stage::kCorrelation);
    const StageResult* f = find_stage(row, Stage::kFinetune);
    auto num = [](const StageResult* r, double StageResult::*field) { return r ? cell(r->*field, 4) : std::string("-"); };
    auto epochs = [](const StageResult* r) { return r ? std::to_string(r->epochs) : std::string("-"); };
    double seconds = 0;
    for (const StageResult& r : row.stages) seconds += std::isfinite(r.seconds) ? r.seconds : 0.0;
    md += "| " + std::to_string(row.hidden) + " | " + num(a, &StageResult::test_mse) + " | " + num(a, &StageResult::test_angle_deg) +
          " | " + num(c, &StageResult::test_mse) + " | " + num(f, &StageResult::test_mse) + " | " + num(f, &StageResult::test_angle_deg) +
          " | " + epochs(a) + " / " + epochs(c) + " / " + epochs(f) + " | " + fixed_text(seconds, 1) + " |\n";
  }
  return md;
}

std::string run_sweep(const SweepOptions& o) {
  const ExperimentConfig base = value_or_throw(load_experiment(o.config, o.sets));
  const std::string folder = (fs::path(base.run.output) / (base.run.name + "-sweep")).lexically_normal().string();
  std::vector<SweepRow> rows;
  for (std::size_t k = 0; k < o.hidden.size(); ++k) {
    const int h = o.hidden[k];
    std::vector<std::string> sets = o.sets;
    for (const std::string& s : {"network.hidden=" + std::to_string(h), "network.correlation_hidden=" + std::to_string(h),
                                 "run.output=" + folder, "run.name=h" + std::to_string(h)})
      sets.push_back(s);
    const ExperimentConfig c = value_or_throw(load_experiment(o.config, sets));
    const std::string run = run_folder(c);
    TrainOptions t;
    t.progress = o.progress;
    t.log = o.log;
    train_or_keep(c, t, "size " + std::to_string(h) + " (" + std::to_string(k + 1) + " of " + std::to_string(o.hidden.size()) + ")");
    rows.push_back({h, run, recorded_stages(run)});
  }
  auto write = [&](const std::string& name, const std::string& text) { throw_if_error(write_file_atomically(folder + "/" + name, text)); };
  write("sweep.csv", sweep_csv(rows));
  write("sweep.md", sweep_markdown(rows, o.config));
  const std::string png = folder + "/sweep.png";
  plot_or_note(
      o.gnuplot, png, [&] { return plot_sweep(rows, png, o.gnuplot); }, o.log);
  return folder;
}

}  // namespace decouple::train
