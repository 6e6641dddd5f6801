#include "files/user_files.h"

#include "config/config_reader.h"
#include "core/file_io.h"
#include "core/text.h"

#include <cmath>
#include <cstdlib>

namespace decouple {

Result<std::vector<double>> numbers_at(ConfigMap& map, const std::string& key, std::size_t count) {
  const std::vector<std::string> items = map.text_list(key);
  std::vector<double> out;
  for (const std::string& item : items) {
    char* end = nullptr;
    const double v = std::strtod(item.c_str(), &end);
    if (end == item.c_str() || *end != '\0' || !std::isfinite(v)) return map.error_at(key, "expected a number, found '" + item + "'");
    out.push_back(v);
  }
  if (out.size() != count) return map.error_at(key, "expected " + std::to_string(count) + " numbers, found " + std::to_string(out.size()));
  return out;
}

namespace {

// Every bit of a double, for numbers read back (joint maps' saved mappings, calibrations).
std::string exact(double v) { return shortest_text(v); }

std::string exact_list(const std::vector<double>& values) {
  std::string out = "[";
  for (std::size_t i = 0; i < values.size(); ++i) out += (i ? ", " : "") + exact(values[i]);
  return out + "]";
}

std::string exact_quaternion(const Quat& q) { return exact_list({q.w(), q.x(), q.y(), q.z()}); }

// A unit quaternion (w, x, y, z) from the list at `key` of `map`; errors name the file and line.
Result<Quat> unit_quaternion_at(ConfigMap& map, const std::string& key) {
  Result<std::vector<double>> q = numbers_at(map, key, 4);
  if (!q) return q.status().error();
  const Quat c(q.value()[0], q.value()[1], q.value()[2], q.value()[3]);
  if (std::abs(c.norm() - 1.0) > 1e-6) return map.error_at(key, "is not a unit quaternion (norm " + number_text(c.norm()) + ")");
  return c.normalized();
}

// The `mapping:` section of a joint map (joint_map_yaml writes it). Per model joint in `align`
// and `offset` (and `end_site` where the joint ends a chain); restore() checks that they cover
// the model.
Result<FrozenMapping> read_frozen_mapping(ConfigMap& saved) {
  FrozenMapping f;
  Result<std::vector<double>> world = numbers_at(saved, "world", 4);
  if (!world) return world.status().error();
  f.world = Quat(world.value()[0], world.value()[1], world.value()[2], world.value()[3]);
  f.units = saved.number("units", 1.0, Range::closed(1e-9, 1e9), "model units per rig unit");
  f.from_motion = saved.boolean("from_motion", false);
  f.direct = saved.boolean("direct", false);
  ConfigMap align = saved.map("align"), offset = saved.map("offset"), end_site = saved.map("end_site");
  const std::vector<std::string> joints = align.keys();
  for (const std::string& name : joints) {
    Result<std::vector<double>> q = numbers_at(align, name, 4), o = numbers_at(offset, name, 3);
    if (!q) return q.status().error();
    if (!o) return o.status().error();
    f.joints.push_back(name);
    f.align.emplace_back(q.value()[0], q.value()[1], q.value()[2], q.value()[3]);
    f.offset.emplace_back(o.value()[0], o.value()[1], o.value()[2]);
    f.end_site.emplace_back();
    if (end_site.has(name)) {
      Result<std::vector<double>> e = numbers_at(end_site, name, 3);
      if (!e) return e.status().error();
      f.end_site.back() = Eigen::Vector3d(e.value()[0], e.value()[1], e.value()[2]);
    }
  }
  offset.keys();  // every key read above; extra ones are the model's to refuse (restore)
  end_site.keys();
  return f;
}

}  // namespace

Result<MapRequest> read_joint_map(const std::string& path) {
  if (path.empty()) return MapRequest{};
  Result<std::string> text = read_file(path);
  if (!text) return text.status().error();
  return parse_joint_map(text.value(), path);
}

Result<MapRequest> parse_joint_map(const std::string& text, const std::string& source) {
  MapRequest request;
  Result<ConfigMap> loaded = ConfigMap::parse(text, source);
  if (!loaded) return loaded.status().error();
  ConfigMap& config = loaded.value();
  ConfigMap joints = config.map("joints");
  for (const std::string& model_joint : joints.keys())
    request.joints.push_back({model_joint, joints.text(model_joint, ""), joints.location(model_joint)});
  request.rig.rest = static_cast<RigRest>(config.choice("rest", 0, enum_names<RigRest>()));
  request.rig.units = config.number("units", 0.0, Range::closed(0.0, 1e4), "model units per rig unit");
  static const std::vector<const char*> ups = {"auto", "x", "-x", "y", "-y", "z", "-z"};
  const int up = config.choice("up", 0, ups);
  if (up > 0) {
    Eigen::Vector3d v = Eigen::Vector3d::Zero();
    v[(up - 1) / 2] = up % 2 == 1 ? 1.0 : -1.0;
    request.rig.up = v;
  }
  if (config.has("floor")) request.floor = config.number("floor", 0.0, Range::closed(-1e9, 1e9), "model units");
  if (config.has("mapping")) {
    ConfigMap saved = config.map("mapping");
    Result<FrozenMapping> frozen = read_frozen_mapping(saved);
    DECOUPLE_RETURN_IF_ERROR(config.finish());  // a reader's own error names its key and line first
    if (!frozen) return frozen.status().error();
    request.frozen = std::move(frozen).value();
  }
  DECOUPLE_RETURN_IF_ERROR(config.finish());
  return request;
}

std::string joint_map_yaml(const Skeleton& model, const Skeleton& rig, const RigMapping& m, double floor, const std::string& clip) {
  const auto number = exact;
  const auto quat = exact_quaternion;
  auto vec = [](const Eigen::Vector3d& v) { return exact_list({v.x(), v.y(), v.z()}); };
  const FrozenMapping f = m.frozen();
  std::string y = "# The mapping of " + clip +
                  "'s rig onto the model, as `decouple map` made it from the whole clip.\n"
                  "# Give it to any command with --joint-map (stream reuses it instead of deciding from its first second).\n"
                  "joints:            # model joint: rig joint (\"\" stays at rest)\n";
  for (int j = 0; j < model.size(); ++j)
    y += "  " + model.joints[j].name + ": \"" + (m.rig_joint(j) >= 0 ? rig.joints[m.rig_joint(j)].name : std::string()) + "\"\n";
  y += std::string("rest: ") + (f.from_motion ? "from-motion" : "zero-pose") + "\nunits: " + number(f.units);
  y += "\nfloor: " + number(floor) + "   # the offline split's floor (model units, along its up axis); streams take it";
  y += "\nmapping:           # every decision, reused as it is\n  world: " + quat(f.world) +
       "   # the rig's world onto the model's (w x y z)\n";
  y += "  units: " + number(f.units);
  y += std::string("\n  from_motion: ") + (f.from_motion ? "true" : "false") + "\n  direct: " + (f.direct ? "true" : "false") +
       "\n  align:            # per model joint: A_j, its rig joint's frame onto its own (w x y z)\n";
  for (int j = 0; j < model.size(); ++j) y += "    " + model.joints[j].name + ": " + quat(f.align[j]) + "\n";
  y += "  offset:           # per model joint: its bone on the mapped skeleton (model units)\n";
  for (int j = 0; j < model.size(); ++j) y += "    " + model.joints[j].name + ": " + vec(f.offset[j]) + "\n";
  y += "  end_site:\n";
  for (int j = 0; j < model.size(); ++j)
    if (f.end_site[j]) y += "    " + model.joints[j].name + ": " + vec(*f.end_site[j]) + "\n";
  return y;
}

namespace {

// Format 2 adds the motion keys of a calibration on several takes; 1 (one constant per joint)
// is still written when there are none, so such files read in older versions too.
constexpr int kActorFormat = 2;

// The `takes:` section: one line per take, or a block with its motion and constants.
std::string actor_takes_yaml(const ActorCalibration& a) {
  std::string y;
  const bool keyed = !a.motion_features.empty();
  for (const CalibrationTake& t : a.takes) {
    y += "  " + yaml_quoted(t.path) + ": {frames: " + std::to_string(t.frames) + ", residual_deg: " + fixed_text(t.residual_deg, 3) +
         ", activity: " + fixed_text(t.activity, 4);
    if (t.speed >= 0) y += ", speed: " + fixed_text(t.speed, 4);
    if (!t.left_out.empty()) {
      y += ", left_out: [";
      for (std::size_t k = 0; k < t.left_out.size(); ++k) y += (k ? ", " : "") + yaml_quoted(t.left_out[k]);
      y += "]";
    }
    if (keyed) {
      y += ",\n    motion: " + exact_list(t.motion) + ",\n    offsets: {";
      bool first = true;
      for (std::size_t j = 0; j < a.joints.size(); ++j) {
        if (!a.judged[j]) continue;
        y += std::string(first ? "" : ",") + "\n      " + yaml_quoted(a.joints[j]) + ": " + exact_quaternion(t.offset[j]);
        first = false;
      }
      y += "}";
    }
    y += "}\n";
  }
  return y;
}

}  // namespace

std::string actor_yaml(const ActorCalibration& a) {
  std::string y =
      "# Decouple actor calibration (decouple calibrate): what is constant about one person against one\n"
      "# model, per model joint the mean residual E = O * B^-1 over the person's neutral takes. Every\n"
      "# command that decouples removes it before the activity filter: --actor THIS_FILE.\n"
      "format: " +
      std::to_string(a.motion_features.empty() ? 1 : kActorFormat) + "\nmodel: " + yaml_quoted(hex_text(a.model_checksum)) +
      "  # checksum of the model file\nrig: " + yaml_quoted(a.rig) + "\n";
  y += "# offset_deg: the angle of the offset C_j; quaternion: C_j (w, x, y, z), what is removed;\n"
       "# spread_deg: the mean angle of the residual about C_j over the takes' frames.\njoints:\n";
  for (std::size_t j = 0; j < a.joints.size(); ++j) {
    if (!a.judged[j]) continue;
    const Quat& q = a.offset[j];
    y += "  " + yaml_quoted(a.joints[j]) + ": {offset_deg: " + fixed_text(quat_angle(q) * kDegreesPerRadian, 3) +
         ", quaternion: " + exact_quaternion(q) + ", spread_deg: " + fixed_text(a.spread_deg[j], 3) + "}\n";
  }
  if (!a.motion_features.empty()) {
    std::string names;
    for (std::size_t k = 0; k < a.motion_features.size(); ++k) names += (k ? ", " : "") + yaml_quoted(a.motion_features[k]);
    y += "# Several takes: each frame removes the takes' own offsets (their `offsets` below), weighted by how\n"
         "# near the frame's motion features are to each take's mean (`motion`), in standard deviations of\n"
         "# them over the takes' frames (motion_scale): a Gaussian of width 1.\n"
         "motion_features: [" +
         names + "]\nmotion_scale: " + exact_list(a.motion_scale) + "\n";
  }
  y += "# per take: its frames, and its mean residual (degrees) and activity once the offsets are removed;\n"
       "# speed: how fast it moves (the hips, actor heights a second), so a split of a clip unlike every take warns;\n"
       "# left_out: joints whose frames of this take were not used (a mean residual past " +
       fixed_text(kMaxPostureDeg, 0) + " degrees: a flipped segment, not a posture)\ntakes:\n";
  return y + actor_takes_yaml(a);
}

namespace {

// One joint of the file's `joints:` into `a`.
Status read_actor_joint(ConfigMap& joints, const std::string& name, int j, ActorCalibration& a) {
  ConfigMap entry = joints.map(name);
  Result<Quat> q = unit_quaternion_at(entry, "quaternion");
  if (!q) return q.status();
  const Quat c = q.value();
  const double degrees = entry.number("offset_deg", 0.0, Range::closed(0.0, 180.0), "degrees");
  // The quaternion is what is removed; an angle edited by hand without it would be ignored.
  if (std::abs(degrees - quat_angle(c) * kDegreesPerRadian) > 0.01)
    return entry.error_at("offset_deg", fixed_text(degrees, 3) + " is not the quaternion's angle (" +
                                            fixed_text(quat_angle(c) * kDegreesPerRadian, 3) + "): edit both or neither");
  a.offset[j] = c;
  a.spread_deg[j] = entry.number("spread_deg", 0.0, Range::closed(0.0, 180.0), "degrees");
  a.judged[j] = 1;
  return Status::success();
}

// One take's motion keys (its `motion` and `offsets`, for every joint of `joints:`) into `take`.
Status read_take_motion(ConfigMap& t, const ActorCalibration& a, CalibrationTake& take) {
  Result<std::vector<double>> motion = numbers_at(t, "motion", a.motion_features.size());
  if (!motion) return motion.status();
  take.motion = motion.value();
  ConfigMap offsets = t.map("offsets");
  take.offset.assign(a.joints.size(), Quat::Identity());
  for (std::size_t j = 0; j < a.joints.size(); ++j) {
    if (!offsets.has(a.joints[j])) return t.error_at("offsets", "has no offset for joint " + quoted(a.joints[j]) + " of joints:");
    Result<Quat> q = unit_quaternion_at(offsets, a.joints[j]);
    if (!q) return q.status();
    take.offset[j] = q.value();
  }
  return Status::success();
}

}  // namespace

Result<ActorCalibration> read_actor(const std::string& path) {
  Result<std::string> text = read_file(path);
  if (!text) return text.status().error();
  return parse_actor(text.value(), path);
}

Result<ActorCalibration> parse_actor(const std::string& text, const std::string& source) {
  Result<ConfigMap> loaded = ConfigMap::parse(text, source);
  if (!loaded) return loaded.status().error();
  ConfigMap& config = loaded.value();
  const int format = static_cast<int>(config.whole("format", 0, Range::closed(1, 1e6)));
  if (config.has("format") && format > kActorFormat)
    return config.error_at(
        "format", "format " + std::to_string(format) + " is not one this decouple reads (1 to " + std::to_string(kActorFormat) + ")");
  if (!config.has("model") || !config.has("rig") || !config.has("joints"))
    return error_at(source, "not an actor calibration (it needs format, model, rig and joints: decouple calibrate writes them)");
  ActorCalibration a;
  const std::string checksum = config.text("model", "");
  char* end = nullptr;
  a.model_checksum = std::strtoull(checksum.c_str(), &end, 16);
  if (checksum.size() != 16 || *end != '\0')
    return config.error_at("model", "expected the model's 16-digit checksum, found " + quoted(checksum));
  a.rig = config.text("rig", "");
  ConfigMap joints = config.map("joints");
  const std::vector<std::string> names = joints.keys();
  a.joints = names;  // the model's order is restored by load_actor
  a.offset.assign(names.size(), Quat::Identity());
  a.spread_deg.assign(names.size(), 0.0);
  a.judged.assign(names.size(), 0);
  for (std::size_t j = 0; j < names.size(); ++j) DECOUPLE_RETURN_IF_ERROR(read_actor_joint(joints, names[j], static_cast<int>(j), a));
  if (config.has("motion_features")) {
    a.motion_features = config.text_list("motion_features");
    if (a.motion_features != actor_motion_features())
      return config.error_at("motion_features", "expected the hips' velocity features decouple calibrate writes");
    Result<std::vector<double>> scale = numbers_at(config, "motion_scale", a.motion_features.size());
    if (!scale) return scale.status().error();
    for (const double v : scale.value())
      if (!(v > 0.0)) return config.error_at("motion_scale", "every standard deviation must be above 0, found " + number_text(v));
    a.motion_scale = scale.value();
  }
  ConfigMap takes = config.map("takes");
  for (const std::string& take : takes.keys()) {
    ConfigMap t = takes.map(take);
    a.takes.push_back({take, static_cast<int>(t.whole("frames", 0, Range::closed(0, 1e12))),
                       t.number("residual_deg", 0.0, Range::closed(0, 180)), t.number("activity", 0.0, Range::closed(0, 1)),
                       t.has("left_out") ? t.text_list("left_out") : std::vector<std::string>{}});
    if (!a.motion_features.empty()) DECOUPLE_RETURN_IF_ERROR(read_take_motion(t, a, a.takes.back()));
    CalibrationTake& read = a.takes.back();
    if (t.has("speed"))
      read.speed = t.number("speed", 0.0, Range::closed(0, 100), "actor heights a second");
    else if (!read.motion.empty())
      read.speed = motion_speed(read.motion);  // a file from before speeds were kept
  }
  if (!a.motion_features.empty() && a.takes.size() < 2)
    return config.error_at("motion_features", "a calibration that follows the motion needs two or more takes");
  DECOUPLE_RETURN_IF_ERROR(config.finish());
  return a;
}

Result<ActorConstants> load_actor(const std::string& path, const Decoupler& model, const Skeleton& rig, const std::string& clip) {
  if (path.empty()) return ActorConstants{};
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
  for (CalibrationTake& t : a.takes)
    if (!t.offset.empty()) t.offset.assign(skeleton.size(), Quat::Identity());
  for (std::size_t k = 0; k < read.value().joints.size(); ++k) {
    const int j = skeleton.find(read.value().joints[k]);
    if (j < 0) return error_at(path, "joint " + quoted(read.value().joints[k]) + " is not the model's: the file is for another model");
    a.offset[j] = read.value().offset[k];
    a.judged[j] = 1;
    for (std::size_t t = 0; t < a.takes.size(); ++t)
      if (!a.takes[t].offset.empty()) a.takes[t].offset[j] = read.value().takes[t].offset[k];
  }
  DECOUPLE_RETURN_IF_ERROR(check_actor(a, model, rig, path, clip));
  return actor_constants(a, model);
}

Result<ClipSplit> split_with_actor(const Decoupler& model, Clip input, const MapRequest& request, const std::string& actor,
                                   SplitSettings settings, const std::string& source, const std::function<void(const std::string&)>& warn) {
  Result<ActorConstants> constants = load_actor(actor, model, input.skeleton, source);
  if (!constants) return constants.status().error();
  settings.actor = std::move(constants).value();
  Result<ClipSplit> split = split_whole_clip(model, std::move(input), request, settings, source);
  if (split && warn)
    for (const std::string& line :
         motion_warnings(settings.actor, model.adaptation_speeds(), motion_speed(take_motion(split.value(), model)), source))
      warn(line);
  return split;
}

}  // namespace decouple
