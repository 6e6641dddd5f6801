// `decouple stream MODEL`: a live BVH stream decoupled frame by frame (a header, then one MOTION
// line per frame on stdin; the chosen layer's frames on stdout as they come).

#include "cli/commands.h"

#include "core/file_io.h"
#include "core/text.h"
#include "motion/bvh.h"
#include "runtime/decoupler.h"
#include "runtime/foot_fix.h"
#include "runtime/live_decoupler.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <memory>
#include <optional>

namespace decouple::cli {
namespace {

struct StreamOptions : ModelOptions {
  std::string layer = "mechanics";
  bool no_foot_fix = false;
  double floor = std::nan("");
};

// Lines and the header are capped, so endless input without a Frame Time line cannot exhaust memory.
constexpr std::size_t kMaxLine = std::size_t{1} << 20, kMaxHeader = std::size_t{4} << 20;

// Why reading stdin stopped, if it failed: a line too long or a read error (at `line_number`).
Status input_status(bool too_long, int line_number) {
  if (too_long) return error_at("stdin:" + std::to_string(line_number + 1), "line longer than " + std::to_string(kMaxLine) + " bytes");
  if (std::ferror(stdin) || std::cin.bad())
    return error_at("stdin:" + std::to_string(line_number + 1), std::string("cannot read (") + std::strerror(errno) + ")");
  return Status::success();
}

// A failed write stops the stream at once instead of decoupling frames nobody receives.
Status output_status() {
  if (std::cout.good()) return Status::success();
  return error_at("stdout", std::string("cannot write (") + std::strerror(errno) + ")");
}

// The header: everything up to the Frame Time line, parsed by the ordinary reader.
Result<BvhHeader> read_header(std::string& line, int& line_number) {
  std::string header;
  bool too_long = false;
  while (read_bounded_line(std::cin, line, kMaxLine, too_long)) {
    ++line_number;
    header += line + "\n";
    if (line.find("Frame Time") != std::string::npos) return parse_bvh_header(header, "stdin");
    if (header.size() > kMaxHeader)
      return error_at("stdin:" + std::to_string(line_number),
                      "header longer than " + std::to_string(kMaxHeader >> 20) + " MiB without a 'Frame Time:' line");
  }
  DECOUPLE_RETURN_IF_ERROR(input_status(too_long, line_number));
  return error_at("stdin", "the stream ended before its header did (no 'Frame Time:' line)");
}

// A stream on another rig is mapped onto the model's skeleton with a mapping fixed from its first
// second: the up axis, and the twists when the rig's zero pose does not stand, come from motion.
constexpr double kMappingSeconds = 1.0;
constexpr int kMappingFrames = 480;
// Below this largest turn of any joint (radians) a first second holds too little motion to read
// twists from.
constexpr double kStillTurn = 10.0 * kRadiansPerDegree;

// What the stream's mapping decided, on stderr (stdout carries the frames): a user comparing a
// stream with `split` sees where they part, and a first second too still to decide from is named.
void report_mapping(const RigMapping& m, const Clip& first, bool saved) {
  std::string at_rest;
  for (int j = 0; j < m.skeleton().size(); ++j)
    if (m.rig_joint(j) < 0) at_rest += (at_rest.empty() ? "" : ", ") + m.skeleton().joints[j].name;
  std::cerr << "stream: mapping "
            << (saved ? "from the joint map's saved mapping" : "decided from the first " + std::to_string(first.num_frames) + " frames")
            << "; rest: " << (m.twist_from_motion() ? "twists from the motion" : "the rig's zero pose")
            << "; units: " << shortest_text(m.units()) << "; model joints at rest: " << (at_rest.empty() ? "none" : at_rest) << '\n';
  if (saved || !m.twist_from_motion()) return;
  // Twists read from the motion need motion: the largest turn of any joint over the first second.
  double moved = 0;
  for (int f = 1; f < first.num_frames; ++f)
    for (int j = 0; j < first.num_joints(); ++j) moved = std::max(moved, angle_between(first.rotation(f, j), first.rotation(0, j)));
  if (moved < kStillTurn)
    std::cerr << "stream: warning: the first second barely moves (largest turn " << fixed_text(moved * kDegreesPerRadian, 1)
              << " degrees), too little to read the rig's twists from; map a take offline (decouple map MODEL take.bvh --save-map "
                 "map.yaml) and stream with --joint-map map.yaml\n";
}

Status run_stream(const StreamOptions& o) {
  Result<Decoupler> d = load_decoupler(o.model, o.precision);
  if (!d) return d.status();
  Result<MapRequest> request = read_joint_map(o.joint_map);
  if (!request) return request.status();
  std::string line;
  int line_number = 0;
  Result<BvhHeader> header = read_header(line, line_number);
  if (!header) return header.status();
  const Skeleton& skeleton = header.value().skeleton;
  const double frame_time = header.value().frame_time;
  const int joints = skeleton.size();
  std::vector<Quat> rotations(joints), layer(joints);
  std::vector<Eigen::Vector3d> translations(std::max(1, skeleton.translated_joint_count()));
  const bool mechanics = o.layer == "mechanics";
  BvhFrameWriter writer(skeleton);
  BvhLineReader reader(skeleton);
  bool too_long = false;
  auto next_frame = [&](bool& got) -> Status {
    got = false;
    while (read_bounded_line(std::cin, line, kMaxLine, too_long)) {
      ++line_number;
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      DECOUPLE_RETURN_IF_ERROR(reader.parse(line, rotations.data(), translations.data(), "stdin", line_number));
      got = true;
      return Status::success();
    }
    return input_status(too_long, line_number);
  };

  // On another rig: a saved mapping, or the first second of frames fixes it (they come out a
  // second late).
  Clip first = Clip::make(skeleton, 0, frame_time);
  std::optional<RigMapping> mapping;
  const bool own = request.value().joints.empty() && d.value().check_skeleton(skeleton, "stdin").ok();
  if (!own && !request.value().frozen) {
    // At most kMappingFrames, so a stream at 100 kHz does not buffer 100000 frames first.
    const int wanted = std::clamp(static_cast<int>(std::ceil(kMappingSeconds / frame_time)), 1, kMappingFrames);
    for (bool got = true; got && first.num_frames < wanted;) {
      DECOUPLE_RETURN_IF_ERROR(next_frame(got));
      if (!got) break;
      first.rotations.insert(first.rotations.end(), rotations.begin(), rotations.end());
      first.translations.insert(first.translations.end(), translations.begin(), translations.begin() + first.num_translated);
      ++first.num_frames;
    }
    if (first.num_frames == 0) return error_at("stdin", "the stream ended before its first frame");
  }
  if (!own) {
    Result<ModelClip> mapped = d.value().on_model(first, request.value(), "stdin");
    if (!mapped) return mapped.status();
    mapping = std::move(mapped.value().mapping);
    report_mapping(*mapping, first, request.value().frozen.has_value());
  }
  if (!mapping) DECOUPLE_RETURN_IF_ERROR(d.value().check_body(skeleton, "stdin"));
  const Skeleton& model_skeleton = mapping ? mapping->skeleton() : skeleton;
  // The floor: --floor, else the saved mapping's (the offline split's), else the first frame's.
  const std::optional<double> floor = !std::isnan(o.floor) ? std::optional<double>(o.floor) : request.value().floor;
  Result<LiveDecoupler> live = LiveDecoupler::create(d.value(), model_skeleton, frame_time, floor, o.filter(), "stdin");
  if (!live) return live.status();
  // Body mechanics keeps the input's planted feet (runtime/foot_fix.h), causally like the rest.
  std::optional<FootFix> feet;
  if (mechanics && !o.no_foot_fix) {
    Result<FootFix> fix = FootFix::create(model_skeleton, d.value().model().features, frame_time, {}, "stdin");
    if (!fix) return fix.status();
    feet = std::move(fix).value();
  }
  auto fix_feet_of = [&](Quat* layer_rotations, const Quat* input_rotations, const Eigen::Vector3d* input_translations) {
    if (feet) {
      // The floor a stream learns from its first frame, known from the first push on.
      feet->set_floor(d.value().model().features.up, live.value().floor_height(), live.value().actor_height());
      feet->push(layer_rotations, input_translations, input_rotations, input_translations,
                 {live.value().contact(0), live.value().contact(1)});
    }
  };
  RigMapping::Workspace workspace = mapping ? mapping->make_workspace() : RigMapping::Workspace{};
  std::vector<Quat> model_rotations(model_skeleton.size()), model_layer(model_skeleton.size());
  std::vector<Eigen::Vector3d> model_translations(std::max(1, model_skeleton.translated_joint_count()));
  std::vector<Eigen::Vector3d> out_translations(translations.size());
  // The expression of rig joints the model lacks is the identity (to_rig_frame reads the input's
  // rotations only there).
  const std::vector<Quat> identity(static_cast<std::size_t>(joints), Quat::Identity());
  // The floor in use, on stderr once it is known (after the first frame when the stream finds it).
  bool floor_told = false;
  auto tell_floor = [&] {
    if (floor_told) return;
    floor_told = true;
    std::cerr << "stream: floor at " << fixed_text(live.value().floor_height(), 3) << " (model units, "
              << (!std::isnan(o.floor) ? "--floor"
                  : floor              ? "the joint map's, the offline split's"
                                       : "the first frame's lower toe")
              << ")\n";
  };
  // One frame in `rotations`/`translations` decoupled and written.
  auto process = [&]() -> Status {
    if (!mapping) {
      live.value().push(rotations.data(), translations.data(), mechanics ? layer.data() : nullptr, mechanics ? nullptr : layer.data());
      fix_feet_of(layer.data(), rotations.data(), translations.data());
      tell_floor();
      std::cout << writer.line(layer.data(), translations.data()) << std::flush;
      return output_status();
    }
    mapping->to_model_frame(rotations.data(), translations.data(), model_rotations.data(), model_translations.data(), workspace);
    live.value().push(model_rotations.data(), model_translations.data(), mechanics ? model_layer.data() : nullptr,
                      mechanics ? nullptr : model_layer.data());
    fix_feet_of(model_layer.data(), model_rotations.data(), model_translations.data());
    tell_floor();
    mapping->to_rig_frame(model_layer.data(), model_translations.data(), mechanics ? rotations.data() : identity.data(),
                          translations.data(), layer.data(), out_translations.data(), workspace);
    std::cout << writer.line(layer.data(), out_translations.data()) << std::flush;
    return output_status();
  };
  // Each frame is flushed as it is made: a live consumer waits for it.
  std::cout << writer.header(header.value().frames, frame_time) << std::flush;
  DECOUPLE_RETURN_IF_ERROR(output_status());
  for (int f = 0; f < first.num_frames; ++f) {
    const std::size_t i = static_cast<std::size_t>(f);
    std::copy_n(&first.rotations[i * joints], joints, rotations.begin());
    std::copy_n(first.translations.data() + i * first.num_translated, first.num_translated, translations.begin());
    DECOUPLE_RETURN_IF_ERROR(process());
  }
  for (bool got = true;;) {
    DECOUPLE_RETURN_IF_ERROR(next_frame(got));
    if (!got) return Status::success();
    DECOUPLE_RETURN_IF_ERROR(process());
  }
}

}  // namespace

void add_stream_command(CLI::App& app, Reporter& reporter) {
  auto o = std::make_shared<StreamOptions>();
  CLI::App* cmd = app.add_subcommand(
      "stream", "Decouple a live BVH stream: a header then one MOTION line per frame on stdin, decoupled frames on stdout");
  add_model_options(cmd, *o);
  cmd->add_option("--layer", o->layer, "Which layer to write: mechanics (B') or expression (E*)")
      ->check(CLI::IsMember({"mechanics", "expression"}))
      ->capture_default_str();
  cmd->add_option("--floor", o->floor, "Floor height along the up axis (default: the lower toe in the first frame)")
      ->check(finite_number());
  add_foot_fix_option(cmd, o->no_foot_fix);
  cmd->callback(reporter.callback([o] { return run_stream(*o); }));
}

}  // namespace decouple::cli
