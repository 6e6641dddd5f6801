// `decouple info`, `resample` and `render`: commands on clips alone.

#include "cli/commands.h"

#include "core/file_io.h"
#include "core/text.h"
#include "features/feature_extractor.h"
#include "motion/bvh.h"
#include "motion/compare.h"
#include "motion/resample.h"
#include "motion/rest_pose.h"
#include "render/renderer.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <iostream>
#include <memory>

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

// The height the dynamics features are normalised by (rest_actor_scale with the default joint
// names), so a .glb without the BVH's End Sites reports what the split will use.
double standing_height(const Skeleton& s, const RestPoseFacts& rest) {
  const Result<ActorScale> scale = rest_actor_scale(s, FeatureSettings{});
  return scale ? scale.value().height : rest.height;
}

void print_info_json(const std::string& path, const Clip& clip) {
  const Skeleton& s = clip.skeleton;
  const RestPoseFacts rest = rest_pose_facts(s);
  nlohmann::ordered_json j = {{"file", path},
                              {"joints", s.size()},
                              {"end_sites", s.end_site_count()},
                              {"channels_per_frame", s.channel_count()},
                              {"frames", clip.num_frames},
                              {"frame_time_s", clip.frame_time},
                              {"frame_rate_hz", clip.frame_rate()},
                              {"duration_s", clip.duration()},
                              {"rest_pose_upright", rest.upright},
                              {"actor_height", standing_height(s, rest)},
                              {"hips_joint", s.joints[rest.hips_joint].name},
                              {"hips_height", rest.hips_height}};
  nlohmann::ordered_json list = nlohmann::ordered_json::array();
  for (const Joint& joint : s.joints)
    list.push_back({{"name", joint.name},
                    {"parent", joint.parent < 0 ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(s.joints[joint.parent].name)},
                    {"channels", channel_list(joint)}});
  j["joint_list"] = list;
  // Names come from files: invalid UTF-8 is written as U+FFFD instead of failing the command.
  std::cout << j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) << '\n';
}

void print_info(const std::string& path, const Clip& clip, bool joints) {
  const Skeleton& s = clip.skeleton;
  const RestPoseFacts rest = rest_pose_facts(s);
  std::cout << "file          " << path << '\n'
            << "joints        " << s.size() << " (root '" << s.joints[0].name << "', " << s.end_site_count() << " end sites)\n"
            << "channels      " << s.channel_count() << " per frame; root: " << channel_list(s.joints[0]) << '\n';
  if (s.size() > 1) std::cout << "              others: " << typical_channels(s) << '\n';
  std::cout << "frames        " << clip.num_frames << '\n'
            << "frame rate    " << fixed_text(clip.frame_rate(), 3) << " Hz (frame time " << clip.frame_time << " s)\n"
            << "duration      " << fixed_text(clip.duration(), 3) << " s\n";
  if (rest.upright) {
    std::cout << "actor height  " << fixed_text(standing_height(s, rest), 1) << " (file units, rest pose, Y up)\n"
              << "hips height   " << fixed_text(rest.hips_height, 1) << " ('" << s.joints[rest.hips_joint].name
              << "' above the lowest rest-pose point)\n";
  } else {
    std::cout << "actor height  unknown: the rest pose (all rotations zero) is not standing upright\n";
  }
  if (!joints) return;
  std::cout << "hierarchy\n";
  std::vector<int> depth(s.size(), 0);
  for (int j = 0; j < s.size(); ++j) {
    const Joint& joint = s.joints[j];
    if (joint.parent >= 0) depth[j] = depth[joint.parent] + 1;
    std::cout << "  " << std::string(2 * depth[j], ' ') << joint.name << "  [" << channel_list(joint) << "]"
              << (joint.end_site ? "  + End Site" : "") << '\n';
  }
}

struct InfoOptions {
  std::string path;
  ClipFileOptions read;
  bool joints = false, json = false;
};

Status run_info(const InfoOptions& o) {
  Result<Clip> clip = read_clip_file(o.path, o.read);
  if (!clip) return clip.status();
  if (o.json) {
    print_info_json(o.path, clip.value());
  } else {
    print_info(o.path, clip.value(), o.joints);
  }
  return Status::success();
}

struct ResampleOptions {
  std::string in, out;
  ClipFileOptions read;
  double fps = 0.0;
};

