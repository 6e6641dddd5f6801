// `decouple calibrate MODEL TAKE... -o actor.yaml`: what is constant about one person against the
// model (runtime/actor.h), measured on their neutral takes, in a YAML file that every command
// that decouples takes as `--actor`.

#include "cli/commands.h"

#include "core/file_io.h"
#include "core/text.h"
#include "runtime/actor.h"
#include "runtime/adapt.h"
#include "runtime/clip_split.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>

namespace decouple::cli {

namespace {

// What calibrate and adapt take: a model, one person's neutral takes and the file to write.
struct CalibrateOptions : ModelOptions {
  std::vector<std::string> takes;
  std::string out;
};

// What calibrate and adapt start from: the model, the joint map and the takes, read.
struct PersonTakes {
  Decoupler model;
  MapRequest request;
  std::vector<Clip> clips;
};

Result<PersonTakes> read_person_takes(const CalibrateOptions& o) {
  Result<Decoupler> d = load_decoupler(o.model, o.precision);
  if (!d) return d.status().error();
  Result<MapRequest> request = read_joint_map(o.joint_map);
  if (!request) return request.status().error();
  std::vector<Clip> clips;
  for (const std::string& path : o.takes) {
    Result<Clip> clip = read_clip_file(path, o.read);
    if (!clip) return clip.status().error();
    clips.push_back(std::move(clip).value());
  }
  return PersonTakes{std::move(d).value(), std::move(request).value(), std::move(clips)};
}

// The table of the largest offsets, and a warning per take that does not look neutral.
void report_calibration(const ActorCalibration& a, const std::string& out) {
  std::vector<int> order;
  for (int j = 0; j < static_cast<int>(a.joints.size()); ++j)
    if (a.judged[j]) order.push_back(j);
  std::sort(order.begin(), order.end(), [&](int x, int y) { return quat_angle(a.offset[x]) > quat_angle(a.offset[y]); });
  std::ostream& o = report_stream(out);
  long frames = 0;
  for (const CalibrationTake& t : a.takes) frames += t.frames;
  o << out << ": the actor's offsets on " << order.size() << " joints from " << a.takes.size() << " take"
    << (a.takes.size() == 1 ? "" : "s") << " (" << frames
    << " frames); the largest:\n| joint | offset (degrees) | spread (degrees) |\n|---|---|---|\n";
  for (std::size_t k = 0; k < order.size() && k < 8; ++k)
    o << "| " << a.joints[order[k]] << " | " << fixed_text(quat_angle(a.offset[order[k]]) * kDegreesPerRadian, 2) << " | "
      << fixed_text(a.spread_deg[order[k]], 2) << " |\n";
  if (!a.motion_features.empty()) {
    o << "Each frame will remove the takes' own offsets, weighted by how near its motion is to each take's "
         "(the hips' mean speed in actor heights a second:";
    for (const CalibrationTake& t : a.takes) o << " " << std::filesystem::path(t.path).filename().string() << " " << fixed_text(t.speed, 2);
    o << ")\n";
  } else if (a.takes.size() == 1 && a.takes.front().speed >= 0) {
    o << "The take moves at " << fixed_text(a.takes.front().speed, 2)
      << " actor heights a second (the hips' mean speed); a split of a clip more than " << fixed_text(kUnlikeSpeedRatio, 0)
      << " times as fast or as slow warns: calibrate on takes of each kind you will split\n";
  }
  for (const CalibrationTake& t : a.takes)
    for (const std::string& joint : t.left_out)
      std::cerr << "calibrate: warning: " << t.path << ": " << joint << " is more than " << fixed_text(kMaxPostureDeg, 0)
                << " degrees from the model's prediction throughout the take, which no neutral posture is (a flipped or "
                   "mislabelled segment, or a take that is not neutral); left out of "
                << joint << "'s offset\n";
  // A calibration that follows the motion compares takes about their own offsets (unlike_takes).
  const bool follows = !a.motion_features.empty();
  for (const NotNeutralTake& n : not_neutral_takes(a)) {
    const CalibrationTake& t = a.takes[n.take];
    std::string own;
    if (n.too_active || (follows && n.unlike_others))
      own = "; about its own offsets " + fixed_text(t.own_activity, 2) +
            (follows && n.unlike_others ? ", far above the other takes'" : "") +
            (n.too_active ? ", where neutral takes stay under " + fixed_text(kMaxNeutralActivity, 2) : "");
    std::cerr << "calibrate: warning: " << t.path << " does not look neutral (activity " << fixed_text(t.activity, 2)
              << " once the offsets are removed, residual " << fixed_text(t.residual_deg, 1) << " degrees"
              << (!follows && n.unlike_others ? ", far above the other takes'" : "") << own
              << "): calibrate on neutral takes only (walks, stands, turns)\n";
  }
  if (a.takes.size() == 1) std::cerr << "calibrate: note: one take; with two or more, a take unlike the others is named too\n";
}

Status run_calibrate(const CalibrateOptions& o) {
  Result<PersonTakes> p = read_person_takes(o);
  if (!p) return p.status();
  Result<ActorCalibration> a = calibrate_clips(p.value().model, p.value().clips, o.takes, p.value().request, o.filter());
  if (!a) return a.status();
  DECOUPLE_RETURN_IF_ERROR(write_file_atomically(o.out, actor_yaml(a.value())));
  report_calibration(a.value(), o.out);
  return Status::success();
}

struct AdaptOptions : CalibrateOptions {
  AdaptSettings settings;
};

Status run_adapt(const AdaptOptions& o) {
  Result<PersonTakes> p = read_person_takes(o);
  if (!p) return p.status();
  const Decoupler& model = p.value().model;
  AdaptReport report;
  Result<ModelData> adapted = adapt_clips(model, p.value().clips, o.takes, p.value().request, o.settings, o.filter(), o.out, &report);
  if (!adapted) return adapted.status();
  DECOUPLE_RETURN_IF_ERROR(write_file_atomically(o.out, encode_model(adapted.value(), model.model().storage)));
  report_stream(o.out) << o.out << ": the output layer refitted to " << report.frames << " frames of " << o.takes.size() << " take"
                       << (o.takes.size() == 1 ? "" : "s") << ": B from O " << fixed_text(report.before_deg, 2) << " -> "
                       << fixed_text(report.after_deg, 2) << " degrees on them, weights moved " << fixed_text(100 * report.weight_change, 1)
                       << " %\n";
  for (const std::string& line : adapt_warnings(report, o.takes)) std::cerr << "adapt: warning: " << line << "\n";
  return Status::success();
}

}  // namespace

void add_adapt_command(CLI::App& app, Reporter& reporter) {
  auto o = std::make_shared<AdaptOptions>();
  CLI::App* cmd = app.add_subcommand(
      "adapt", "Refit the model's output layer to one person's neutral takes (runtime/adapt.h): a model file of that person");
  add_model_options(cmd, *o);
  cmd->add_option("takes", o->takes, "Neutral takes of the person (BVH or AMC, one rig)")->required();
  cmd->add_option("-o,--output", o->out, "Model file to write")->required();
  cmd->add_option("--strength", o->settings.strength, "How strongly the weights are held to the model's (ridge weight per frame)")
      ->check(positive_number())
      ->capture_default_str();
  cmd->callback(reporter.callback([o] { return run_adapt(*o); }));
}

void add_calibrate_command(CLI::App& app, Reporter& reporter) {
  auto o = std::make_shared<CalibrateOptions>();
  CLI::App* cmd =
      app.add_subcommand("calibrate",
                         "Measure what is constant about one person against the model, from their neutral takes (walks, stands, "
                         "turns), for --actor");
  add_model_options(cmd, *o);
  cmd->add_option("takes", o->takes,
                  "Neutral takes of the person (BVH or AMC, one rig); of several kinds (a walk, a run), each frame of a split "
                  "removes the constants of the takes it moves like")
      ->required();
  cmd->add_option("-o,--output", o->out, "Calibration file to write (YAML)")->required();
  cmd->callback(reporter.callback([o] { return run_calibrate(*o); }));
}

}  // namespace decouple::cli
