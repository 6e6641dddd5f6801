#include "cli/commands.h"

#include "core/file_io.h"
#include "data/config_readers.h"
#include "motion/bvh.h"
#include "motion/resample.h"
#include "motion/rest_pose.h"
#include "synth/corpus.h"

#include <sys/resource.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>

namespace decouple::cli {
namespace {

// Channels of a joint as "Zrotation Yrotation Xrotation".
std::string channel_list(const Joint& joint) {
  std::string s;
  for (Channel c : joint.channels) {
    if (!s.empty()) s += ' ';
    s += channel_name(c);
  }
  return s.empty() ? "(none)" : s;
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}


// The most common channel layout among non-root joints, to summarise 30 identical lines as one.
std::string typical_channels(const Skeleton& s) {
  std::string best;
  int best_count = 0;
  for (int j = 1; j < s.size(); ++j) {
    const std::string c = channel_list(s.joints[j]);
    int count = 0;
    for (int k = 1; k < s.size(); ++k) count += channel_list(s.joints[k]) == c ? 1 : 0;
    if (count > best_count) {
      best = c;
      best_count = count;
    }
  }
  return best_count == 0 ? "" : best + " (" + std::to_string(best_count) + " of " + std::to_string(s.size() - 1) + ")";
}

void print_info(const std::string& path, const Clip& clip, bool joints, bool json) {
  const Skeleton& s = clip.skeleton;
  const RestPoseFacts rest = rest_pose_facts(s);
  if (json) {
    std::cout << "{\n  \"file\": " << json_string(path) << ",\n  \"joints\": " << s.size()
              << ",\n  \"end_sites\": " << s.end_site_count() << ",\n  \"channels_per_frame\": " << s.channel_count()
              << ",\n  \"frames\": " << clip.num_frames << ",\n  \"frame_time_s\": " << clip.frame_time
              << ",\n  \"frame_rate_hz\": " << clip.frame_rate() << ",\n  \"duration_s\": " << clip.duration()
              << ",\n  \"rest_pose_upright\": " << (rest.upright ? "true" : "false")
              << ",\n  \"actor_height\": " << rest.height << ",\n  \"hips_joint\": " << json_string(s.joints[rest.hips_joint].name)
              << ",\n  \"hips_height\": " << rest.hips_height << ",\n  \"joint_list\": [";
    for (int j = 0; j < s.size(); ++j) {
      const Joint& joint = s.joints[j];
      std::cout << (j ? ",\n" : "\n") << "    {\"name\": " << json_string(joint.name) << ", \"parent\": "
                << (joint.parent < 0 ? std::string("null") : json_string(s.joints[joint.parent].name))
                << ", \"channels\": " << json_string(channel_list(joint)) << "}";
    }
    std::cout << "\n  ]\n}\n";
    return;
  }
  std::cout << "file          " << path << '\n'
            << "joints        " << s.size() << " (root '" << s.joints[0].name << "', " << s.end_site_count()
            << " end sites)\n"
            << "channels      " << s.channel_count() << " per frame; root: " << channel_list(s.joints[0]) << '\n';
  if (s.size() > 1) std::cout << "              others: " << typical_channels(s) << '\n';
  std::cout << "frames        " << clip.num_frames << '\n'
            << "frame rate    " << fixed(clip.frame_rate(), 3) << " Hz (frame time " << clip.frame_time << " s)\n"
            << "duration      " << fixed(clip.duration(), 3) << " s\n";
  if (rest.upright) {
    std::cout << "actor height  " << fixed(rest.height, 1) << " (file units, rest pose, Y up)\n"
              << "hips height   " << fixed(rest.hips_height, 1) << " ('" << s.joints[rest.hips_joint].name
              << "' above the lowest rest-pose point)\n";
  } else {
    std::cout << "actor height  unknown: the rest pose (all rotations zero) is not standing upright\n";
  }
  if (joints) {
    std::cout << "hierarchy\n";
    std::vector<int> depth(s.size(), 0);
    for (int j = 0; j < s.size(); ++j) {
      const Joint& joint = s.joints[j];
      if (joint.parent >= 0) depth[j] = depth[joint.parent] + 1;
      std::cout << "  " << std::string(2 * depth[j], ' ') << joint.name << "  [" << channel_list(joint) << "]"
                << (joint.end_site ? "  + End Site" : "") << '\n';
    }
  }
}

}  // namespace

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

std::string number_text(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

CLI::Validator finite_number() {
  return number_check("a finite number", [](double) { return true; }, "FINITE");
}

CLI::Validator positive_number() {
  return number_check("a finite number above 0", [](double v) { return v > 0.0; }, "POSITIVE");
}

CLI::Validator number_in(double lo, double hi) {
  return number_check("a number from " + number_text(lo) + " to " + number_text(hi), [lo, hi](double v) { return v >= lo && v <= hi; },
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
  return number_check("a frame rate from 1 to 1000 Hz", [](double v) { return v >= 1.0 && v <= 1000.0; }, "HZ");
}

std::string fixed(double v, int decimals) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(decimals);
  s << v;
  return s.str();
}

void report(const std::string& message, int& exit_code) {
  std::cerr << message << '\n';
  exit_code = 1;
}

std::optional<Clip> load_clip(const std::string& path, int& exit_code) {
  Result<Clip> clip = read_bvh(path);
  if (!clip) {
    report(clip.message(), exit_code);
    return std::nullopt;
  }
  return std::move(clip).value();
}

void add_info_command(CLI::App& app, int& exit_code) {
  struct Options {
    std::string path;
    bool joints = false;
    bool json = false;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("info", "Summarise a BVH clip: skeleton, channels, frames, frame rate, actor height");
  cmd->add_option("clip", opt->path, "BVH file")->required();
  cmd->add_flag("--joints", opt->joints, "Also print the joint hierarchy with channels");
  cmd->add_flag("--json", opt->json, "Print JSON instead of text");
  cmd->callback([opt, &exit_code] {
    if (std::optional<Clip> clip = load_clip(opt->path, exit_code)) print_info(opt->path, *clip, opt->joints, opt->json);
  });
}

void add_resample_command(CLI::App& app, int& exit_code) {
  struct Options {
    std::string in, out;
    double fps = 0.0;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("resample", "Write a clip at another frame rate (slerp rotations, lerp positions)");
  cmd->add_option("clip", opt->in, "BVH file")->required();
  cmd->add_option("--fps", opt->fps, "Target frame rate in Hz, e.g. 60 or 30")->required()->check(frame_rate());
  cmd->add_option("-o,--output", opt->out, "Output BVH file (written atomically)")->required();
  cmd->callback([opt, &exit_code] {
    const std::optional<Clip> clip = load_clip(opt->in, exit_code);
    if (!clip) return;
    Result<Clip> out = resample(*clip, opt->fps);
    Status written = out ? write_bvh(out.value(), opt->out) : out.status();
    if (!written.ok()) return report(written.message(), exit_code);
    std::cout << opt->out << ": " << out.value().num_frames << " frames at " << fixed(opt->fps, 3) << " Hz (from "
              << clip->num_frames << " at " << fixed(clip->frame_rate(), 3) << " Hz)\n";
  });
}

void add_synth_command(CLI::App& app, int& exit_code) {
  struct Options {
    std::string out;
    synth::CorpusOptions corpus;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand(
      "synth", "Write a synthetic corpus on the CMU skeleton: neutral and expressive clips, ground truth B and E, contacts");
  cmd->add_option("--out", opt->out, "Output folder (created if missing; files written atomically)")->required();
  cmd->add_option("--seed", opt->corpus.seed, "Random seed; the same seed and options give byte-identical files")
      ->capture_default_str()
      ->check(whole_number());
  cmd->add_option("--neutral", opt->corpus.neutral, "Number of body-mechanics-only clips")->capture_default_str();
  cmd->add_option("--expressive", opt->corpus.expressive, "Number of clips with gestures")->capture_default_str();
  cmd->add_option("--seconds", opt->corpus.seconds, "Length of each clip in seconds")->capture_default_str();
  cmd->add_option("--fps", opt->corpus.fps, "Frame rate in Hz")->capture_default_str();
  cmd->add_option("--actors", opt->corpus.actors, "Number of distinct bodies (1.5 m to 1.95 m)")->capture_default_str();
  cmd->callback([opt, &exit_code] {
    const auto t0 = std::chrono::steady_clock::now();
    const Status st = synth::write_corpus(opt->corpus, opt->out);
    if (!st.ok()) return report(st.message(), exit_code);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << opt->out << ": " << opt->corpus.neutral << " neutral + " << opt->corpus.expressive
              << " expressive clips of " << fixed(opt->corpus.seconds, 1) << " s at " << fixed(opt->corpus.fps, 1)
              << " Hz, " << opt->corpus.actors << " actors, in " << fixed(s, 2) << " s (see " << opt->out
              << "/MANIFEST.tsv)\n";
  });
}

namespace {

// The config's `features:` (and everything else, via finish) with --set overrides applied.
Result<FeatureSettings> load_feature_settings(const std::string& config, const std::vector<std::string>& sets) {
  if (config.empty() && sets.empty()) return FeatureSettings{};
  Result<ConfigMap> m = config.empty() ? ConfigMap::parse("{}", "--set") : ConfigMap::load_file(config, sets);
  if (!m) return Error{m.message()};
  if (config.empty())
    for (const std::string& s : sets) DECOUPLE_RETURN_IF_ERROR(m.value().apply_override(s));
  FeatureSettings f = read_feature_settings(m.value().map("features"));
  accept_experiment_sections(m.value());  // this command reads only features:
  DECOUPLE_RETURN_IF_ERROR(m.value().finish());
  DECOUPLE_RETURN_IF_ERROR(f.validate());
  return f;
}

double peak_memory_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;  // Linux reports KiB
}

}  // namespace

void add_features_command(CLI::App& app, int& exit_code) {
  struct Options {
    std::string clip, csv, config, contacts;
    std::vector<std::string> sets;
    double fps = 0.0;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("features", "Compute the dynamics features of a clip, frame by frame");
  cmd->add_option("clip", opt->clip, "BVH file")->required();
  cmd->add_option("--csv", opt->csv, "Write every frame's features (and raw contact flags) to this CSV file");
  cmd->add_option("--config", opt->config, "Experiment config whose features: section to use (default settings otherwise)");
  cmd->add_option("--set", opt->sets, "Override a config key, e.g. --set features.contact_speed=0.3");
  cmd->add_option("--fps", opt->fps, "Resample to this frame rate first (as a data set would)")->check(frame_rate());
  cmd->add_option("--contacts", opt->contacts, "Planned contacts (frame,left,right CSV, as decouple synth writes) to score against");
  cmd->callback([opt, &exit_code] {
    auto fail = [&](const std::string& message) { report(message, exit_code); };
    Result<FeatureSettings> settings = load_feature_settings(opt->config, opt->sets);
    if (!settings) return fail(settings.message());
    std::optional<Clip> clip = load_clip(opt->clip, exit_code);
    if (!clip) return;
    if (opt->fps > 0.0) {
      Result<Clip> r = resample(*clip, opt->fps);
      if (!r) return fail(r.message());
      clip = std::move(r).value();
    }
    Result<ClipFeatures> f = extract_clip_features(*clip, settings.value());
    if (!f) return fail(opt->clip + ": " + f.message());
    const ClipFeatures& x = f.value();
    const std::vector<std::string> names = settings.value().names();
    const auto contact = std::find(names.begin(), names.end(), "contact.left") - names.begin();
    std::cout << opt->clip << ": " << x.frames << " frames, " << x.dimension << " features, floor "
              << fixed(x.floor_height, 2) << ", actor height " << fixed(x.scale.height, 1) << ", hips height "
              << fixed(x.scale.hips_height, 1) << " (file units)\n";
    if (contact < static_cast<long>(names.size())) {
      double down[2] = {0, 0};
      for (int i = 0; i < x.frames; ++i)
        for (int k = 0; k < 2; ++k) down[k] += x.values[static_cast<std::size_t>(i) * x.dimension + contact + k];
      std::cout << "feet on the ground: left " << fixed(100.0 * down[0] / x.frames, 1) << "%, right "
                << fixed(100.0 * down[1] / x.frames, 1) << "% of frames\n";
      if (!opt->contacts.empty()) {
        Result<std::string> contacts = read_file(opt->contacts);
        if (!contacts) return fail(contacts.message());
        std::istringstream in(contacts.value());
        std::string line;
        std::getline(in, line);
        long agree = 0, total = 0;
        for (int i = 0; i < x.frames && std::getline(in, line); ++i) {
          int frame = 0, truth[2] = {0, 0};
          if (std::sscanf(line.c_str(), "%d,%d,%d", &frame, &truth[0], &truth[1]) != 3)
            return fail(opt->contacts + ":" + std::to_string(i + 2) + ": error: expected frame,left,right");
          for (int k = 0; k < 2; ++k, ++total)
            agree += (x.values[static_cast<std::size_t>(i) * x.dimension + contact + k] > 0.5f) == (truth[k] != 0);
        }
        if (total == 0) return fail(opt->contacts + ": error: no contact rows");
        std::cout << "footstep accuracy against " << opt->contacts << ": " << fixed(100.0 * agree / total, 2) << "% of "
                  << total << " foot-frames\n";
      }
    }
    if (opt->csv.empty()) return;
    std::string out = "frame,time_s";
    for (const std::string& n : names) out += "," + n;
    out += ",contact_raw.left,contact_raw.right\n";
    char buf[64];
    for (int i = 0; i < x.frames; ++i) {
      out += std::to_string(i);
      std::snprintf(buf, sizeof buf, ",%.6f", i * clip->frame_time);
      out += buf;
      for (int d = 0; d < x.dimension; ++d) {
        std::snprintf(buf, sizeof buf, ",%.7g", x.values[static_cast<std::size_t>(i) * x.dimension + d]);
        out += buf;
      }
      out += "," + std::to_string(x.raw_contact[2 * i]) + "," + std::to_string(x.raw_contact[2 * i + 1]) + "\n";
    }
    const Status st = write_file_atomically(opt->csv, out);
    if (!st.ok()) return fail(st.message());
    std::cout << "wrote " << opt->csv << '\n';
  });
}

void add_dataset_command(CLI::App& app, int& exit_code) {
  struct Options {
    std::string config;
    std::vector<std::string> sets;
    bool no_cache = false, verbose = false;
  };
  auto opt = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("dataset", "Prepare an experiment's data sets (poses, features, split, statistics) and report sizes, time and memory");
  cmd->add_option("config", opt->config, "Experiment config (YAML)")->required();
  cmd->add_option("--set", opt->sets, "Override a config key, e.g. --set data.split.by=frame");
  cmd->add_flag("--no-cache", opt->no_cache, "Ignore and do not write the cache of prepared arrays");
  cmd->add_flag("-v,--verbose", opt->verbose, "Print each clip as it is loaded");
  cmd->callback([opt, &exit_code] {
    auto fail = [&](const std::string& message) { report(message, exit_code); };
    Result<ConfigMap> m = ConfigMap::load_file(opt->config, opt->sets);
    if (!m) return fail(m.message());
    const FeatureSettings features = read_feature_settings(m.value().map("features"));
    Result<DataConfig> data = read_data_config(m.value().map("data"));
    accept_experiment_sections(m.value());  // this command reads only features: and data:
    if (!data) return fail(data.message());
    if (Status st = m.value().finish(); !st.ok()) return fail(st.message());
    if (Status st = features.validate(); !st.ok()) return fail(st.message());
    static bool verbose = false;
    verbose = opt->verbose;
    auto log = [](const std::string& line) {
      if (verbose) std::cerr << "  " << line << '\n';
    };
    std::cout << "| set | clips | frames | train | test | pose dim | feature dim | frame rate | seconds | cache |\n"
                 "|---|---|---|---|---|---|---|---|---|---|\n";
    for (const SetSpec* spec : {&data.value().neutral, &data.value().unlabeled}) {
      const auto t0 = std::chrono::steady_clock::now();
      Result<PreparedSet> set = prepare_set(*spec, features, data.value().split, opt->no_cache ? "" : data.value().cache_dir, log);
      if (!set) return fail(set.message());
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const PreparedSet& p = set.value();
      std::cout << "| " << p.name << " | " << p.clips.size() << " | " << p.frames << " | " << p.frames - p.test_frames()
                << " | " << p.test_frames() << " | " << p.pose_dim() << " | " << p.feature_dim() << " | "
                << fixed(spec->frame_rate, 1) << " | " << fixed(s, 2) << " | "
                << (opt->no_cache ? "off" : p.from_cache ? "hit" : "written") << " |\n";
    }
    std::cout << "peak memory " << fixed(peak_memory_mib(), 1) << " MiB; split by " << data.value().split.by << ", "
              << fixed(100.0 * data.value().split.test_fraction, 0) << "% test, seed " << data.value().split.seed << '\n';
  });
}

}  // namespace decouple::cli