Status run_resample(const ResampleOptions& o) {
  Result<Clip> clip = read_clip_file(o.in, o.read);
  if (!clip) return clip.status();
  Result<Clip> out = resample(clip.value(), o.fps);
  if (!out) return located(o.in, out.status());
  DECOUPLE_RETURN_IF_ERROR(write_clip_file(out.value(), o.out, character_of(o.in)));
  report_stream(o.out) << o.out << ": " << out.value().num_frames << " frames at " << fixed_text(o.fps, 3) << " Hz (from "
                       << clip.value().num_frames << " at " << fixed_text(clip.value().frame_rate(), 3) << " Hz)\n";
  return Status::success();
}

struct ConvertOptions {
  std::string in, out;
  ClipFileOptions read;
};

Status run_convert(const ConvertOptions& o) {
  Result<Clip> clip = read_clip_file(o.in, o.read);
  if (!clip) return clip.status();
  DECOUPLE_RETURN_IF_ERROR(write_clip_file(clip.value(), o.out, character_of(o.in)));
  report_stream(o.out) << o.out << ": " << clip.value().num_joints() << " joints, " << clip.value().num_frames << " frames at "
                       << fixed_text(clip.value().frame_rate(), 3) << " Hz\n";
  return Status::success();
}

struct CompareOptions {
  std::string a, b, csv;
  ClipFileOptions read;
};

Status run_compare(const CompareOptions& o) {
  Result<Clip> a = read_clip_file(o.a, o.read);
  if (!a) return a.status();
  Result<Clip> b = read_clip_file(o.b, o.read);
  if (!b) return b.status();
  Result<std::vector<JointDifference>> rows = compare_clips(a.value(), b.value(), o.b);
  if (!rows) return rows.status();
  std::cout << "| joint | mean angle (deg) | largest angle (deg) | largest distance (file units) |\n|---|---|---|---|\n";
  std::string csv = "joint,mean_angle_deg,max_angle_deg,max_distance\n";
  for (const JointDifference& d : rows.value()) {
    std::cout << "| " << d.joint << " | " << number_text(d.mean_angle_deg, 4) << " | " << number_text(d.max_angle_deg, 4) << " | "
              << number_text(d.max_distance, 4) << " |\n";
    csv += d.joint + "," + number_text(d.mean_angle_deg, 9) + "," + number_text(d.max_angle_deg, 9) + "," + number_text(d.max_distance, 9) +
           "\n";
  }
  if (!o.csv.empty()) {
    DECOUPLE_RETURN_IF_ERROR(write_file_atomically(o.csv, csv));
    std::cout << "wrote " << o.csv << '\n';
  }
  return Status::success();
}

struct RenderCommandOptions {
  std::vector<std::string> clips, labels;
  ClipFileOptions read;
  std::vector<int> frames = {0};
  std::string out, video;
  RenderOptions render;
};

Status run_render(RenderCommandOptions& o) {
  if (o.out.empty() == o.video.empty()) return error_at("render", "give -o out.png or --video out.mp4 (one of them)");
  std::vector<Clip> clips;
  for (const std::string& path : o.clips) {
    Result<Clip> c = read_clip_file(path, o.read);
    if (!c) return c.status();
    clips.push_back(std::move(c).value());
  }
  std::vector<const Clip*> pointers;
  int longest = 0;
  for (const Clip& c : clips) {
    pointers.push_back(&c);
    longest = std::max(longest, c.num_frames);
  }
  // A shorter clip shows its last frame where the others go on; a frame none of them has is a
  // mistake (seconds for frames?), not something to draw.
  for (const int f : o.frames)
    if (f < 0 || f >= longest)
      return error_at("render",
                      "--frames " + std::to_string(f) + " is not a frame of the clips (0 to " + std::to_string(longest - 1) + ")");
  if (!o.labels.empty() && o.labels.size() != o.clips.size())
    return error_at("--labels", "gives " + std::to_string(o.labels.size()) + " labels for " + std::to_string(o.clips.size()) +
                                    " clips (one per clip, comma-separated)");
  o.render.labels = o.labels;
  if (!o.video.empty()) {
    DECOUPLE_RETURN_IF_ERROR(write_video(pointers, o.render, o.video));
    std::cout << o.video << ": written\n";
    return Status::success();
  }
  Result<Figure> figure = Figure::make(pointers, o.frames, o.render);
  if (!figure) return figure.status();
  DECOUPLE_RETURN_IF_ERROR(figure.value().write_png(o.out));
  std::cout << o.out << ": " << figure.value().width() << "x" << figure.value().height() << " pixels\n";
  return Status::success();
}

}  // namespace

