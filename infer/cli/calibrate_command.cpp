// `decouple calibrate MODEL TAKE... -o actor.yaml`: what is constant about one person against the
// model (runtime/actor.h), measured on their neutral takes, in a YAML file that every command
// that decouples takes as `--actor`.

#include "cli/commands.h"

#include "config/config_reader.h"
#include "core/file_io.h"
#include "core/text.h"
#include "runtime/actor.h"
#include "runtime/clip_split.h"

#include <algorithm>
#include <cmath>
#include <iostream>
#include <memory>

namespace decouple::cli {

namespace {

constexpr int kActorFormat = 1;

// Every bit of a double, for numbers read back.
std::string exact(double v) { return shortest_text(v); }

std::string actor_yaml(const ActorCalibration& a) {
  std::string y =
      "# Decouple actor calibration (decouple calibrate): what is constant about one person against one\n"
      "# model, per model joint the mean residual E = O * B^-1 over the person's neutral takes. Every\n"
      "# command that decouples removes it before the activity filter: --actor THIS_FILE.\n"
      "format: " +
      std::to_string(kActorFormat) + "\nmodel: " + yaml_quoted(hex_text(a.model_checksum)) +
      "  # checksum of the model file\nrig: " + yaml_quoted(a.rig) + "\n";
  y += "# offset_deg: the angle of the offset C_j; quaternion: C_j (w, x, y, z), what is removed;\n"
       "# spread_deg: the mean angle of the residual about C_j over the takes' frames.\njoints:\n";
  for (std::size_t j = 0; j < a.joints.size(); ++j) {
    if (!a.judged[j]) continue;
    const Quat& q = a.offset[j];
    y += "  " + yaml_quoted(a.joints[j]) + ": {offset_deg: " + fixed_text(quat_angle(q) * kDegreesPerRadian, 3) + ", quaternion: [" +
         exact(q.w()) + ", " + exact(q.x()) + ", " + exact(q.y()) + ", " + exact(q.z()) +
         "], spread_deg: " + fixed_text(a.spread_deg[j], 3) + "}\n";
  }
  y += "# per take: its frames, and its mean residual (degrees) and activity once the offsets are removed\ntakes:\n";
  for (const CalibrationTake& t : a.takes)
    y += "  " + yaml_quoted(t.path) + ": {frames: " + std::to_string(t.frames) + ", residual_deg: " + fixed_text(t.residual_deg, 3) +
         ", activity: " + fixed_text(t.activity, 4) + "}\n";
  return y;
}

struct CalibrateOptions : ModelOptions {
  std::vector<std::string> takes;
  std::string out;
};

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
  for (const int t : unlike_takes(a))
    std::cerr << "calibrate: warning: " << a.takes[t].path << " does not look neutral (residual " << fixed_text(a.takes[t].residual_deg, 1)
              << " degrees, activity " << fixed_text(a.takes[t].activity, 2)
              << ", far above the other takes'): calibrate on neutral takes only (walks, stands, turns)\n";
  if (a.takes.size() == 1) std::cerr << "calibrate: note: one take; with two or more, takes that do not look neutral are named\n";
}

Status run_calibrate(const CalibrateOptions& o) {
  Result<Decoupler> d = load_decoupler(o.model, o.precision);
  if (!d) return d.status();
  Result<MapRequest> request = read_joint_map(o.joint_map);
  if (!request) return request.status();
  std::vector<ClipSplit> splits;
  for (const std::string& path : o.takes) {
    Result<Clip> clip = read_clip(path, o.read);
    if (!clip) return clip.status();
    // The raw residual needs B alone: no foot fix, no actor.
    Result<ClipSplit> s = split_whole_clip(d.value(), std::move(clip).value(), request.value(), SplitSettings{o.filter(), false, {}}, path);
    if (!s) return s.status();
    splits.push_back(std::move(s).value());
  }
  Result<ActorCalibration> a = calibrate_actor(d.value(), splits, o.takes, o.filter());
  if (!a) return a.status();
  DECOUPLE_RETURN_IF_ERROR(write_file_atomically(o.out, actor_yaml(a.value())));
  report_calibration(a.value(), o.out);
  return Status::success();
}

// One joint of the file's `joints:` into `a`.
Status read_actor_joint(ConfigMap& joints, const std::string& name, int j, ActorCalibration& a) {
  ConfigMap entry = joints.map(name);
  Result<std::vector<double>> q = numbers_at(entry, "quaternion", 4);
  if (!q) return q.status();
  const Quat c(q.value()[0], q.value()[1], q.value()[2], q.value()[3]);
  if (std::abs(c.norm() - 1.0) > 1e-6) return entry.error_at("quaternion", "is not a unit quaternion (norm " + number_text(c.norm()) + ")");
  const double degrees = entry.number("offset_deg", 0.0, Range::closed(0.0, 180.0), "degrees");
  // The quaternion is what is removed; an angle edited by hand without it would be ignored.
  if (std::abs(degrees - quat_angle(c) * kDegreesPerRadian) > 0.01)
    return entry.error_at("offset_deg", fixed_text(degrees, 3) + " is not the quaternion's angle (" +
                                            fixed_text(quat_angle(c) * kDegreesPerRadian, 3) + "): edit both or neither");
  a.offset[j] = c.normalized();
  a.spread_deg[j] = entry.number("spread_deg", 0.0, Range::closed(0.0, 180.0), "degrees");
  a.judged[j] = 1;
  return Status::success();
}

}  // namespace

