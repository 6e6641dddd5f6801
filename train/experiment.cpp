#include "experiment.h"

#include "data/config_readers.h"

#include <cstdio>
#include <filesystem>
#include <sstream>
#include <thread>

namespace decouple::train {
namespace {

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
// A YAML double-quoted scalar: backslash, quote and control characters escaped, so any path or name
// reads back as it was.
std::string yaml_quoted(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned char>(c));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

StageSettings read_stage(ConfigMap stages, const std::string& name, const StageSettings& defaults) {
  ConfigMap m = stages.map(name);
  StageSettings s = defaults;
  s.optimizer = m.text("optimizer", s.optimizer, {"adam", "sgd", "lbfgs", "scg"});
  s.learning_rate = m.number("learning_rate", s.learning_rate, 1e-8, 10.0);
  s.momentum = m.number("momentum", s.momentum, 0.0, 0.999);
  s.weight_decay = m.number("weight_decay", s.weight_decay, 0.0, 1.0);
  s.epochs = m.integer("epochs", s.epochs, 0, 1000000);
  s.batch_size = m.integer("batch_size", s.batch_size, 1, 1 << 20);
  s.patience = m.integer("patience", s.patience, 1, 1000000);
  s.validation_fraction = m.number("validation_fraction", s.validation_fraction, 0.0, 0.5);
  s.chunk = m.integer("chunk", s.chunk, 1, 1 << 24);
  s.scg_sigma = m.number("scg_sigma", s.scg_sigma, 1e-12, 1.0);
  s.scg_lambda = m.number("scg_lambda", s.scg_lambda, 1e-15, 1.0);
  s.min_gradient = m.number("min_gradient", s.min_gradient, 0.0, 1.0);
  return s;
}

void set_yaml(std::ostringstream& y, const char* indent, const char* key, const std::string& value) {
  y << indent << key << ": " << value << "\n";
}

}  // namespace

const std::vector<std::string>& stage_names() {
  static const std::vector<std::string> names = {"autoencoder", "correlation", "finetune"};
  return names;
}

Result<ExperimentConfig> load_experiment(const std::string& path, const std::vector<std::string>& overrides) {
  Result<ConfigMap> loaded = ConfigMap::load_file(path, overrides);
  if (!loaded) return Error{loaded.message()};
  ConfigMap& root = loaded.value();
  ExperimentConfig c;
  c.source = path;
  c.features = read_feature_settings(root.map("features"));
  Result<DataConfig> data = read_data_config(root.map("data"));
  if (!data) return Error{data.message()};
  c.data = data.value();
  ConfigMap network = root.map("network");
  c.hidden = network.integer("hidden", c.hidden, 1, 100000);
  c.correlation_hidden = network.integer("correlation_hidden", c.correlation_hidden, 1, 100000);
  ConfigMap corruption = network.map("corruption");
  c.corruption.kind = corruption.text("kind", c.corruption.kind, {"mask", "gaussian", "none"});
  c.corruption.level = corruption.number("level", c.corruption.level, 0.0, 1.0);
  ConfigMap stages = root.map("stages");
  for (const std::string& name : stage_names()) c.stages[name] = read_stage(stages, name, StageSettings{});
  ConfigMap run = root.map("run");
  c.seed = static_cast<std::uint64_t>(run.integer("seed", 1, 0, 2147483647));
  c.threads = run.integer("threads", 0, 0, 1024);
  c.output = expand_variables(run.text("output", c.output));
  c.name = run.text("name", std::filesystem::path(path).stem().string());
  accept_experiment_sections(root);  // export: has no keys yet
  DECOUPLE_RETURN_IF_ERROR(root.finish());
  DECOUPLE_RETURN_IF_ERROR(c.features.validate());
  // One plain path component: "..", "." or a slash would put the run beside or above run.output.
  if (c.name.empty() || c.name == "." || c.name == ".." || c.name.find_first_of("/\\") != std::string::npos ||
      c.name.find('\0') != std::string::npos)
    return Error{path + ": error: run.name: must be a plain folder name (no '/', not '.' or '..'), found " + decouple::quoted(c.name)};
  return c;
}

std::string ExperimentConfig::to_yaml() const {
  std::ostringstream y;
  y << "# Fully resolved experiment config (every default filled in).\n";
  y << "features:\n";
  const FeatureSettings& f = features;
  const char* in = "  ";
  set_yaml(y, in, "hips_velocity", f.hips_velocity ? "true" : "false");
  set_yaml(y, in, "hips_velocity_average", f.hips_velocity_average ? "true" : "false");
  set_yaml(y, in, "footsteps", f.footsteps ? "true" : "false");
  set_yaml(y, in, "air_time", f.air_time ? "true" : "false");
  set_yaml(y, in, "hips_height", f.hips_height ? "true" : "false");
  set_yaml(y, in, "thigh_orientation", f.thigh_orientation ? "true" : "false");
  set_yaml(y, in, "heading_frame", f.heading_frame ? "true" : "false");
  set_yaml(y, in, "velocity_window_s", num(f.velocity_window_s));
  set_yaml(y, in, "toe_height", num(f.toe_height));
  set_yaml(y, in, "ankle_height", num(f.ankle_height));
  set_yaml(y, in, "contact_speed", num(f.contact_speed));
  set_yaml(y, in, "contact_hysteresis", num(f.contact_hysteresis));
  set_yaml(y, in, "contact_min_duration_s", num(f.contact_min_duration_s));
  set_yaml(y, in, "air_time_cap_s", num(f.air_time_cap_s));
  set_yaml(y, in, "up_axis", std::string(1, static_cast<char>('x' + static_cast<int>(f.up))));
  set_yaml(y, in, "forward_axis", std::string(1, static_cast<char>('x' + static_cast<int>(f.forward))));
  y << "  joints: {hips: " << yaml_quoted(f.joints.hips) << ", head: " << yaml_quoted(f.joints.head)
    << ", left_thigh: " << yaml_quoted(f.joints.left_thigh) << ", right_thigh: " << yaml_quoted(f.joints.right_thigh)
    << ", left_ankle: " << yaml_quoted(f.joints.left_ankle) << ", right_ankle: " << yaml_quoted(f.joints.right_ankle)
    << ", left_toe: " << yaml_quoted(f.joints.left_toe) << ", right_toe: " << yaml_quoted(f.joints.right_toe) << "}\n";
  y << "data:\n  cache_dir: " << yaml_quoted(data.cache_dir) << "\n  split: {test_fraction: " << num(data.split.test_fraction)
    << ", by: " << data.split.by << ", seed: " << data.split.seed << "}\n";
  for (const SetSpec* s : {&data.neutral, &data.unlabeled}) {
    y << "  " << s->name << ":\n    frame_rate: " << num(s->frame_rate) << "\n    trim_tpose: " << yaml_quoted(s->trim_tpose) << "\n";
    if (!s->files.empty()) {
      y << "    clips:\n";
      for (const std::string& file : s->files) y << "      - " << yaml_quoted(std::filesystem::absolute(file).lexically_normal().string()) << "\n";
    }
    if (s->synthetic) {
      const auto& o = s->synthetic->options;
      y << "    synthetic: {seed: " << o.seed << ", neutral: " << o.neutral << ", expressive: " << o.expressive
        << ", seconds: " << num(o.seconds) << ", fps: " << num(o.fps) << ", actors: " << o.actors << ", take: "
        << s->synthetic->take << "}\n";
    }
  }
  y << "network:\n  hidden: " << hidden << "\n  correlation_hidden: " << correlation_hidden
    << "\n  corruption: {kind: " << corruption.kind << ", level: " << num(corruption.level) << "}\n";
  y << "stages:\n";
  for (const auto& [stage, s] : stages) {
    y << "  " << stage << ": {optimizer: " << s.optimizer << ", learning_rate: " << num(s.learning_rate)
      << ", momentum: " << num(s.momentum) << ", weight_decay: " << num(s.weight_decay) << ", epochs: " << s.epochs
      << ", batch_size: " << s.batch_size << ", patience: " << s.patience << ", validation_fraction: "
      << num(s.validation_fraction) << ", chunk: " << s.chunk << ", scg_sigma: " << num(s.scg_sigma)
      << ", scg_lambda: " << num(s.scg_lambda) << ", min_gradient: " << num(s.min_gradient) << "}\n";
  }
  y << "run:\n  seed: " << seed << "\n  threads: " << threads << "\n  output: " << yaml_quoted(output) << "\n  name: " << yaml_quoted(name)
    << "\n";
  return y.str();
}

}  // namespace decouple::train