void add_clip_commands(CLI::App& app, Reporter& reporter) {
  {
    auto o = std::make_shared<InfoOptions>();
    CLI::App* cmd = app.add_subcommand("info", "Summarise a BVH clip: skeleton, channels, frames, frame rate, actor height");
    cmd->add_option("clip", o->path, "Clip file (BVH, or AMC with its ASF)")->required();
    add_clip_read_options(cmd, o->read);
    cmd->add_flag("--joints", o->joints, "Also print the joint hierarchy with channels");
    cmd->add_flag("--json", o->json, "Print JSON instead of text");
    cmd->callback(reporter.callback([o] { return run_info(*o); }));
  }
  {
    auto o = std::make_shared<ResampleOptions>();
    CLI::App* cmd = app.add_subcommand("resample", "Write a clip at another frame rate (slerp rotations, lerp positions)");
    cmd->add_option("clip", o->in, "Clip file (BVH, AMC with its ASF, glTF or FBX)")->required();
    add_clip_read_options(cmd, o->read, false);
    cmd->add_option("--fps", o->fps, "Target frame rate in Hz, e.g. 60 or 30")->required()->check(frame_rate());
    cmd->add_option("-o,--output", o->out, "Output clip: BVH, or glTF when it ends in .glb or .gltf (written atomically)")->required();
    cmd->callback(reporter.callback([o] { return run_resample(*o); }));
  }
  {
    auto o = std::make_shared<ConvertOptions>();
    CLI::App* cmd =
        app.add_subcommand("convert",
                           "Write a clip as BVH or glTF (-o out.glb): from CMU's ASF/AMC (skeleton found beside it or --asf), FBX, "
                           "BVH or glTF (a character keeps its meshes)");
    cmd->add_option("clip", o->in, "Clip file (BVH, AMC with its ASF, glTF or FBX)")->required();
    add_clip_read_options(cmd, o->read);
    cmd->add_option("-o,--output", o->out, "Output clip: BVH, or glTF when it ends in .glb or .gltf (written atomically)")->required();
    cmd->callback(reporter.callback([o] { return run_convert(*o); }));
  }
  {
    auto o = std::make_shared<CompareOptions>();
    CLI::App* cmd = app.add_subcommand("compare", "How far apart two takes of one skeleton are, per joint: rotation angles and positions");
    cmd->add_option("a", o->a, "First clip (BVH, or AMC with its ASF)")->required();
    cmd->add_option("b", o->b, "Second clip, same skeleton and frame count")->required();
    add_clip_read_options(cmd, o->read);
    cmd->add_option("--csv", o->csv, "Also write the table as CSV (joint,mean_angle_deg,max_angle_deg,max_distance)");
    cmd->callback(reporter.callback([o] { return run_compare(*o); }));
  }
  {
    auto o = std::make_shared<RenderCommandOptions>();
    CLI::App* cmd = app.add_subcommand("render", "Draw clips side by side (same camera and scale) at some frames, as PNG");
    cmd->add_option("clips", o->clips, "Clip files (BVH, or AMC with its ASF), one column each")->required();
    add_clip_read_options(cmd, o->read);
    cmd->add_option("--frames", o->frames, "Frame indices, one row each, e.g. 0,60,120")->delimiter(',')->capture_default_str();
    cmd->add_option("--labels", o->labels, "A label per clip, comma-separated")->delimiter(',');
    cmd->add_option("--azimuth", o->render.azimuth_deg, "Camera azimuth in degrees from the front")
        ->capture_default_str()
        ->check(finite_number());
    cmd->add_option("--elevation", o->render.elevation_deg, "Camera elevation in degrees")
        ->capture_default_str()
        ->check(number_in(-89.0, 89.0));
    cmd->add_option("--width", o->render.panel_width, "Panel width in pixels")->capture_default_str()->check(CLI::Range(32, 4096));
    cmd->add_option("--height", o->render.panel_height, "Panel height in pixels")->capture_default_str()->check(CLI::Range(32, 4096));
    cmd->add_option("-o,--output", o->out, "PNG file to write");
    cmd->add_option("--video", o->video, "Instead, a video of every frame: .mp4 (H.264) or .gif, through ffmpeg");
    cmd->callback(reporter.callback([o] { return run_render(*o); }));
  }
}

}  // namespace decouple::cli
