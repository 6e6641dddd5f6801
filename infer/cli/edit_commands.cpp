// The editing subcommands: check, split, modulate, mix, blend, stream, evaluate. Each reads BVH on the model's
// skeleton and writes BVH on the input skeleton, atomically.

#include "cli/commands.h"

#include "core/file_io.h"
#include "features/feature_extractor.h"
#include "motion/bvh.h"
#include "motion/kinematics.h"
#include "motion/resample.h"
#include "render/renderer.h"
#include "runtime/decoupler.h"
#include "runtime/live_decoupler.h"

#include <algorithm>
#include <cmath>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>

namespace decouple::cli {
namespace {

struct Common {
  std::string model;
  double activity_gain = 2.0, activity_exponent = 4.0;
  ActivityFilter filter() const { return ActivityFilter{activity_gain, activity_exponent}; }
};

void add_common(CLI::App* cmd, Common& c, bool model_positional = true) {
  if (model_positional) cmd->add_option("model", c.model, "Model file (.dcm) from decouple-train export")->required();
  cmd->add_option("--activity-gain", c.activity_gain, "g of the activity filter A = clamp((tanh(angle) g)^b, 0, 1)")
      ->capture_default_str()
      ->check(positive_number());
  cmd->add_option("--activity-exponent", c.activity_exponent, "b of the activity filter")
      ->capture_default_str()
      ->check(positive_number());
}

void fail(const std::string& message, int& exit_code) { report(message, exit_code); }

std::optional<Decoupler> load_model(const std::string& path, int& exit_code) {
  Result<Decoupler> d = Decoupler::load(path);
  if (!d) {
    fail(d.message(), exit_code);
    return std::nullopt;
  }
  return std::move(d).value();
}

std::optional<Clip> read_clip(const std::string& path, int& exit_code) { return load_clip(path, exit_code); }

std::optional<ClipLayers> split(const Decoupler& d, const Clip& clip, const std::string& source, const Common& c, int& exit_code) {
  Result<ClipLayers> l = d.split(clip, source, c.filter());
  if (!l) {
    fail(l.message(), exit_code);
    return std::nullopt;
  }
  return std::move(l).value();
}

bool write(const Clip& clip, const std::string& path, int& exit_code) {
  const Status st = write_bvh(clip, path);
  if (!st.ok()) fail(st.message(), exit_code);
  return st.ok();
}

// The first `frames` frames of `c` (frames <= c.num_frames), or `c` looped to `frames`.
Clip fit_length(const Clip& c, int frames) {
  Clip out = Clip::make(c.skeleton, frames, c.frame_time);
  for (int f = 0; f < frames; ++f) {
    const int src = f % c.num_frames;
    for (int j = 0; j < c.num_joints(); ++j) {
      out.rotation(f, j) = c.rotation(src, j);
      if (c.translation_slot[j] >= 0) out.set_local_translation(f, j, c.local_translation(src, j));
    }
  }
  return out;
}

// `b` at `a`'s frame rate, both cut to the shorter length (or `b` looped to `a`'s with `loop`).
bool reconcile(const Clip& a, Clip& b, bool loop, Clip& a_out, int& exit_code) {
  if (std::abs(b.frame_rate() - a.frame_rate()) > 1e-6 * a.frame_rate()) {
    Result<Clip> r = resample(b, a.frame_rate());
    if (!r) {
      fail(r.message(), exit_code);
      return false;
    }
    b = std::move(r).value();
  }
  const int frames = loop ? a.num_frames : std::min(a.num_frames, b.num_frames);
  a_out = fit_length(a, frames);
  b = fit_length(b, frames);
  return true;
}

// Both clips of a mix or blend, on the model's skeleton, at the first clip's rate and a common
// length, split into their layers.
struct LayerPair {
  ClipLayers a, b;
  int frames = 0;
};

std::optional<LayerPair> load_pair(const Decoupler& d, const std::string& path_a, const std::string& path_b, bool loop,
                                   const Common& c, int& exit_code) {
  std::optional<Clip> a = read_clip(path_a, exit_code);
  std::optional<Clip> b = a ? read_clip(path_b, exit_code) : std::nullopt;
  if (!b) return std::nullopt;
  for (const auto& [clip, path] : {std::make_pair(&*a, path_a), std::make_pair(&*b, path_b)}) {
    const Status st = d.check_skeleton(clip->skeleton, path);
    if (!st.ok()) {
      fail(st.message(), exit_code);
      return std::nullopt;
    }
  }
  Clip a_fit;
  if (!reconcile(*a, *b, loop, a_fit, exit_code)) return std::nullopt;
  std::optional<ClipLayers> la = split(d, a_fit, path_a, c, exit_code);
  std::optional<ClipLayers> lb = la ? split(d, *b, path_b, c, exit_code) : std::nullopt;
  if (!lb) return std::nullopt;
  return LayerPair{std::move(*la), std::move(*lb), a_fit.num_frames};
}

bool parse_window(const std::string& text, double& start, double& end) {
  const auto colon = text.find(':');
  if (colon == std::string::npos) return false;
  char* e1 = nullptr;
  char* e2 = nullptr;
  const std::string a = text.substr(0, colon), b = text.substr(colon + 1);
  start = std::strtod(a.c_str(), &e1);
  end = std::strtod(b.c_str(), &e2);
  return !a.empty() && !b.empty() && *e1 == '\0' && *e2 == '\0' && std::isfinite(start) && std::isfinite(end) && start >= 0 &&
         end >= start;
}

// Joint groups for reporting: which part of the body a joint belongs to.
std::string group_of(const std::string& joint) {
  if (joint.find("Leg") != std::string::npos || joint.find("Foot") != std::string::npos || joint.find("Toe") != std::string::npos ||
      joint.find("HipJoint") != std::string::npos)
    return "legs";
  if (joint == "LowerBack" || joint == "Spine" || joint == "Spine1") return "spine";
  if (joint == "Neck" || joint == "Neck1" || joint == "Head") return "neck and head";
  if (joint.rfind("Left", 0) == 0 || joint == "LThumb") return "left arm";
  if (joint.rfind("Right", 0) == 0 || joint == "RThumb") return "right arm";
  return "other";
}

}  // namespace

void add_render_command(CLI::App& app, int& exit_code) {
  struct Options {
    std::vector<std::string> clips, labels;
    std::vector<int> frames = {0};
    std::string out, video;
    RenderOptions render;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("render", "Draw clips side by side (same camera and scale) at some frames, as PNG");
  cmd->add_option("clips", o->clips, "BVH files, one column each")->required();
  cmd->add_option("--frames", o->frames, "Frame indices, one row each, e.g. 0,60,120")->delimiter(',')->capture_default_str();
  cmd->add_option("--labels", o->labels, "A label per clip, comma-separated")->delimiter(',');
  cmd->add_option("--azimuth", o->render.azimuth_deg, "Camera azimuth in degrees from the front")->capture_default_str()->check(finite_number());
  cmd->add_option("--elevation", o->render.elevation_deg, "Camera elevation in degrees")->capture_default_str()->check(number_in(-89.0, 89.0));
  cmd->add_option("--width", o->render.panel_width, "Panel width in pixels")->capture_default_str()->check(CLI::Range(32, 4096));
  cmd->add_option("--height", o->render.panel_height, "Panel height in pixels")->capture_default_str()->check(CLI::Range(32, 4096));
  cmd->add_option("-o,--output", o->out, "PNG file to write");
  cmd->add_option("--video", o->video, "Instead, a video of every frame: .mp4 (H.264) or .gif, through ffmpeg");
  cmd->callback([o, &exit_code] {
    if (o->out.empty() == o->video.empty()) return fail("render: error: give -o out.png or --video out.mp4 (one of them)", exit_code);
    std::vector<Clip> clips;
    for (const std::string& path : o->clips) {
      std::optional<Clip> c = read_clip(path, exit_code);
      if (!c) return;
      clips.push_back(std::move(*c));
    }
    std::vector<const Clip*> pointers;
    int longest = 0;
    for (const Clip& c : clips) {
      pointers.push_back(&c);
      longest = std::max(longest, c.num_frames);
    }
    // A shorter clip shows its last frame where the others go on; a frame none of them has is a
    // mistake (seconds for frames?), not something to draw.
    for (const int f : o->frames)
      if (f < 0 || f >= longest)
        return fail("render: error: --frames " + std::to_string(f) + " is not a frame of the clips (0 to " + std::to_string(longest - 1) + ")",
                    exit_code);
    o->render.labels = o->labels;
    if (!o->video.empty()) {
      const Status st = write_video(pointers, o->render, o->video);
      if (!st.ok()) return fail(st.message(), exit_code);
      std::cout << o->video << ": written\n";
      return;
    }
    Result<Figure> figure = Figure::make(pointers, o->frames, o->render);
    if (!figure) return fail(figure.message(), exit_code);
    const Status st = figure.value().write_png(o->out);
    if (!st.ok()) return fail(st.message(), exit_code);
    std::cout << o->out << ": " << figure.value().width() << "x" << figure.value().height() << " pixels\n";
  });
}

void add_stream_command(CLI::App& app, int& exit_code) {
  struct Options : Common {
    std::string layer = "mechanics";
    double floor = std::nan("");
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("stream",
                                     "Decouple a live BVH stream: a header then one MOTION line per frame on stdin, decoupled frames on stdout");
  add_common(cmd, *o);
  cmd->add_option("--layer", o->layer, "Which layer to write: mechanics (B') or expression (E*)")
      ->check(CLI::IsMember({"mechanics", "expression"}))
      ->capture_default_str();
  cmd->add_option("--floor", o->floor, "Floor height along the up axis (default: the lower toe in the first frame)")
      ->check(finite_number());
  cmd->callback([o, &exit_code] {
    std::optional<Decoupler> d = load_model(o->model, exit_code);
    if (!d) return;
    // The header: everything up to the Frame Time line, parsed by the ordinary reader. Lines and
    // the header are capped, so endless input without a Frame Time line cannot exhaust memory.
    constexpr std::size_t kMaxLine = std::size_t{1} << 20, kMaxHeader = std::size_t{4} << 20;
    std::string header, line;
    int line_number = 0;
    bool complete = false, too_long = false;
    auto input_failed = [&]() -> bool {
      if (too_long) {
        fail("stdin:" + std::to_string(line_number + 1) + ": error: line longer than " + std::to_string(kMaxLine) + " bytes", exit_code);
        return true;
      }
      if (std::ferror(stdin) || std::cin.bad()) {
        fail("stdin:" + std::to_string(line_number + 1) + ": error: cannot read (" + std::strerror(errno) + ")", exit_code);
        return true;
      }
      return false;
    };
    while (read_bounded_line(std::cin, line, kMaxLine, too_long)) {
      ++line_number;
      header += line + "\n";
      if (line.find("Frame Time") != std::string::npos) {
        complete = true;
        break;
      }
      if (header.size() > kMaxHeader)
        return fail("stdin:" + std::to_string(line_number) + ": error: header longer than " + std::to_string(kMaxHeader >> 20) +
                        " MiB without a 'Frame Time:' line",
                    exit_code);
    }
    if (!complete && input_failed()) return;
    if (!complete) return fail("stdin: error: the stream ended before its header did (no 'Frame Time:' line)", exit_code);
    Result<BvhHeader> parsed_header = parse_bvh_header(header, "stdin");
    if (!parsed_header) return fail(parsed_header.message(), exit_code);
    const Skeleton& skeleton = parsed_header.value().skeleton;
    const double frame_time = parsed_header.value().frame_time;
    const int declared = parsed_header.value().frames;
    Result<LiveDecoupler> live = LiveDecoupler::create(*d, skeleton, frame_time,
                                                       std::isnan(o->floor) ? std::nullopt : std::optional<double>(o->floor),
                                                       o->filter(), "stdin");
    if (!live) return fail(live.message(), exit_code);
    const int joints = skeleton.size();
    std::vector<Quat> rotations(joints), layer(joints);
    std::vector<Eigen::Vector3d> translations(std::max(1, skeleton.translated_joint_count()));
    const bool mechanics = o->layer == "mechanics";
    BvhFrameWriter writer(skeleton);
    BvhLineReader reader(skeleton);
    // Each frame is flushed as it is made (a live consumer waits for it); a failed write stops the
    // stream at once instead of decoupling frames nobody receives.
    auto output_failed = [&]() -> bool {
      if (std::cout.good()) return false;
      fail(std::string("stdout: error: cannot write (") + std::strerror(errno) + ")", exit_code);
      return true;
    };
    std::cout << writer.header(declared, frame_time) << std::flush;
    if (output_failed()) return;
    while (read_bounded_line(std::cin, line, kMaxLine, too_long)) {
      ++line_number;
      if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
      const Status parsed = reader.parse(line, rotations.data(), translations.data(), "stdin", line_number);
      if (!parsed.ok()) return fail(parsed.message(), exit_code);
      live.value().push(rotations.data(), translations.data(), mechanics ? layer.data() : nullptr, mechanics ? nullptr : layer.data());
      std::cout << writer.line(layer.data(), translations.data()) << std::flush;
      if (output_failed()) return;
    }
    input_failed();
  });
}

void add_evaluate_command(CLI::App& app, int& exit_code) {
  struct Options : Common {
    std::string corpus, csv;
  };
  auto o = std::make_shared<Options>();
  CLI::App* cmd = app.add_subcommand("evaluate", "Score the recovered expressiveness against a synthetic corpus's true E, per joint group");
  cmd->footer(
      "Columns: the true E's mean angle, the error of the raw residual E = O B^-1 of the network's B (no filter), and the error of "
      "the filtered E*. B' errs exactly as E* does, since E* B' = O = E_true B_true.");
  add_common(cmd, *o);
  cmd->add_option("corpus", o->corpus, "Corpus folder with MANIFEST.tsv and truth/")->required();
  cmd->add_option("--csv", o->csv, "Also write the table as CSV (group,joint_frames,true_deg,raw_error_deg,filtered_error_deg)");
  cmd->callback([o, &exit_code] {
    std::optional<Decoupler> d = load_model(o->model, exit_code);
    if (!d) return;
    Result<std::string> manifest = read_file(o->corpus + "/MANIFEST.tsv");
    if (!manifest) return fail(manifest.message(), exit_code);
    struct Sum {
      double truth = 0, raw = 0, filtered = 0;  // radians, summed over joint-frames
      long n = 0;
    };
    std::map<std::string, Sum> groups;
    int clips = 0;
    std::istringstream lines(manifest.value());
    std::string line;
    std::getline(lines, line);  // header
    while (std::getline(lines, line)) {
      std::vector<std::string> cols;
      std::istringstream cells(line);
      for (std::string c; std::getline(cells, c, '\t');) cols.push_back(c);
      if (cols.size() < 13 || cols[1] != "expressive") continue;
      std::optional<Clip> clip = read_clip(o->corpus + "/" + cols[0], exit_code);
      std::optional<Clip> e_true = clip ? read_clip(o->corpus + "/" + cols[12], exit_code) : std::nullopt;
      std::optional<ClipLayers> l = e_true ? split(*d, *clip, cols[0], *o, exit_code) : std::nullopt;
      if (!l) return;
      const std::vector<int>& global = l->global_joints;
      for (int f = 0; f < clip->num_frames; ++f)
        for (int j = 0; j < clip->num_joints(); ++j) {
          if (std::find(global.begin(), global.end(), j) != global.end()) continue;  // root and hips: O in every layer
          const Quat raw = clip->rotation(f, j) * l->network.rotation(f, j).conjugate();  // E with A = 1
          for (Sum* s : {&groups[group_of(clip->skeleton.joints[j].name)], &groups["all joints"]}) {
            s->truth += quat_angle(e_true->rotation(f, j));
            s->raw += angle_between(raw, e_true->rotation(f, j));
            s->filtered += angle_between(l->expression.rotation(f, j), e_true->rotation(f, j));
            ++s->n;
          }
        }
      ++clips;
    }
    if (clips == 0) return fail(o->corpus + "/MANIFEST.tsv: error: no expressive clips with ground truth", exit_code);
    constexpr double kDeg = 180.0 / 3.14159265358979323846;
    // "all joints" last, the groups alphabetically before it.
    std::vector<std::pair<std::string, Sum>> rows;
    for (const auto& [name, s] : groups)
      if (name != "all joints") rows.emplace_back(name, s);
    rows.emplace_back("all joints", groups["all joints"]);
    const ActivityFilter filter = o->filter();
    std::printf("%d expressive clips of %s; activity filter g = %g, b = %g; mean angles in degrees over frames and joints\n\n", clips,
                o->corpus.c_str(), filter.gain, filter.exponent);
    std::printf("| joint group | true E | error of raw E = O B^-1 | error of filtered E* |\n|---|---|---|---|\n");
    std::string csv = "group,joint_frames,true_deg,raw_error_deg,filtered_error_deg\n";
    for (const auto& [name, s] : rows) {
      std::printf("| %s | %.2f | %.2f | %.2f |\n", name.c_str(), kDeg * s.truth / s.n, kDeg * s.raw / s.n, kDeg * s.filtered / s.n);
      char buffer[256];
      std::snprintf(buffer, sizeof buffer, "%s,%ld,%.4f,%.4f,%.4f\n", name.c_str(), s.n, kDeg * s.truth / s.n, kDeg * s.raw / s.n,
                    kDeg * s.filtered / s.n);
      csv += buffer;
    }
    if (!o->csv.empty()) {
      if (Status st = write_file_atomically(o->csv, csv); !st.ok()) return fail(st.message(), exit_code);
      std::printf("\nwrote %s\n", o->csv.c_str());
    }
  });
}

void add_edit_commands(CLI::App& app, int& exit_code) {
  // ---- check ----------------------------------------------------------------------------------
  {
    auto model = std::make_shared<std::string>();
    CLI::App* cmd = app.add_subcommand("check", "Load a model, rerun its embedded reference outputs, print its layout and sizes");
    cmd->add_option("model", *model, "Model file (.dcm)")->required();
    cmd->callback([model, &exit_code] {
      std::optional<Decoupler> d = load_model(*model, exit_code);
      if (!d) return;
      const ModelData& m = d->model();
      std::error_code ec;
      std::cout << *model << ": Decouple model, format version 1, " << std::filesystem::file_size(*model, ec) << " bytes\n"
                << "skeleton     " << m.joint_names.size() << " joints (root '" << m.joint_names.front() << "')\n"
                << "pose layout  " << m.pose_joints.size() << " joints x 4 = " << 4 * m.pose_joints.size() << " values\n"
                << "features     " << m.features.dimension() << " values:";
      for (const std::string& n : m.features.names()) std::cout << ' ' << n;
      std::cout << "\nlayers      ";
      for (std::size_t l = 0; l < m.layers.size(); ++l) {
        const NamedTensor* w = m.find(m.layers[l] + ".weight");
        std::cout << ' ' << m.layers[l] << " " << w->shape[1] << "->" << w->shape[0] << " (" << m.activations[l] << ")";
      }
      std::cout << "\nreferences   " << m.find("reference.features")->shape[0] << " inputs, largest difference from LibTorch "
                << d->reference_error() << ": ok\n";
      if (!m.description.empty()) std::cout << "description  " << m.description << '\n';
    });
  }
  // ---- split ----------------------------------------------------------------------------------
  {
    struct Options : Common {
      std::string clip, out;
      bool render = false;
    };
    auto o = std::make_shared<Options>();
    CLI::App* cmd = app.add_subcommand("split", "Split a clip into body mechanics (B') and expressiveness (E*) BVH files");
    add_common(cmd, *o);
    cmd->add_option("clip", o->clip, "BVH clip on the model's skeleton")->required();
    cmd->add_option("--out", o->out, "Output folder: mechanics.bvh, expression.bvh, network.bvh, activity.csv")->required();
    cmd->add_flag("--render", o->render, "Also write split.png: original, body mechanics and expressiveness side by side");
    cmd->callback([o, &exit_code] {
      std::optional<Decoupler> d = load_model(o->model, exit_code);
      std::optional<Clip> clip = d ? read_clip(o->clip, exit_code) : std::nullopt;
      std::optional<ClipLayers> l = clip ? split(*d, *clip, o->clip, *o, exit_code) : std::nullopt;
      if (!l) return;
      // The set is written into a temporary folder and put in place whole, so a failure or a kill
      // never leaves new files beside old ones.
      Result<StagedFolder> staged =
          StagedFolder::begin(o->out, {"mechanics.bvh", "expression.bvh", "network.bvh", "activity.csv", "split.png"});
      if (!staged) return fail(staged.message(), exit_code);
      StagedFolder& folder = staged.value();
      if (!write(l->mechanics, folder.path("mechanics.bvh"), exit_code) || !write(l->expression, folder.path("expression.bvh"), exit_code) ||
          !write(l->network, folder.path("network.bvh"), exit_code))
        return;
      // Mean activity per joint: where the expressiveness is.
      const int joints = clip->num_joints();
      std::string csv = "joint,mean_activity,max_activity\n";
      std::vector<std::pair<double, std::string>> ranked;
      for (int j = 0; j < joints; ++j) {
        double sum = 0, top = 0;
        for (int f = 0; f < clip->num_frames; ++f) {
          const double a = l->activity[static_cast<std::size_t>(f) * joints + j];
          sum += a;
          top = std::max(top, a);
        }
        char row[160];
        std::snprintf(row, sizeof row, "%s,%.4f,%.4f\n", clip->skeleton.joints[j].name.c_str(), sum / clip->num_frames, top);
        csv += row;
        ranked.emplace_back(sum / clip->num_frames, clip->skeleton.joints[j].name);
      }
      const Status st = write_file_atomically(folder.path("activity.csv"), csv);
      if (!st.ok()) return fail(st.message(), exit_code);
      if (o->render) {
        const int n = clip->num_frames;
        RenderOptions options;
        options.labels = {"original", "body mechanics B'", "expressiveness E*"};
        Result<Figure> figure = Figure::make({&*clip, &l->mechanics, &l->expression}, {n / 4, n / 2, 3 * n / 4}, options);
        const Status drawn = figure ? figure.value().write_png(folder.path("split.png")) : figure.status();
        if (!drawn.ok()) return fail(drawn.message(), exit_code);
      }
      if (Status committed = folder.commit(); !committed.ok()) return fail(committed.message(), exit_code);
      std::sort(ranked.rbegin(), ranked.rend());
      std::cout << o->out << ": mechanics.bvh, expression.bvh, network.bvh, activity.csv (" << clip->num_frames
                << " frames); most expressive joints:";
      for (int k = 0; k < 5 && k < static_cast<int>(ranked.size()); ++k) {
        char cell[96];
        std::snprintf(cell, sizeof cell, " %s %.2f", ranked[k].second.c_str(), ranked[k].first);
        std::cout << cell;
      }
      std::cout << '\n';
    });
  }
  // ---- modulate -------------------------------------------------------------------------------
  {
    struct Options : Common {
      std::string clip, out;
      double gain = 1.0;
    };
    auto o = std::make_shared<Options>();
    CLI::App* cmd = app.add_subcommand("modulate", "Scale a clip's expressiveness (E*^gain * B'), keeping its body mechanics");
    add_common(cmd, *o);
    cmd->add_option("clip", o->clip, "BVH clip on the model's skeleton")->required();
    cmd->add_option("--gain", o->gain, "Expressiveness scale: 0.5 halves it, 1.5 exaggerates, 1 keeps the clip")->required()->check(number_in(0.0, 4.0));
    cmd->add_option("-o,--output", o->out, "Output BVH")->required();
    cmd->callback([o, &exit_code] {
      std::optional<Decoupler> d = load_model(o->model, exit_code);
      std::optional<Clip> clip = d ? read_clip(o->clip, exit_code) : std::nullopt;
      std::optional<ClipLayers> l = clip ? split(*d, *clip, o->clip, *o, exit_code) : std::nullopt;
      if (l && write(modulate(*l, o->gain), o->out, exit_code)) std::cout << o->out << ": expressiveness x" << o->gain << '\n';
    });
  }
  // ---- mix ------------------------------------------------------------------------------------
  {
    struct Options : Common {
      std::string mechanics, expression, out, length = "trim";
    };
    auto o = std::make_shared<Options>();
    CLI::App* cmd = app.add_subcommand("mix", "Put the expressiveness of one clip onto the body mechanics of another");
    add_common(cmd, *o);
    cmd->add_option("--mechanics", o->mechanics, "Clip giving the body mechanics (and the root, length and frame rate)")->required();
    cmd->add_option("--expression", o->expression, "Clip giving the expressiveness (resampled to the mechanics' rate)")->required();
    cmd->add_option("--length", o->length, "trim: both cut to the shorter; loop: the expression loops to the mechanics' length")
        ->check(CLI::IsMember({"trim", "loop"}))
        ->capture_default_str();
    cmd->add_option("-o,--output", o->out, "Output BVH")->required();
    cmd->callback([o, &exit_code] {
      std::optional<Decoupler> d = load_model(o->model, exit_code);
      std::optional<LayerPair> p = d ? load_pair(*d, o->mechanics, o->expression, o->length == "loop", *o, exit_code) : std::nullopt;
      if (p && write(mix(p->a, p->b), o->out, exit_code))
        std::cout << o->out << ": " << p->frames << " frames, body mechanics of " << o->mechanics << ", expressiveness of "
                  << o->expression << '\n';
    });
  }
  // ---- blend ----------------------------------------------------------------------------------
  {
    struct Options : Common {
      std::string a, b, out, mechanics_window, expression_window;
      bool naive = false;
    };
    auto o = std::make_shared<Options>();
    CLI::App* cmd = app.add_subcommand("blend", "Blend from clip A to clip B with separate transition windows for B' and E*");
    add_common(cmd, *o);
    cmd->add_option("a", o->a, "First clip")->required();
    cmd->add_option("b", o->b, "Second clip (resampled to A's rate; both cut to the shorter)")->required();
    cmd->add_option("--mechanics-window", o->mechanics_window, "T0:T1 seconds over which body mechanics goes from A to B")->required();
    cmd->add_option("--expression-window", o->expression_window, "T2:T3 seconds over which expressiveness goes from A to B");
    cmd->add_flag("--naive", o->naive, "The ordinary whole-pose blend over the mechanics window, to compare against");
    cmd->add_option("-o,--output", o->out, "Output BVH")->required();
    cmd->callback([o, &exit_code] {
      double m0 = 0, m1 = 0, e0 = 0, e1 = 0;
      if (!parse_window(o->mechanics_window, m0, m1))
        return fail("blend: error: --mechanics-window must be T0:T1 seconds with 0 <= T0 <= T1, got '" + o->mechanics_window + "'", exit_code);
      if (!o->naive && !parse_window(o->expression_window, e0, e1))
        return fail("blend: error: --expression-window must be T2:T3 seconds with 0 <= T2 <= T3, got '" + o->expression_window + "'",
                    exit_code);
      std::optional<Decoupler> d = load_model(o->model, exit_code);
      std::optional<LayerPair> p = d ? load_pair(*d, o->a, o->b, false, *o, exit_code) : std::nullopt;
      if (!p) return;
      // A window that opens after the last frame blends nothing: a mistake (frames for seconds?).
      const double end = (p->frames - 1) * p->a.mechanics.frame_time;
      for (const auto& [name, start] : {std::pair<const char*, double>{"--mechanics-window", m0}, {"--expression-window", o->naive ? 0.0 : e0}})
        if (start > end)
          return fail("blend: error: " + std::string(name) + " opens at " + fixed(start, 3) + " s, after the last frame (" + fixed(end, 3) +
                          " s): the blend would never reach clip B",
                      exit_code);
      if (write(blend(p->a, p->b, m0, m1, e0, e1, o->naive), o->out, exit_code))
        std::cout << o->out << ": " << p->frames << " frames, " << (o->naive ? "naive blend" : "asynchronous blend") << '\n';
    });
  }
}

}  // namespace decouple::cli
