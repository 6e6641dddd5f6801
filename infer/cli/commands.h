#pragma once
// Subcommands of the `decouple` command line. Each add_* registers one group of subcommands on the
// app; a command's work returns a Status, and the one Reporter prints a failure (one line on
// stderr) and turns it into exit code 1.

#include "core/result.h"
#include "decoupling/layers.h"
#include "files/user_files.h"
#include "formats/clip_files.h"
#include "motion/asf_amc.h"
#include "runtime/decoupler.h"

#include <CLI/CLI.hpp>

#include <functional>
#include <ostream>
#include <string>

namespace decouple::cli {

/// Reports what commands return: the first failure's message goes to stderr, and the process then
/// exits with 1.
/// Where a command reports what it wrote to `out`: stdout, or stderr when `out` is stdout itself
/// (`-o -`), so the report does not land inside the written clip.
std::ostream& report_stream(const std::string& out);

class Reporter {
 public:
  /// A CLI11 callback that runs `work` and reports its result.
  std::function<void()> callback(std::function<Status()> work);
  /// Prints a failed `status` and marks the run failed; success is silent.
  void report(const Status& status);
  int exit_code() const { return exit_code_; }

 private:
  int exit_code_ = 0;
};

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

/// `decouple info`, `resample`, `convert` and `render`: one clip or several, no model.
void add_clip_commands(CLI::App& app, Reporter& reporter);
/// `decouple synth`, `features` and `dataset`: the corpus, the features and the data sets.
void add_data_commands(CLI::App& app, Reporter& reporter);
/// `decouple check`, `split`, `modulate`, `mix` and `blend`: the model and the editing operations.
void add_layer_commands(CLI::App& app, Reporter& reporter);
/// `decouple stream MODEL`: live decoupling of BVH frames from stdin to stdout.
void add_stream_command(CLI::App& app, Reporter& reporter);
/// `decouple evaluate MODEL CORPUS`: recovered E* against E_true on a synthetic corpus.
void add_evaluate_command(CLI::App& app, Reporter& reporter);
/// `decouple metrics CLIP`: foot skate, contacts and contact agreement of clips.
void add_metrics_command(CLI::App& app, Reporter& reporter);
/// `decouple view DIR`: the web viewer for DIR's BVH files on localhost.
void add_view_command(CLI::App& app, Reporter& reporter);

/// Registers how clip files that are not BVH are read: `--asf FILE` (the skeleton of .amc clips;
/// default SS.asf beside SS_TT.amc) and `--amc-fps HZ` (AMC files carry no frame rate; CMU's 120).
void add_clip_read_options(CLI::App* cmd, ClipFileOptions& options, bool sampling_rate = true);

/// `decouple calibrate MODEL TAKE...`: an actor calibration (runtime/actor.h) from neutral takes.
void add_calibrate_command(CLI::App& app, Reporter& reporter);
/// `decouple adapt MODEL TAKE... -o MODEL`: the model's output layer refitted to one person (runtime/adapt.h).
void add_adapt_command(CLI::App& app, Reporter& reporter);
/// Registers an actor calibration option (`--actor FILE`, or another `name`) on `cmd`.
void add_actor_option(CLI::App* cmd, std::string& path, const std::string& name = "--actor",
                      const std::string& what = "the clip's performer");

/// Registers `--joint-map FILE` on `cmd`.
void add_joint_map_option(CLI::App* cmd, std::string& path);

/// Options every command on a model takes: the model file, the activity filter, how clips are
/// read and how clips on other rigs are mapped.
struct ModelOptions {
  std::string model;
  ClipFileOptions read;
  std::string joint_map;  ///< "" = joints matched by role, rest pose, units and up axis found
  double activity_gain = 2.0, activity_exponent = 4.0;
  std::string precision = "float32";    ///< a precision_name (runtime/network.h)
  std::string actor;                    ///< the clip's performer's calibration (--actor), "" for none
  std::string finger_posture = "take";  ///< --finger-posture: "take" from each clip, "model" predicted (SplitSettings)
  ActivityFilter filter() const { return ActivityFilter{activity_gain, activity_exponent}; }
  /// SplitSettings::finger_posture_from_take as --finger-posture (checked to be take or model) says.
  bool finger_posture_from_take() const { return finger_posture == "take"; }
};
/// Registers `--finger-posture take|model` (SplitSettings::finger_posture_from_take) on a command
/// that splits clips.
void add_finger_posture_option(CLI::App* cmd, std::string& posture);
/// Registers ModelOptions on `cmd` (the model as the first positional argument).
void add_model_options(CLI::App* cmd, ModelOptions& options);
/// Registers `--precision float32|float16|bfloat16` (the network's arithmetic) on `cmd`.
void add_precision_option(CLI::App* cmd, std::string& precision);

/// Loads `model` to run in `precision` (a precision_name). When this CPU lacks the precision's
/// instructions the network runs in float32, and a one-line note on stderr says so.
Result<Decoupler> load_decoupler(const std::string& model, const std::string& precision);

/// Registers `--no-foot-fix` on an editing command (the foot clean-up, runtime/foot_fix.h, is on
/// by default).
void add_foot_fix_option(CLI::App* cmd, bool& no_foot_fix);

}  // namespace decouple::cli
