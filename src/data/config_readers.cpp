#include "data/config_readers.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <glob.h>

namespace decouple {
namespace {

Axis read_axis(ConfigMap& m, const std::string& key, Axis fallback) {
  const std::string fallback_name(1, static_cast<char>('x' + static_cast<int>(fallback)));
  const std::string v = m.text(key, fallback_name, {"x", "y", "z"});
  return static_cast<Axis>(v[0] - 'x');
}

// Files matching `pattern` (absolute, or relative to `root`), sorted. A match that is not a
// readable file (a folder, a dangling symbolic link) is returned in `bad`: skipping it silently
// would train on fewer clips than the user listed.
std::vector<std::string> glob_files(const std::string& pattern, const std::string& root, std::string& bad, std::string& why) {
  const std::filesystem::path p(pattern);
  const std::string full = p.is_absolute() || root.empty() ? pattern : (std::filesystem::path(root) / p).string();
  glob_t g{};
  std::vector<std::string> out;
  if (glob(full.c_str(), 0, nullptr, &g) == 0)
    for (std::size_t i = 0; i < g.gl_pathc && bad.empty(); ++i) {
      std::error_code ec;
      const std::filesystem::file_status st = std::filesystem::status(g.gl_pathv[i], ec);
      if (std::filesystem::is_regular_file(st)) {
        out.push_back(std::filesystem::path(g.gl_pathv[i]).lexically_normal().string());
      } else {
        bad = g.gl_pathv[i];
        why = std::filesystem::is_directory(st) ? "a folder, not a clip"
              : !std::filesystem::exists(st)    ? "a symbolic link to nothing"
                                                : "not a regular file";
      }
    }
  globfree(&g);
  std::sort(out.begin(), out.end());
  return out;
}

Result<SetSpec> read_set(ConfigMap& data, const std::string& name, double default_rate, const std::string& root) {
  ConfigMap m = data.map(name);
  SetSpec spec;
  spec.name = name;
  spec.frame_rate = m.number("frame_rate", default_rate, 1.0, 1000.0);
  spec.trim_tpose = m.text("trim_tpose", "auto", {"auto", "true", "false"});
  const std::vector<std::string> patterns = m.text_list("clips");
  for (const std::string& pattern : patterns) {
    std::string bad, why;
    const std::vector<std::string> found = glob_files(expand_variables(pattern), root, bad, why);
    if (!bad.empty()) return m.error_at("clips", "'" + pattern + "' matches '" + bad + "', which is " + why);
    if (found.empty())
      return m.error_at("clips", "'" + pattern + "' matches no file" + (root.empty() ? "" : " (relative to " + root + ")"));
    spec.files.insert(spec.files.end(), found.begin(), found.end());
  }
  std::sort(spec.files.begin(), spec.files.end());
  spec.files.erase(std::unique(spec.files.begin(), spec.files.end()), spec.files.end());
  if (m.has("synthetic")) {
    ConfigMap s = m.map("synthetic");
    SyntheticSource src;
    src.options.seed = static_cast<std::uint64_t>(s.integer("seed", 1, 0, 2147483647));
    src.options.neutral = s.integer("neutral", 40, 0, 100000);
    src.options.expressive = s.integer("expressive", 20, 0, 100000);
    src.options.seconds = s.number("seconds", 10.0, 1.0, 3600.0);
    src.options.fps = s.number("fps", 60.0, 10.0, 480.0);
    src.options.actors = s.integer("actors", 8, 1, 1000);
    src.take = s.text("take", name == "neutral" ? "neutral" : "all", {"neutral", "expressive", "all"});
    spec.synthetic = src;
  }
  if (spec.files.empty() && !spec.synthetic)
    return m.error_at("clips", "the set has no clips: give clips (globs) or synthetic");
  return spec;
}

}  // namespace

std::string expand_variables(const std::string& text) {
  std::string out;
  for (std::size_t i = 0; i < text.size();) {
    if (text.compare(i, 2, "${") == 0) {
      const auto end = text.find('}', i);
      if (end != std::string::npos) {
        std::string body = text.substr(i + 2, end - i - 2), fallback;
        const auto dash = body.find(":-");
        if (dash != std::string::npos) {
          fallback = body.substr(dash + 2);
          body = body.substr(0, dash);
        }
        const char* value = std::getenv(body.c_str());
        out += value && *value ? value : fallback;
        i = end + 1;
        continue;
      }
    }
    out += text[i++];
  }
  return out;
}

void accept_experiment_sections(ConfigMap& root) {
  for (const char* section : {"data", "features", "network", "stages", "run", "export"}) (void)root.has(section);
}

FeatureSettings read_feature_settings(ConfigMap m) {
  FeatureSettings s;
  s.hips_velocity = m.boolean("hips_velocity", s.hips_velocity);
  s.hips_velocity_average = m.boolean("hips_velocity_average", s.hips_velocity_average);
  s.footsteps = m.boolean("footsteps", s.footsteps);
  s.air_time = m.boolean("air_time", s.air_time);
  s.hips_height = m.boolean("hips_height", s.hips_height);
  s.thigh_orientation = m.boolean("thigh_orientation", s.thigh_orientation);
  s.heading_frame = m.boolean("heading_frame", s.heading_frame);
  s.velocity_window_s = m.number("velocity_window_s", s.velocity_window_s, 1e-3, 10.0);
  s.toe_height = m.number("toe_height", s.toe_height, 1e-4, 0.5);
  s.ankle_height = m.number("ankle_height", s.ankle_height, 1e-4, 0.5);
  s.contact_speed = m.number("contact_speed", s.contact_speed, 1e-4, 10.0);
  s.contact_hysteresis = m.number("contact_hysteresis", s.contact_hysteresis, 1.0, 10.0);
  s.contact_min_duration_s = m.number("contact_min_duration_s", s.contact_min_duration_s, 0.0, 1.0);
  s.air_time_cap_s = m.number("air_time_cap_s", s.air_time_cap_s, 1e-3, 60.0);
  s.up = read_axis(m, "up_axis", s.up);
  s.forward = read_axis(m, "forward_axis", s.forward);
  ConfigMap j = m.map("joints");
  FeatureJoints& n = s.joints;
  n.hips = j.text("hips", n.hips);
  n.head = j.text("head", n.head);
  n.left_thigh = j.text("left_thigh", n.left_thigh);
  n.right_thigh = j.text("right_thigh", n.right_thigh);
  n.left_ankle = j.text("left_ankle", n.left_ankle);
  n.right_ankle = j.text("right_ankle", n.right_ankle);
  n.left_toe = j.text("left_toe", n.left_toe);
  n.right_toe = j.text("right_toe", n.right_toe);
  return s;
}

Result<DataConfig> read_data_config(ConfigMap data) {
  DataConfig c;
  std::string root = std::filesystem::path(data.source()).parent_path().string();
  if (data.has("root")) root = expand_variables(data.text("root", root));
  if (!root.empty() && std::filesystem::path(root).is_relative() && data.has("root")) {
    // A relative root is relative to the config file's folder, not to where the command runs.
    root = (std::filesystem::path(data.source()).parent_path() / root).string();
  }
  root = std::filesystem::path(root).lexically_normal().string();
  c.cache_dir = expand_variables(data.text("cache_dir", c.cache_dir));
  ConfigMap split = data.map("split");
  c.split.test_fraction = split.number("test_fraction", 0.3, 0.0, 0.9);
  c.split.by = split.text("by", "clip", {"clip", "frame"});
  c.split.seed = static_cast<std::uint64_t>(split.integer("seed", 1, 0, 2147483647));
  Result<SetSpec> neutral = read_set(data, "neutral", 60.0, root);
  if (!neutral) return Error{neutral.message()};
  Result<SetSpec> unlabeled = read_set(data, "unlabeled", 30.0, root);
  if (!unlabeled) return Error{unlabeled.message()};
  c.neutral = neutral.value();
  c.unlabeled = unlabeled.value();
  return c;
}

}  // namespace decouple
