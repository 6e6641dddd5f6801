#include "cli/commands.h"

#include "core/file_io.h"

#include "config/config_reader.h"
#include "core/text.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>

namespace decouple::cli {

std::ostream& report_stream(const std::string& out) { return is_standard_output(out) ? std::cerr : std::cout; }

std::function<void()> Reporter::callback(std::function<Status()> work) {
  return [this, work = std::move(work)] { report(work()); };
}

void Reporter::report(const Status& status) {
  if (status.ok()) return;
  std::cerr << status.message() << '\n';
  exit_code_ = 1;
}

namespace {

// A validator accepting finite numbers for which `accept` holds, otherwise "must be WHAT, got 'TEXT'".
// Text that is not a number is left to the option's own conversion, which names the option.
template <class Accept>
CLI::Validator number_check(std::string what, Accept accept, std::string name) {
  return CLI::Validator(
      [what, accept](std::string& text) -> std::string {
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (end == text.c_str() || *end != '\0') return {};
        if (!std::isfinite(v) || !accept(v)) return "must be " + what + ", got '" + text + "'";
        return {};
      },
      std::move(name));
}

}  // namespace

CLI::Validator finite_number() {
  return number_check(
      "a finite number", [](double) { return true; }, "FINITE");
}

CLI::Validator positive_number() {
  return number_check(
      "a finite number above 0", [](double v) { return v > 0.0; }, "POSITIVE");
}

CLI::Validator number_in(double lo, double hi) {
  return number_check(
      "a number from " + number_text(lo) + " to " + number_text(hi), [lo, hi](double v) { return v >= lo && v <= hi; },
      "[" + number_text(lo) + " - " + number_text(hi) + "]");
}

CLI::Validator whole_number() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        // CLI11 converts "-1" to an unsigned option by wrapping it to 2^64 - 1.
        if (text.empty() || text.size() > 19 || text.find_first_not_of("0123456789") != std::string::npos)
          return "must be a whole number (digits only, no sign), got '" + text + "'";
        return {};
      },
      "UINT");
}

CLI::Validator frame_rate() {
  return number_check(
      "a frame rate from 1 to 1000 Hz", [](double v) { return v >= 1.0 && v <= 1000.0; }, "HZ");
}

void add_clip_read_options(CLI::App* cmd, ClipFileOptions& options, bool sampling_rate) {
  CLI::Option* asf = cmd->add_option("--asf", options.amc.asf, "Skeleton of .amc clips (default: SS.asf beside SS_TT.amc)");
  cmd->add_option("--amc-fps", options.amc.amc_frame_rate, "Frame rate of .amc clips, which carry none")
      ->capture_default_str()
      ->check(frame_rate());
  cmd->add_option("--animation", options.gltf.animation, "The animation of .glb/.gltf clips: its name or index (default: the first)");
  if (sampling_rate)
    cmd->add_option("--fps", options.gltf.fps, "Frame rate .glb/.gltf animations are sampled at (default: their keys' own rate)")
        ->check(frame_rate());
  cmd->add_option("--rest-frame", options.rest_frame,
                  "A frame of the input clips that stands in the rig's rest pose (T-pose), for FBX, BVH or AMC files whose zero "
                  "pose is not one (an FBX without its mesh holds the pose it was saved in)")
      ->check(CLI::NonNegativeNumber);
  options.warn = [](const std::string& line) { std::cerr << "warning: " << line << '\n'; };
  // A skeleton given for BVH clips would be ignored, and the user would believe it was used.
  cmd->parse_complete_callback([cmd, asf] {
    if (asf->count() == 0) return;
    for (const CLI::Option* option : cmd->get_options())
      for (const std::string& value : option->results())
        // mix takes "clip.amc:0.7".
        if (option != asf && (is_amc_path(value) || is_amc_path(value.substr(0, value.rfind(':'))))) return;
    throw CLI::ValidationError("--asf", "no input is an .amc clip; BVH files carry their own skeleton");
  });
}

void add_finger_posture_option(CLI::App* cmd, std::string& posture) {
  cmd->add_option("--finger-posture", posture,
                  "Whose the fingers' and thumbs' posture is: take (the clip's own, its mean so far frame by frame, left in "
                  "B': CMU's finger channels are posture, about 4 degrees within a take and 20 between people) or model "
                  "(what the model predicts; the rest is E*)")
      ->capture_default_str()
      ->check(CLI::IsMember({"take", "model"}));
}

void add_actor_option(CLI::App* cmd, std::string& path, const std::string& name, const std::string& what) {
  cmd->add_option(name, path,
                  "Actor calibration of " + what + " (decouple calibrate): their constant posture is removed before the activity filter");
}

void add_joint_map_option(CLI::App* cmd, std::string& path) {
  cmd->add_option("--joint-map", path,
                  "YAML joint map for clips on another rig: joints (model joint: rig joint), rest, units, up (see models/README.md)");
}

void add_model_options(CLI::App* cmd, ModelOptions& o) {
  cmd->add_option("model", o.model, "Model file (.dcm) from decouple-train export")->required();
  cmd->add_option("--activity-gain", o.activity_gain, "g of the activity filter A = clamp((tanh(angle) g)^b, 0, 1)")
      ->capture_default_str()
      ->check(positive_number());
  cmd->add_option("--activity-exponent", o.activity_exponent, "b of the activity filter")->capture_default_str()->check(positive_number());
  add_precision_option(cmd, o.precision);
  add_clip_read_options(cmd, o.read);
  add_joint_map_option(cmd, o.joint_map);
}

void add_precision_option(CLI::App* cmd, std::string& precision) {
  cmd->add_option("--precision", precision,
                  "Arithmetic of the network: float32; float16 (weights rounded to half, float32 sums; needs F16C); bfloat16 "
                  "(weights and layer inputs rounded to bfloat16, float32 sums; needs AVX-512 BF16). Falls back to float32")
      ->capture_default_str()
      ->check(CLI::IsMember({"float32", "float16", "bfloat16"}));
}

Result<Decoupler> load_decoupler(const std::string& model, const std::string& precision) {
  Result<Precision> p = parse_precision(precision, "--precision");
  if (!p) return p.status().error();
  NetworkOptions options;
  options.precision = p.value();
  Result<Decoupler> d = Decoupler::load(model, options);
  if (d && d.value().network().precision() != p.value())
    std::cerr << model << ": note: this CPU has no " << (p.value() == Precision::kBFloat16 ? "AVX-512 BF16" : "F16C with AVX2")
              << " instructions; the network runs in float32\n";
  return d;
}

void add_foot_fix_option(CLI::App* cmd, bool& no_foot_fix) {
  cmd->add_flag("--no-foot-fix", no_foot_fix,
                "Leave the feet as the edit makes them; by default each foot follows the mechanics clip's foot while that one is on the "
                "ground (two-bone IK on the leg, eased in and out)");
}

}  // namespace decouple::cli
