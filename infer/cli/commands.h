#pragma once
// Subcommands of the `decouple` command line. Each add_* registers one subcommand on the app; its
// callback does the work and returns the process exit code through `exit_code`.

#include "motion/clip.h"

#include <CLI/CLI.hpp>

#include <optional>
#include <string>

namespace decouple::cli {

/// `v` with exactly `decimals` digits after the point, for messages and tables.
std::string fixed(double v, int decimals);

/// Prints a one-line error on stderr and marks the command failed (exit code 1).
void report(const std::string& message, int& exit_code);

/// Checks for floating-point options, one message each. CLI11's own Range and PositiveNumber let
/// "nan" through (every comparison with NaN is false), and PositiveNumber lets "inf" through.
/// finite_number: any finite value; positive_number: finite and above 0; number_in: finite and in
/// [lo, hi]; frame_rate: 1 to 1000 Hz (CMU captures at 120, some systems at 480).
CLI::Validator finite_number();
CLI::Validator positive_number();
CLI::Validator number_in(double lo, double hi);
CLI::Validator frame_rate();
/// A whole number of at most 19 digits, no sign (for unsigned options such as seeds).
CLI::Validator whole_number();

/// Reads a BVH file; on failure reports the error and returns nullopt.
std::optional<Clip> load_clip(const std::string& path, int& exit_code);

/// `decouple info clip.bvh [--joints] [--json]`: skeleton and timing summary of a clip.
void add_info_command(CLI::App& app, int& exit_code);

/// `decouple resample clip.bvh --fps 30 -o out.bvh`: the clip at another frame rate.
void add_resample_command(CLI::App& app, int& exit_code);

/// `decouple synth --out DIR [--seed N] ...`: the synthetic corpus with ground truth.
void add_synth_command(CLI::App& app, int& exit_code);

/// `decouple features clip.bvh [--csv out.csv] [--config cfg.yaml] [--set k=v]... [--contacts truth.csv]`.
void add_features_command(CLI::App& app, int& exit_code);

/// `decouple dataset CONFIG [--set k=v]... [--no-cache]`: prepares the data sets, prints sizes,
/// time and peak memory.
void add_dataset_command(CLI::App& app, int& exit_code);

/// `decouple check|split|modulate|mix|blend MODEL ...`: the model check and the editing operations.
void add_edit_commands(CLI::App& app, int& exit_code);

/// `decouple render clip.bvh... --frames 0,60 -o out.png`: skeletons side by side.
void add_render_command(CLI::App& app, int& exit_code);

/// `decouple view DIR`: the web viewer for DIR's BVH files on localhost.
void add_view_command(CLI::App& app, int& exit_code);

/// `decouple stream MODEL`: live decoupling of BVH frames from stdin to stdout.
void add_stream_command(CLI::App& app, int& exit_code);

/// `decouple evaluate MODEL CORPUS`: recovered E* against E_true on a synthetic corpus.
void add_evaluate_command(CLI::App& app, int& exit_code);

}  // namespace decouple::cli
