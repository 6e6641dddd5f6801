#include "study_runs.h"

#include "core/file_io.h"

#include <nlohmann/json.hpp>

#include <cstdio>
#include <cstdlib>
#include <filesystem>

namespace decouple::train {
namespace fs = std::filesystem;

std::vector<StageResult> recorded_stages(const std::string& run) {
  const std::string path = run + "/summary.json";
  if (!fs::exists(path)) return {};
  const std::string text = value_or_throw(read_file(path));
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.contains("stages") || !j["stages"].is_array())
    throw TrainError(error_at(path, "not a run summary (no stages list); delete the run to train it again").message);
  std::vector<StageResult> out;
  for (const nlohmann::json& s : j["stages"]) out.push_back(value_or_throw(parse_result(s.dump(), path)));
  return out;
}

void train_or_keep(const ExperimentConfig& config, const TrainOptions& options, const std::string& what) {
  const std::string run = run_folder(config);
  if (!fs::exists(run + "/config.yaml")) {
    if (options.log) options.log("training " + run + ", " + what);
    run_experiment(config, options);
    return;
  }
  // A run of this study made before: kept or resumed, but only with the config asked for now.
  // The saved config is read again, so keys added since (each defaulting to the old behaviour)
  // do not make a finished run look like another recipe.
  Result<ExperimentConfig> saved = load_experiment(run + "/config.yaml", {});
  if (!saved || saved.value().to_yaml() != config.to_yaml())
    throw TrainError(error_at(run,
                              "this run was trained with another config; delete the folder, or run the study under another "
                              "--set run.name=NAME")
                         .message);
  if (recorded_stages(run).size() < 3) {
    if (options.log) options.log("resuming " + run + ", " + what);
    TrainOptions resumed = options;
    resumed.resume = true;
    run_experiment(config, resumed);
  } else if (options.log) {
    options.log(run + " is trained, kept (" + what + ")");
  }
}

void plot_or_note(const std::string& gnuplot, const std::string& png, const std::function<Status()>& draw,
                  const std::function<void(const std::string&)>& log) {
  if (gnuplot.empty()) return;
  if (std::system(("command -v " + gnuplot + " > /dev/null 2>&1").c_str()) != 0) {
    if (log) log("note: " + gnuplot + " not found (apt-get install gnuplot-nox), so no " + fs::path(png).filename().string());
    return;
  }
  throw_if_error(draw());
}

Status draw_plot(const std::string& script, const std::string& png, const std::string& gnuplot) {
  const std::string temp = temporary_path_for(png);
  std::string quoted;  // a gnuplot single-quoted string writes ' as ''
  for (char ch : temp) quoted += ch == '\'' ? std::string("''") : std::string(1, ch);
  const std::string text = "set terminal pngcairo size 800,520 font 'sans,11'\nset output '" + quoted + "'\n" + script;
  FILE* pipe = ::popen((gnuplot + " 2>&1").c_str(), "w");
  if (!pipe) return error_at(png, "cannot start " + gnuplot);
  const bool written = std::fwrite(text.data(), 1, text.size(), pipe) == text.size();
  const int status = ::pclose(pipe);
  if (!written || status != 0 || !fs::exists(temp)) {
    std::remove(temp.c_str());
    return error_at(png, gnuplot + " failed to draw the plot");
  }
  if (std::rename(temp.c_str(), png.c_str()) != 0) {
    std::remove(temp.c_str());
    return error_at(png, "cannot rename the plot into place");
  }
  return Status::success();
}

}  // namespace decouple::train
