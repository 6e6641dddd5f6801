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

void add_clip_read_options(CLI::App* cmd, ClipReadOptions& options) {
  CLI::Option* asf = cmd->add_option("--asf", options.asf, "Skeleton of .amc clips (default: SS.asf beside SS_TT.amc)");
  cmd->add_option("--amc-fps", options.amc_frame_rate, "Frame rate of .amc clips, which carry none")
      ->capture_default_str()
      ->check(frame_rate());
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
  MapRequest request;
  if (path.empty()) return request;
  Result<ConfigMap> loaded = ConfigMap::load_file(path);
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
  auto number = [](double v) {  // every bit of a double
    char cell[32];
    std::snprintf(cell, sizeof cell, "%.17g", v);
    return std::string(cell);
  };
  auto numbers = [&](std::initializer_list<double> values) {
    std::string out;
    for (const double v : values) out += (out.empty() ? "[" : ", ") + number(v);
    return out + "]";
  };
  auto quat = [&](const Quat& q) { return numbers({q.w(), q.x(), q.y(), q.z()}); };
  auto vec = [&](const Eigen::Vector3d& v) { return numbers({v.x(), v.y(), v.z()}); };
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
