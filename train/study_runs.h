#pragma once
// What the studies that train several runs share (`sweep`, `cv`): a run folder kept, resumed or
// trained, the stage results a run recorded, and a plot drawn by gnuplot. No LibTorch here.

#include "trainer.h"

#include <functional>
#include <string>
#include <vector>

namespace decouple::train {

/// The stage results a finished (or partly finished) run recorded in its summary.json; empty when
/// it has none yet. Throws TrainError when the file is not a run summary.
std::vector<StageResult> recorded_stages(const std::string& run);

/// Trains `config` into its run folder, unless that folder holds a run of it already: one with
/// every stage recorded is kept, one without is resumed. A folder made with another config is
/// refused (TrainError naming it), so a study never mixes runs of two recipes. `what` (such as
/// "fold 2 of 4") goes into the log lines.
void train_or_keep(const ExperimentConfig& config, const TrainOptions& options, const std::string& what);

/// Draws a study's plot `png` with `draw` when `gnuplot` is on the PATH; without it (or with
/// gnuplot ""), a note on `log` that the study has no plot. Throws TrainError when drawing fails.
void plot_or_note(const std::string& gnuplot, const std::string& png, const std::function<Status()>& draw,
                  const std::function<void(const std::string&)>& log);

/// Draws `script` (gnuplot commands after the terminal and output lines, which this adds: an
/// 800 x 520 PNG) into `png`, written beside it and renamed into place.
Status draw_plot(const std::string& script, const std::string& png, const std::string& gnuplot);

}  // namespace decouple::train
