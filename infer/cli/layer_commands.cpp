// `decouple check`, `map`, `split`, `modulate`, `mix` and `blend`: the model, and the editing
// operations on the two layers. Each reads clips on the model's skeleton or on any humanoid rig
// (mapped onto the model's skeleton and back: runtime ModelClip), and writes BVH on the input's
// rig, atomically.

#include "cli/commands.h"

#include "features/clip_features.h"

#include "core/file_io.h"
#include "core/text.h"
#include "motion/bvh.h"
#include "motion/joint_map.h"
#include "motion/resample.h"
#include "render/activity_map.h"
#include "render/renderer.h"
#include "runtime/clip_split.h"
#include "runtime/decoupler.h"
#include "runtime/edits.h"
#include "runtime/foot_fix.h"
#include "runtime/take_split.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <iterator>
#include <map>
#include <memory>
#include <optional>

namespace decouple::cli {
namespace {

struct CheckOptions {
  std::string model, precision = "float32";
};

Status run_check(const CheckOptions& o) {
  const std::string& path = o.model;
  Result<Decoupler> d = load_decoupler(path, o.precision);
  if (!d) return d.status();
  const ModelData& m = d.value().model();
  std::error_code ec;
  std::cout << path << ": Decouple model, format version " << static_cast<int>(m.version) << ", " << std::filesystem::file_size(path, ec)
            << " bytes\n"
            << "skeleton     " << m.skeleton.size() << " joints (root '" << m.skeleton.joints.front().name << "')"
            << (m.has_rest_pose ? ", with its rest pose" : ", hierarchy only (format 1: clips on other rigs cannot be mapped)") << "\n"
            << "pose layout  " << m.pose_joints.size() << " joints x 4 = " << 4 * m.pose_joints.size() << " values\n"
            << "features     " << m.features.dimension() << " values:";
  for (const std::string& n : m.features.names()) std::cout << ' ' << n;
  std::cout << "\nlayers      ";
  for (std::size_t l = 0; l < m.layers.size(); ++l) {
    const NamedTensor* w = m.find(m.layers[l] + ".weight");
    std::cout << ' ' << m.layers[l] << " " << w->shape[1] << "->" << w->shape[0] << " (" << m.activations[l] << ")";
  }
  const Network& network = d.value().network();
  std::cout << "\nweights      " << (m.storage == WeightStorage::kFloat16 ? "float16" : "float32") << " in the file\n"
            << "network      " << precision_name(network.precision()) << " on " << vector_unit_name(network.unit()) << "\n"
            << "references   " << m.find("reference.features")->shape[0] << " inputs, largest difference from LibTorch "
            << d.value().reference_error() << ": ok\n";
  if (!m.description.empty()) std::cout << "description  " << m.description << '\n';
  if (const std::vector<double> speeds = d.value().adaptation_speeds(); !speeds.empty()) {
    std::cout << "adapted to   " << speeds.size() << (speeds.size() == 1 ? " take" : " takes") << " moving at";
    for (std::size_t t = 0; t < speeds.size(); ++t) std::cout << (t ? ", " : " ") << fixed_text(speeds[t], 2);
    std::cout << " actor heights a second (a split of a clip unlike every one warns)\n";
  }
  return Status::success();
}

struct MapOptions {
  std::string model, clip, joint_map, out, save_map;
  ClipFileOptions read;
};

// The correspondence and the mapping the editing commands use for a clip's rig.
Status run_map(const MapOptions& o) {
  Result<Decoupler> d = Decoupler::load(o.model);
  if (!d) return d.status();
  Result<Clip> clip = read_clip_file(o.clip, o.read);
  if (!clip) return clip.status();
  Result<MapRequest> request = read_joint_map(o.joint_map);
  if (!request) return request.status();
  const Skeleton& model = d.value().model().skeleton;
  const Skeleton& rig = clip.value().skeleton;
  // The mapping the editing commands use (Decoupler::on_model, with its joints left at rest and its
  // twists matched); a format 1 model can only show the correspondence by role.
  std::optional<ModelClip> mapped;
  std::vector<int> rig_joint;
  if (d.value().model().has_rest_pose) {
    Result<ModelClip> m = d.value().on_model(clip.value(), request.value(), o.clip);
    if (!m) return m.status();
    mapped = std::move(m).value();
    for (int j = 0; j < model.size(); ++j) rig_joint.push_back(mapped->mapping ? mapped->mapping->rig_joint(j) : j);
  } else {
    Result<JointMap> map = map_joints(model, rig, o.clip, request.value().joints);
    if (!map) return map.status();
    rig_joint = map.value().rig_joint;
  }
  std::cout << "| model joint | role | " << o.clip << " |\n|---|---|---|\n";
  std::vector<char> plays(rig.size(), 0);
  int model_only = 0;
  for (int j = 0; j < model.size(); ++j) {
    const int r = rig_joint[j];
    if (r >= 0) plays[r] = 1;
    model_only += r < 0;
    std::cout << "| " << model.joints[j].name << " | " << joint_role(model.joints[j].name) << " | "
              << (r < 0 ? "(none: stays at rest)" : rig.joints[r].name) << " |\n";
  }
  std::string rig_only;
  int rig_only_count = 0;
  for (int r = 0; r < rig.size(); ++r)
    if (!plays[r]) {
      rig_only += (rig_only.empty() ? "" : ", ") + rig.joints[r].name;
      ++rig_only_count;
    }
  std::cout << model_only << " model joints without a match; " << rig_only_count << " rig joints the model lacks"
            << (rig_only.empty() ? "" : ": " + rig_only) << '\n';
  if (!mapped) {
    std::cout << "this model file (format 1) has no rest pose: export it again to map clips onto it\n";
    return Status::success();
  }
  if (!mapped->mapping) {
    std::cout << "the clip is on the model's skeleton: it is split as it is\n";
  } else {
    const RigMapping& r = *mapped->mapping;
    std::cout << "rest pose: "
              << (r.twist_from_motion() ? "bone twists from the motion (the rig's zero pose is not a standing body)"
                                        : "the rig's zero pose")
              << "; units: " << shortest_text(r.units()) << " model units per rig unit\n";
  }
  if (!o.out.empty()) {
    DECOUPLE_RETURN_IF_ERROR(write_clip_file(mapped->clip, o.out));
    report_stream(o.out) << o.out << ": the clip on the model's skeleton\n";
  }
  if (!o.save_map.empty()) {
    if (!mapped->mapping) return error_at(o.clip, "the clip is on the model's skeleton: there is no mapping to save");
    const double floor = estimate_floor_height(mapped->clip, d.value().model().features);
    DECOUPLE_RETURN_IF_ERROR(write_file_atomically(o.save_map, joint_map_yaml(model, rig, *mapped->mapping, floor, o.clip)));
    report_stream(o.save_map) << o.save_map << ": the mapping, for --joint-map (stream maps with it as split does)\n";
  }
  return Status::success();
}

// A model and what --joint-map asks for.
struct Model {
  Decoupler decoupler;
  MapRequest request;
};

Result<Model> load_model(const ModelOptions& o) {
  Result<Decoupler> d = load_decoupler(o.model, o.precision);
  if (!d) return d.status().error();
  Result<MapRequest> request = read_joint_map(o.joint_map);
  if (!request) return request.status().error();
  return Model{std::move(d).value(), std::move(request).value()};
}

// One clip (on any rig) split into its layers (runtime/clip_split.h). The editing commands fix
// the feet of their edit, not of B', so they split without the foot fix.
// `actor` is the performer's calibration file ("" for none).
Result<ClipSplit> split_clip_on(const Decoupler& d, const MapRequest& request, Clip clip, const std::string& path, const ModelOptions& o,
                                const std::string& actor, bool foot_fix = false) {
  SplitSettings settings{o.filter(), foot_fix, {}};
  settings.finger_posture_from_take = o.finger_posture_from_take();
  return split_with_actor(d, std::move(clip), request, actor, settings, path, o.read.warn);
}
Result<ClipSplit> split_clip_on(const Model& m, Clip clip, const std::string& path, const ModelOptions& o, const std::string& actor,
                                bool foot_fix = false) {
  return split_clip_on(m.decoupler, m.request, std::move(clip), path, o, actor, foot_fix);
}

Result<ClipSplit> load_and_split(const ModelOptions& o, const std::string& path) {
  Result<Model> m = load_model(o);
  if (!m) return m.status().error();
  Result<Clip> clip = read_clip_file(path, o.read);
  if (!clip) return clip.status().error();
  return split_clip_on(m.value(), std::move(clip).value(), path, o, o.actor);
}

struct SplitOptions : ModelOptions {
  std::string clip, out;
  bool render = false, no_foot_fix = false, additive = false, in_memory = false;
  std::string format = "bvh";  ///< "bvh": a file per layer; "glb": layers.glb, an animation per layer
};

const std::vector<std::string> kSplitFiles = {
    "mechanics.bvh",           "expression.bvh", "network.bvh",  "activity.csv", "expression.activity.csv",
    "expression.additive.bvh", "split.png",      "activity.png", "layers.glb"};

// The line that reports a split once it is in place, shared by both ways of splitting: its files,
// frames and floor, and the most expressive joints of `activity` (named on the input's rig).
std::string split_report(const std::vector<JointActivity>& activity, const SplitOptions& o, int frames, double floor) {
  std::vector<std::pair<double, std::string>> ranked;
  for (const JointActivity& a : activity)
    if (!a.joint.empty()) ranked.emplace_back(a.mean, a.joint);
  std::sort(ranked.rbegin(), ranked.rend());
  const std::string layers =
      o.format == "glb" ? std::string("layers.glb (original, mechanics, expression, network") + (o.additive ? ", additive), " : "), ")
                        : std::string("mechanics.bvh, expression.bvh, network.bvh, ") + (o.additive ? "expression.additive.bvh, " : "");
  std::string report = o.out + ": " + layers + "activity.csv, expression.activity.csv (" + std::to_string(frames) + " frames, floor at " +
                       fixed_text(floor, 3) + " model units); most expressive joints:";
  for (int k = 0; k < 5 && k < static_cast<int>(ranked.size()); ++k) {
    char cell[96];
    std::snprintf(cell, sizeof cell, " %s %.2f", ranked[k].second.c_str(), ranked[k].first);
    report += cell;
  }
  return report + '\n';
}

// The files of the split folder in `folder` (kSplitFiles), the additive layer when asked for;
// with `layer_files` false, only the tables (the layers go into layers.glb).
SplitFiles split_files(const StagedFolder& folder, bool additive, bool layer_files = true) {
  SplitFiles files;
  if (layer_files) {
    files.mechanics = folder.path("mechanics.bvh");
    files.expression = folder.path("expression.bvh");
    files.network = folder.path("network.bvh");
    if (additive) files.additive = folder.path("expression.additive.bvh");
  }
  // A per frame and joint, beside the layer it belongs to: `decouple view` colours E*'s joints by it.
  files.frame_activity = folder.path("expression.activity.csv");
  files.activity = folder.path("activity.csv");
  return files;
}

// A BVH take on the model's own skeleton, split in two streaming passes (runtime/take_split.h):
// memory does not grow with the take's length.
Status split_streaming(const SplitOptions& o, const Decoupler& model, BvhFileReader& take) {
  Result<StagedFolder> staged = StagedFolder::begin(o.out, kSplitFiles);
  if (!staged) return staged.status();
  StagedFolder& folder = staged.value();
  TakeSplitOptions options;
  options.filter = o.filter();
  options.foot_fix = !o.no_foot_fix;
  Result<ActorConstants> actor = load_actor(o.actor, model, take.header().skeleton, o.clip);
  if (!actor) return actor.status();
  options.actor = std::move(actor).value();
  options.finger_posture_from_take = o.finger_posture_from_take();
  TakeSplitFiles files;
  static_cast<SplitFiles&>(files) = split_files(folder, o.additive);
  files.shown_folder = o.out;
  Result<TakeSplit> split = split_take(model, take, options, files);
  if (!split) return split.status();
  DECOUPLE_RETURN_IF_ERROR(folder.commit());
  if (o.read.warn)
    for (const std::string& line : motion_warnings(options.actor, model.adaptation_speeds(), split.value().speed, o.clip))
      o.read.warn(line);
  std::cout << split_report(split.value().activity, o, split.value().frames, split.value().floor_height);
  return Status::success();
}

Status run_split(const SplitOptions& o) {
  Result<Model> m = load_model(o);
  if (!m) return m.status();
  // Long takes need the streaming split; it serves every BVH file on the model's skeleton without
  // pictures (they show the whole clip) or a joint map (other rigs are mapped from the whole clip).
  if (!o.in_memory && !o.render && o.format == "bvh" && o.joint_map.empty() && !is_amc_path(o.clip) && !is_gltf_path(o.clip) &&
      !is_fbx_path(o.clip) && std::filesystem::is_regular_file(o.clip)) {
    Result<BvhFileReader> take = BvhFileReader::open(o.clip);
    if (!take) return take.status();
    if (take_split_applies(m.value().decoupler, take.value().header(), o.clip).ok())
      return split_streaming(o, m.value().decoupler, take.value());
  }
  Result<Clip> input = read_clip_file(o.clip, o.read);
  if (!input) return input.status();
  // mechanics.bvh is a clip to use: its feet stay where the input's are while they are down.
  Result<ClipSplit> s = split_clip_on(m.value(), std::move(input).value(), o.clip, o, o.actor, !o.no_foot_fix);
  if (!s) return s.status();
  const ClipSplit& split = s.value();
  const Clip& clip = split.input;
  const ClipLayers& l = split.layers;
  // The set is written into a temporary folder and put in place whole, so a failure or a kill
  // never leaves new files beside old ones.
  Result<StagedFolder> staged = StagedFolder::begin(o.out, kSplitFiles);
  if (!staged) return staged.status();
  StagedFolder& folder = staged.value();
  const bool glb = o.format == "glb";
  Result<std::vector<JointActivity>> activity = write_split_files(split, split_files(folder, o.additive, !glb));
  if (!activity) return activity.status();
  if (glb) {
    // One file for an engine: the layers as named animations of the input's rig (of the
    // character itself, meshes and all, when the input was a glTF character).
    const Clip mechanics = split.mechanics_on_rig(), expression = split.expression_on_rig(), network = split.network_on_rig();
    const Clip additive = o.additive ? additive_layer(mechanics, clip) : Clip{};
    std::vector<GltfAnimation> animations = {
        {"original", &clip}, {"mechanics", &mechanics}, {"expression", &expression}, {"network", &network}};
    if (o.additive) animations.push_back({"additive", &additive});
    DECOUPLE_RETURN_IF_ERROR(write_gltf(animations, folder.path("layers.glb"), character_of(o.clip)));
  }
  if (o.render) {
    const int n = clip.num_frames;
    RenderOptions options;
    options.labels = {"original", "body mechanics B'", "expressiveness E*"};
    const Clip mechanics = split.mechanics_on_rig(), expression = split.expression_on_rig();
    Result<Figure> figure = Figure::make({&clip, &mechanics, &expression}, {n / 4, n / 2, 3 * n / 4}, options);
    if (!figure) return figure.status();
    DECOUPLE_RETURN_IF_ERROR(figure.value().write_png(folder.path("split.png")));
    // Where in the body and when: A per joint over time, joints grouped by body part (named on
    // the input's rig).
    std::vector<ActivityMapRow> rows;
    const std::vector<std::vector<int>> parts = body_part_joints(l.mechanics.skeleton, l.global_joints);
    const std::vector<std::string>& part_names = body_part_names();
    for (const char* part : {"head", "spine", "left_arm", "right_arm", "left_leg", "right_leg"}) {
      const auto at = std::find(part_names.begin(), part_names.end(), part) - part_names.begin();
      std::string label = part;
      std::replace(label.begin(), label.end(), '_', ' ');
      for (int j : parts[at]) {
        if (const std::string name = split.rig_name(j); !name.empty()) rows.push_back({label, name, j});
      }
    }
    DECOUPLE_RETURN_IF_ERROR(write_activity_map(rows, l.activity, l.mechanics.num_frames, l.mechanics.num_joints(), clip.frame_time,
                                                "activity A of " + std::filesystem::path(o.clip).filename().string(),
                                                folder.path("activity.png")));
  }
  DECOUPLE_RETURN_IF_ERROR(folder.commit());
  std::cout << split_report(activity.value(), o, clip.num_frames, split.floor_height());
  return Status::success();
}

struct ModulateOptions : ModelOptions {
  std::string clip, out, gain, joints;
  bool no_foot_fix = false;
};

Status run_modulate(const ModulateOptions& o) {
  Result<ClipSplit> s = load_and_split(o, o.clip);
  if (!s) return s.status();
  const ClipSplit& split = s.value();
  Result<JointControl> control = edit_control(split, o.joints, o.gain);
  if (!control) return control.status();
  Result<Clip> edit = modulate_split(split, control.value(), !o.no_foot_fix, o.clip);
  if (!edit) return edit.status();
  DECOUPLE_RETURN_IF_ERROR(write_clip_file(edit.value(), o.out, character_of(o.clip)));
  report_stream(o.out) << o.out << ": expressiveness " << (o.gain.find('=') == std::string::npos ? "x" : "by ") << o.gain
                       << (o.joints.empty() ? "" : " on " + o.joints) << '\n';
  return Status::success();
}

// One --expression of a mix: "clip.bvh" or "clip.bvh:WEIGHT".
struct WeightedPath {
  std::string path;
  double weight = 1.0;
  bool weighted = false;
};

Result<WeightedPath> parse_weighted_path(const std::string& text) {
  // The weight follows the last colon when what follows it is a number (a path may hold colons);
  // when the text is no file but the part before the colon is, what follows was meant as a weight.
  const auto colon = text.rfind(':');
  if (colon == std::string::npos) return WeightedPath{text, 1.0, false};
  const std::string tail = text.substr(colon + 1), head = text.substr(0, colon);
  char* end = nullptr;
  const double w = std::strtod(tail.c_str(), &end);
  const bool number = !tail.empty() && *end == '\0' && tail.find_first_not_of("0123456789.eE+-") == std::string::npos;
  if (number) return WeightedPath{head, w, true};
  std::error_code ec;
  if (!std::filesystem::exists(text, ec) && std::filesystem::is_regular_file(head, ec))
    return error_at("--expression", quoted(text) + ": the weight after ':' must be a number from 0 to 1, found " +
                                        (tail.empty() ? std::string("nothing") : quoted(tail)));
  return WeightedPath{text, 1.0, false};
}

struct MixOptions : ModelOptions {
  std::string mechanics, out, length = "trim", joints, gain;
  bool no_foot_fix = false;
  std::vector<std::string> expression;
  // Per expression clip: once for all of them, or once per --expression in order ("none": no
  // calibration, the mix's model, the mix's joint map).
  std::vector<std::string> expression_actor, expression_model, expression_joint_map;
};

// An option of the expression clips as one value per clip: `given` once serves every clip, once
// per --expression gives each its own in order; "none" is "" (the mix's own).
Result<std::vector<std::string>> per_expression(const std::vector<std::string>& given, std::size_t clips, const std::string& option) {
  if (given.size() > 1 && given.size() != clips)
    return error_at("mix", "give " + option + " once for every --expression clip or once for each of the " + std::to_string(clips) +
                               ", in order; got " + std::to_string(given.size()));
  std::vector<std::string> out(clips, given.empty() ? "" : given.front());
  if (given.size() == clips) out = given;
  for (std::string& v : out)
    if (v == "none") v.clear();
  return out;
}

// Per expression clip of a mix: its performer's calibration, the model and the joint map that
// split it ("" for the mix's own), from the --expression-* options (per_expression).
struct ExpressionPerformers {
  std::vector<std::string> actors, models, joint_maps;
};
Result<ExpressionPerformers> expression_performers(const MixOptions& o, std::size_t clips) {
  Result<std::vector<std::string>> actors = per_expression(o.expression_actor, clips, "--expression-actor");
  Result<std::vector<std::string>> models = per_expression(o.expression_model, clips, "--expression-model");
  Result<std::vector<std::string>> maps = per_expression(o.expression_joint_map, clips, "--expression-joint-map");
  for (const auto* r : {&actors, &models, &maps})
    if (!*r) return r->status().error();
  return ExpressionPerformers{std::move(actors).value(), std::move(models).value(), std::move(maps).value()};
}

// The expression clips of a mix split, each by its own model, joint map and performer's
// calibration where `performers` gives them, else by the mix's `m`.
Result<std::vector<ClipSplit>> split_expression_clips(const MixOptions& o, const Model& m, const ExpressionPerformers& performers,
                                                      std::vector<Clip> clips, const std::vector<std::string>& paths) {
  std::map<std::string, Decoupler> loaded;  // each model file once
  std::vector<ClipSplit> out;
  for (std::size_t i = 0; i < clips.size(); ++i) {
    const std::string& model_path = performers.models[i];
    if (!model_path.empty() && !loaded.count(model_path)) {
      Result<Decoupler> d = load_decoupler(model_path, o.precision);
      if (!d) return d.status().error();
      loaded.emplace(model_path, std::move(d).value());
    }
    const Decoupler& decoupler = model_path.empty() ? m.decoupler : loaded.at(model_path);
    const std::string& map_path = performers.joint_maps[i];
    Result<MapRequest> request = map_path.empty() ? Result<MapRequest>(m.request) : read_joint_map(map_path);
    if (!request) return request.status().error();
    Result<ClipSplit> split = split_clip_on(decoupler, request.value(), std::move(clips[i]), paths[i], o, performers.actors[i]);
    if (!split) return split.status().error();
    out.push_back(std::move(split).value());
  }
  return out;
}

Status run_mix(const MixOptions& o) {
  std::vector<WeightedPath> sources;
  for (const std::string& e : o.expression) {
    Result<WeightedPath> w = parse_weighted_path(e);
    if (!w) return w.status();
    sources.push_back(w.value());
  }
  const auto weighted = std::count_if(sources.begin(), sources.end(), [](const WeightedPath& w) { return w.weighted; });
  if (sources.size() > 1 && weighted != static_cast<long>(sources.size()))
    return error_at("mix", "with several --expression clips give each its weight, e.g. --expression a.bvh:0.7 --expression b.bvh:0.3");
  std::vector<double> weights;
  std::vector<std::string> names;
  for (const WeightedPath& w : sources) {
    weights.push_back(w.weight);
    names.push_back("--expression " + w.path);
  }
  Result<std::vector<double>> normalized = mix_weights(weights, names, "--expression");
  if (!normalized) return normalized.status();
  for (std::size_t i = 0; i < sources.size(); ++i) sources[i].weight = normalized.value()[i];
  Result<ExpressionPerformers> performers = expression_performers(o, sources.size());  // before any work
  if (!performers) return performers.status();

  Result<Model> m = load_model(o);
  if (!m) return m.status();
  Result<Clip> a = read_clip_file(o.mechanics, o.read);
  if (!a) return a.status();
  // Each expression clip at the mechanics clip's rate; with trim every clip is cut to the
  // shortest, with loop each expression loops to the mechanics clip's length.
  std::vector<Clip> read;
  for (const WeightedPath& w : sources) {
    Result<Clip> b = read_clip_file(w.path, o.read);
    if (!b) return b.status();
    read.push_back(std::move(b).value());
  }
  std::vector<const Clip*> others;
  std::vector<std::string> paths;
  for (std::size_t i = 0; i < read.size(); ++i) {
    others.push_back(&read[i]);
    paths.push_back(sources[i].path);
  }
  Result<std::vector<Clip>> timed = match_timing_all(a.value(), others, o.length == "loop", paths);
  if (!timed) return timed.status();
  const int frames = timed.value().front().num_frames;
  Result<ClipSplit> mechanics = split_clip_on(m.value(), std::move(timed.value()[0]), o.mechanics, o, o.actor);
  if (!mechanics) return mechanics.status();
  Result<std::vector<ClipSplit>> splits = split_expression_clips(
      o, m.value(), performers.value(),
      std::vector<Clip>(std::make_move_iterator(timed.value().begin() + 1), std::make_move_iterator(timed.value().end())), paths);
  if (!splits) return splits.status();
  std::vector<std::pair<const ClipSplit*, double>> weighted_splits;
  for (std::size_t i = 0; i < sources.size(); ++i) weighted_splits.emplace_back(&splits.value()[i], sources[i].weight);
  Result<JointControl> control = edit_control(mechanics.value(), o.joints, o.gain);
  if (!control) return control.status();
  Result<Clip> edit = mix_splits(mechanics.value(), weighted_splits, control.value(), !o.no_foot_fix, o.mechanics);
  if (!edit) return edit.status();
  DECOUPLE_RETURN_IF_ERROR(write_clip_file(edit.value(), o.out, character_of(o.mechanics)));
  std::string from;
  for (const WeightedPath& w : sources)
    from += (from.empty() ? "" : ", ") + w.path + (sources.size() > 1 ? " x" + number_text(w.weight) : "");
  report_stream(o.out) << o.out << ": " << frames << " frames, body mechanics of " << o.mechanics << ", expressiveness of " << from
                       << (o.joints.empty() ? "" : " on " + o.joints) << '\n';
  return Status::success();
}

// "T0:T1" seconds with 0 <= T0 <= T1.
bool parse_window(const std::string& text, double& start, double& end) {
  const auto colon = text.find(':');
  if (colon == std::string::npos) return false;
  char* e1 = nullptr;
  char* e2 = nullptr;
  const std::string a = text.substr(0, colon), b = text.substr(colon + 1);
  start = std::strtod(a.c_str(), &e1);
  end = std::strtod(b.c_str(), &e2);
  return !a.empty() && !b.empty() && *e1 == '\0' && *e2 == '\0' && std::isfinite(start) && std::isfinite(end) && start >= 0 && end >= start;
}

struct BlendOptions : ModelOptions {
  std::string a, b, out, mechanics_window, expression_window, actor_b, model_b, joint_map_b;
  bool naive = false, no_foot_fix = false;
};

Status run_blend(const BlendOptions& o) {
  BlendWindows w;
  w.naive = o.naive;
  if (!parse_window(o.mechanics_window, w.mechanics_start, w.mechanics_end))
    return error_at("blend", "--mechanics-window must be T0:T1 seconds with 0 <= T0 <= T1, got '" + o.mechanics_window + "'");
  if (o.naive && !o.expression_window.empty())
    return error_at("blend", "--naive blends whole poses over --mechanics-window alone; leave out --expression-window (or --naive)");
  if (!o.naive && !parse_window(o.expression_window, w.expression_start, w.expression_end))
    return error_at("blend", "--expression-window must be T2:T3 seconds with 0 <= T2 <= T3, got '" + o.expression_window + "'");
  Result<Model> m = load_model(o);
  if (!m) return m.status();
  Result<Clip> a = read_clip_file(o.a, o.read);
  if (!a) return a.status();
  Result<Clip> b = read_clip_file(o.b, o.read);
  if (!b) return b.status();
  // Both at A's rate and the shorter length; results go onto A's rig.
  Result<std::pair<Clip, Clip>> timed = match_timing(a.value(), b.value(), false, o.b);
  if (!timed) return timed.status();
  const int frames = timed.value().first.num_frames;
  // A window that opens after the last frame blends nothing: a mistake (frames for seconds?).
  DECOUPLE_RETURN_IF_ERROR(
      check_blend_windows(w, (frames - 1) * timed.value().first.frame_time, "--mechanics-window", "--expression-window"));
  Result<ClipSplit> sa = split_clip_on(m.value(), std::move(timed.value().first), o.a, o, o.actor);
  if (!sa) return sa.status();
  // B may be another person's, on another rig: its own model and joint map where given.
  std::optional<Decoupler> model_b;
  if (!o.model_b.empty()) {
    Result<Decoupler> d = load_decoupler(o.model_b, o.precision);
    if (!d) return d.status();
    model_b = std::move(d).value();
  }
  Result<MapRequest> request_b = o.joint_map_b.empty() ? Result<MapRequest>(m.value().request) : read_joint_map(o.joint_map_b);
  if (!request_b) return request_b.status();
  Result<ClipSplit> sb = split_clip_on(model_b ? *model_b : m.value().decoupler, request_b.value(), std::move(timed.value().second), o.b, o,
                                       o.actor_b.empty() ? o.actor : o.actor_b);
  if (!sb) return sb.status();
  Result<Clip> edit = blend_splits(sa.value(), sb.value(), w, !o.no_foot_fix, o.a);
  if (!edit) return edit.status();
  DECOUPLE_RETURN_IF_ERROR(write_clip_file(edit.value(), o.out, character_of(o.a)));
  report_stream(o.out) << o.out << ": " << frames << " frames, " << (o.naive ? "naive blend" : "asynchronous blend") << '\n';
  return Status::success();
}

void add_joint_selection_option(CLI::App* cmd, std::string& joints) {
  std::string parts;
  for (const std::string& p : body_part_names()) parts += (parts.empty() ? "" : ", ") + p;
  cmd->add_option("--joints", joints,
                  "Edit only these body parts and joints (comma-separated; " + parts +
                      ", or joint names); the others keep the input's pose. Default: every joint");
}

}  // namespace

void add_layer_commands(CLI::App& app, Reporter& reporter) {
  {
    auto o = std::make_shared<CheckOptions>();
    CLI::App* cmd = app.add_subcommand("check", "Load a model, rerun its embedded reference outputs, print its layout and sizes");
    cmd->add_option("model", o->model, "Model file (.dcm)")->required();
    add_precision_option(cmd, o->precision);
    cmd->callback(reporter.callback([o] { return run_check(*o); }));
  }
  {
    auto o = std::make_shared<MapOptions>();
    CLI::App* cmd =
        app.add_subcommand("map", "Show which joint of a clip's rig plays each joint of the model's skeleton, and how the rig is mapped");
    cmd->add_option("model", o->model, "Model file (.dcm)")->required();
    cmd->add_option("clip", o->clip, "Clip on any humanoid rig (BVH, or AMC with its ASF)")->required();
    add_clip_read_options(cmd, o->read);
    add_joint_map_option(cmd, o->joint_map);
    cmd->add_option("-o,--output", o->out, "Also write the clip mapped onto the model's skeleton (BVH)");
    cmd->add_option("--save-map", o->save_map,
                    "Also write the mapping as a joint map (YAML) holding every decision, for --joint-map: a stream then maps as "
                    "the offline split does");
    cmd->callback(reporter.callback([o] { return run_map(*o); }));
  }
  {
    auto o = std::make_shared<SplitOptions>();
    CLI::App* cmd = app.add_subcommand("split", "Split a clip into body mechanics (B') and expressiveness (E*) BVH files");
    add_model_options(cmd, *o);
    cmd->add_option("clip", o->clip, "Clip on the model's skeleton or any humanoid rig (BVH, AMC with its ASF, or glTF)")->required();
    cmd->add_option("--out", o->out,
                    "Output folder: mechanics.bvh, expression.bvh, network.bvh (or layers.glb), activity.csv (per joint), "
                    "expression.activity.csv (per frame and joint)")
        ->required();
    cmd->add_option("--format", o->format,
                    "bvh: a BVH file per layer; glb: layers.glb, the layers as animations named original, mechanics, expression, "
                    "network (and additive) of the input's rig, or of the input character with its meshes when it is glTF")
        ->check(CLI::IsMember({"bvh", "glb"}))
        ->capture_default_str();
    add_actor_option(cmd, o->actor);
    add_finger_posture_option(cmd, o->finger_posture);
    cmd->add_flag(
        "--render", o->render,
        "Also write split.png (original, body mechanics and expressiveness side by side) and activity.png (A per joint over time)");
    add_foot_fix_option(cmd, o->no_foot_fix);
    cmd->add_flag("--additive", o->additive,
                  "Also write expression.additive.bvh: the expressiveness as an additive layer on mechanics.bvh (per joint "
                  "D = B'^-1 O, applied as B' D: Blender's NLA Combine, three.js additive blending)");
    cmd->add_flag("--in-memory", o->in_memory,
                  "Hold the whole clip in memory. By default a BVH file on the model's skeleton is split in two streaming passes, "
                  "in memory that does not grow with its length (the same files); AMC files, other rigs and --render always "
                  "use the whole clip");
    cmd->callback(reporter.callback([o] { return run_split(*o); }));
  }
  {
    auto o = std::make_shared<ModulateOptions>();
    CLI::App* cmd = app.add_subcommand("modulate", "Scale a clip's expressiveness (E*^gain * B'), keeping its body mechanics");
    add_model_options(cmd, *o);
    cmd->add_option("clip", o->clip, "Clip on the model's skeleton or any humanoid rig (BVH, or AMC with its ASF)")->required();
    cmd->add_option("--gain", o->gain,
                    "Expressiveness scale, 0 to 4 (0.5 halves it, 1.5 exaggerates, 1 keeps the clip), or per body part and joint: "
                    "arms=1.5,head=0.5,*=1 (parts not named keep 1)")
        ->required();
    add_joint_selection_option(cmd, o->joints);
    add_actor_option(cmd, o->actor);
    add_finger_posture_option(cmd, o->finger_posture);
    add_foot_fix_option(cmd, o->no_foot_fix);
    cmd->add_option("-o,--output", o->out, "Output BVH")->required();
    cmd->callback(reporter.callback([o] { return run_modulate(*o); }));
  }
  {
    auto o = std::make_shared<MixOptions>();
    CLI::App* cmd =
        app.add_subcommand("mix", "Put the expressiveness of one clip (or a weighted blend of several) onto the body mechanics of another");
    add_model_options(cmd, *o);
    cmd->add_option("--mechanics", o->mechanics, "Clip giving the body mechanics (and the root, length and frame rate)")->required();
    cmd->add_option("--expression", o->expression,
                    "Clip giving the expressiveness (resampled to the mechanics' rate); repeat with weights summing to 1 to blend "
                    "several: --expression a.bvh:0.7 --expression b.bvh:0.3")
        ->required()
        ->take_all();
    cmd->add_option("--length", o->length, "trim: every clip cut to the shortest; loop: the expression loops to the mechanics' length")
        ->check(CLI::IsMember({"trim", "loop"}))
        ->capture_default_str();
    add_joint_selection_option(cmd, o->joints);
    cmd->add_option("--gain", o->gain, "Scale of the mixed-in expressiveness, 0 to 4, or per body part and joint: arms=1.5,head=0.5,*=1");
    add_actor_option(cmd, o->actor, "--actor", "the mechanics clip's performer");
    add_finger_posture_option(cmd, o->finger_posture);
    cmd->add_option("--expression-actor", o->expression_actor,
                    "Actor calibration of the expression clips' performer: once for every --expression clip, or once per "
                    "--expression in order (none: that clip uncalibrated)");
    cmd->add_option("--expression-model", o->expression_model,
                    "Model that splits the expression clips (a person's, decouple adapt; the same skeleton as MODEL): once for "
                    "all, or once per --expression in order (none: MODEL)");
    cmd->add_option("--expression-joint-map", o->expression_joint_map,
                    "Joint map of the expression clips' rig: once for all, or once per --expression in order (none: --joint-map)");
    add_foot_fix_option(cmd, o->no_foot_fix);
    cmd->add_option("-o,--output", o->out, "Output BVH")->required();
    cmd->callback(reporter.callback([o] { return run_mix(*o); }));
  }
  {
    auto o = std::make_shared<BlendOptions>();
    CLI::App* cmd = app.add_subcommand("blend", "Blend from clip A to clip B with separate transition windows for B' and E*");
    add_model_options(cmd, *o);
    cmd->add_option("a", o->a, "First clip")->required();
    cmd->add_option("b", o->b, "Second clip (resampled to A's rate; both cut to the shorter)")->required();
    cmd->add_option("--mechanics-window", o->mechanics_window, "T0:T1 seconds over which body mechanics goes from A to B")->required();
    cmd->add_option("--expression-window", o->expression_window, "T2:T3 seconds over which expressiveness goes from A to B");
    cmd->add_flag("--naive", o->naive, "The ordinary whole-pose blend over the mechanics window, to compare against");
    add_actor_option(cmd, o->actor, "--actor", "the performer of A (and of B unless --actor-b)");
    add_finger_posture_option(cmd, o->finger_posture);
    add_actor_option(cmd, o->actor_b, "--actor-b", "B's performer");
    cmd->add_option("--model-b", o->model_b, "Model that splits B (B's performer's, decouple adapt; the same skeleton as MODEL)");
    cmd->add_option("--joint-map-b", o->joint_map_b, "Joint map of B's rig (default: --joint-map)");
    add_foot_fix_option(cmd, o->no_foot_fix);
    cmd->add_option("-o,--output", o->out, "Output BVH")->required();
    cmd->callback(reporter.callback([o] { return run_blend(*o); }));
  }
}

}  // namespace decouple::cli
