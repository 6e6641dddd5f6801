#include "cli/commands.h"

#include "motion/bvh.h"
#include "motion/resample.h"
#include "motion/rest_pose.h"
#include "synth/corpus.h"

#include <chrono>

#include <cstdio>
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

std::string fixed(double v, int decimals) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(decimals);
  s << v;
  return s.str();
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

// Reads `path`; on failure prints the one-line error, sets the exit code and returns nullopt.
std::optional<Clip> load_clip(const std::string& path, int& exit_code) {
  Result<Clip> clip = read_bvh(path);
  if (!clip) {
    std::cerr << clip.message() << '\n';
    exit_code = 1;
    return std::nullopt;
  }
  return std::move(clip).value();
}

}  // namespace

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
  cmd->add_option("--fps", opt->fps, "Target frame rate in Hz, e.g. 60 or 30")->required()->check(CLI::PositiveNumber);
  cmd->add_option("-o,--output", opt->out, "Output BVH file (written atomically)")->required();
  cmd->callback([opt, &exit_code] {
    const std::optional<Clip> clip = load_clip(opt->in, exit_code);
    if (!clip) return;
    Result<Clip> out = resample(*clip, opt->fps);
    Status written = out ? write_bvh(out.value(), opt->out) : out.status();
    if (!written.ok()) {
      std::cerr << written.message() << '\n';
      exit_code = 1;
      return;
    }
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
      ->capture_default_str();
  cmd->add_option("--neutral", opt->corpus.neutral, "Number of body-mechanics-only clips")->capture_default_str();
  cmd->add_option("--expressive", opt->corpus.expressive, "Number of clips with gestures")->capture_default_str();
  cmd->add_option("--seconds", opt->corpus.seconds, "Length of each clip in seconds")->capture_default_str();
  cmd->add_option("--fps", opt->corpus.fps, "Frame rate in Hz")->capture_default_str();
  cmd->add_option("--actors", opt->corpus.actors, "Number of distinct bodies (1.5 m to 1.95 m)")->capture_default_str();
  cmd->callback([opt, &exit_code] {
    const auto t0 = std::chrono::steady_clock::now();
    const Status st = synth::write_corpus(opt->corpus, opt->out);
    if (!st.ok()) {
      std::cerr << st.message() << '\n';
      exit_code = 1;
      return;
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << opt->out << ": " << opt->corpus.neutral << " neutral + " << opt->corpus.expressive
              << " expressive clips of " << fixed(opt->corpus.seconds, 1) << " s at " << fixed(opt->corpus.fps, 1)
              << " Hz, " << opt->corpus.actors << " actors, in " << fixed(s, 2) << " s (see " << opt->out
              << "/MANIFEST.tsv)\n";
  });
}

}  // namespace decouple::cli
