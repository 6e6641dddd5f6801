#include "cli/commands.h"

#include "core/text.h"

#include <cmath>
#include <cstdlib>
#include <iostream>

namespace decouple::cli {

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

void add_clip_read_options(CLI::App* cmd, ClipReadOptions& options) {
  cmd->add_option("--asf", options.asf, "Skeleton of .amc clips (default: SS.asf beside SS_TT.amc)");
  cmd->add_option("--amc-fps", options.amc_frame_rate, "Frame rate of .amc clips, which carry none")
      ->capture_default_str()
      ->check(frame_rate());
}

void add_model_options(CLI::App* cmd, ModelOptions& o) {
  cmd->add_option("model", o.model, "Model file (.dcm) from decouple-train export")->required();
  cmd->add_option("--activity-gain", o.activity_gain, "g of the activity filter A = clamp((tanh(angle) g)^b, 0, 1)")
      ->capture_default_str()
      ->check(positive_number());
  cmd->add_option("--activity-exponent", o.activity_exponent, "b of the activity filter")->capture_default_str()->check(positive_number());
  add_clip_read_options(cmd, o.read);
}

}  // namespace decouple::cli