Result<ActorCalibration> read_actor(const std::string& path) {
  Result<ConfigMap> loaded = ConfigMap::load_file(path);
  if (!loaded) return loaded.status().error();
  ConfigMap& config = loaded.value();
  const int format = static_cast<int>(config.whole("format", 0, Range::closed(1, 1e6)));
  if (config.has("format") && format != kActorFormat)
    return config.error_at("format",
                           "format " + std::to_string(format) + " is not one this decouple reads (" + std::to_string(kActorFormat) + ")");
  if (!config.has("model") || !config.has("rig") || !config.has("joints"))
    return error_at(path, "not an actor calibration (it needs format, model, rig and joints: decouple calibrate writes them)");
  ActorCalibration a;
  const std::string checksum = config.text("model", "");
  char* end = nullptr;
  a.model_checksum = std::strtoull(checksum.c_str(), &end, 16);
  if (checksum.size() != 16 || *end != '\0')
    return config.error_at("model", "expected the model's 16-digit checksum, found " + quoted(checksum));
  a.rig = config.text("rig", "");
  ConfigMap joints = config.map("joints");
  const std::vector<std::string> names = joints.keys();
  a.joints = names;  // the model's order is restored by actor_offsets
  a.offset.assign(names.size(), Quat::Identity());
  a.spread_deg.assign(names.size(), 0.0);
  a.judged.assign(names.size(), 0);
  for (std::size_t j = 0; j < names.size(); ++j) DECOUPLE_RETURN_IF_ERROR(read_actor_joint(joints, names[j], static_cast<int>(j), a));
  ConfigMap takes = config.map("takes");
  for (const std::string& take : takes.keys()) {
    ConfigMap t = takes.map(take);
    a.takes.push_back({take, static_cast<int>(t.whole("frames", 0, Range::closed(0, 1e12))),
                       t.number("residual_deg", 0.0, Range::closed(0, 180)), t.number("activity", 0.0, Range::closed(0, 1))});
  }
  DECOUPLE_RETURN_IF_ERROR(config.finish());
  return a;
}

Result<std::vector<Quat>> actor_offsets(const std::string& path, const Decoupler& model, const Skeleton& rig, const std::string& clip) {
  if (path.empty()) return std::vector<Quat>{};
  Result<ActorCalibration> read = read_actor(path);
  if (!read) return read.status().error();
  // Into the model's joint order; a joint the model lacks is a file for another model.
  const Skeleton& skeleton = model.model().skeleton;
  ActorCalibration a = read.value();
  a.joints.clear();
  a.offset.assign(skeleton.size(), Quat::Identity());
  a.spread_deg.assign(skeleton.size(), 0.0);
  a.judged.assign(skeleton.size(), 0);
  for (const Joint& j : skeleton.joints) a.joints.push_back(j.name);
  for (std::size_t k = 0; k < read.value().joints.size(); ++k) {
    const int j = skeleton.find(read.value().joints[k]);
    if (j < 0) return error_at(path, "joint " + quoted(read.value().joints[k]) + " is not the model's: the file is for another model");
    a.offset[j] = read.value().offset[k];
    a.judged[j] = 1;
  }
  DECOUPLE_RETURN_IF_ERROR(check_actor(a, model, rig, path, clip));
  return a.offset;
}

void add_actor_option(CLI::App* cmd, std::string& path, const std::string& name, const std::string& what) {
  cmd->add_option(name, path,
                  "Actor calibration of " + what + " (decouple calibrate): their constant posture is removed before the activity filter");
}

void add_calibrate_command(CLI::App& app, Reporter& reporter) {
  auto o = std::make_shared<CalibrateOptions>();
  CLI::App* cmd =
      app.add_subcommand("calibrate",
                         "Measure what is constant about one person against the model, from their neutral takes (walks, stands, "
                         "turns), for --actor");
  add_model_options(cmd, *o);
  cmd->add_option("takes", o->takes, "Neutral takes of the person (BVH or AMC, one rig)")->required();
  cmd->add_option("-o,--output", o->out, "Calibration file to write (YAML)")->required();
  cmd->callback(reporter.callback([o] { return run_calibrate(*o); }));
}

}  // namespace decouple::cli
