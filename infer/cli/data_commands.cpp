// `decouple synth`, `features` and `dataset`: the synthetic corpus, a clip's dynamics features and
// an experiment's data sets.

#include "cli/commands.h"

#include "core/file_io.h"
#include "core/text.h"
#include "data/config_readers.h"
#include "data/experiment.h"
#include "motion/bvh.h"
#include "motion/joint_map.h"
#include "motion/resample.h"
#include "runtime/clip_split.h"
#include "synth/corpus.h"

#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>

namespace decouple::cli {
namespace {

struct SynthOptions {
  std::string out;
  synth::CorpusOptions corpus;
};

Status run_synth(const SynthOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  DECOUPLE_RETURN_IF_ERROR(synth::write_corpus(o.corpus, o.out));
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << o.out << ": " << o.corpus.neutral << " neutral + " << o.corpus.expressive << " expressive clips of "
            << fixed_text(o.corpus.seconds, 1) << " s at " << fixed_text(o.corpus.fps, 1) << " Hz, " << o.corpus.actors << " actors, in "
            << fixed_text(s, 2) << " s (see " << o.out << "/MANIFEST.tsv)\n";
  return Status::success();
}

// The experiment config (every section checked as decouple-train reads it, clips not needed)
// with --set overrides applied; without a config, the defaults with the overrides.
Result<ExperimentConfig> read_config(const std::string& config, const std::vector<std::string>& sets) {
  Result<ConfigMap> m = config.empty() ? ConfigMap::parse("{}", "--set") : ConfigMap::load_file(config, sets);
  if (!m) return Error{m.message()};
  if (config.empty())
    for (const std::string& s : sets) DECOUPLE_RETURN_IF_ERROR(m.value().apply_override(s));
  return read_experiment(m.value());
}

struct FeaturesOptions {
  std::string clip, csv, config, contacts;
  std::string model, joint_map;  ///< --model: the features that model's network sees, on any rig
  ClipFileOptions read;
  std::vector<std::string> sets;
  double fps = 0.0;
};

std::string features_csv(const ClipFeatures& x, const std::vector<std::string>& names, double frame_time) {
  std::string out = "frame,time_s";
  for (const std::string& n : names) out += "," + n;
  out += ",contact_raw.left,contact_raw.right\n";
  char buf[64];
  for (int i = 0; i < x.frames; ++i) {
    out += std::to_string(i);
    std::snprintf(buf, sizeof buf, ",%.6f", i * frame_time);
    out += buf;
    for (int d = 0; d < x.dimension; ++d) {
      std::snprintf(buf, sizeof buf, ",%.7g", x.values[static_cast<std::size_t>(i) * x.dimension + d]);
      out += buf;
    }
    out += "," + std::to_string(x.raw_contact[2 * i]) + "," + std::to_string(x.raw_contact[2 * i + 1]) + "\n";
  }
  return out;
}

// The features of the clip `o` names (at --fps), the settings they follow and the clip's frame
// time: the config's settings on the clip as it is, or with --model the clip mapped onto that
// model's skeleton and the model's own settings (what its network reads, model_input).
Status features_of(const FeaturesOptions& o, ClipFeatures& x, FeatureSettings& settings, double& frame_time) {
  Result<Clip> clip = read_clip_file(o.clip, o.read);
  if (!clip) return clip.status();
  if (o.fps > 0.0) {
    Result<Clip> r = resample(clip.value(), o.fps);
    if (!r) return located(o.clip, r.status());
    clip = std::move(r).value();
  }
  frame_time = clip.value().frame_time;
  if (!o.model.empty()) {
    Result<Decoupler> d = Decoupler::load(o.model);
    if (!d) return d.status();
    Result<MapRequest> request = read_joint_map(o.joint_map);
    if (!request) return request.status();
    Result<ModelInput> input = model_input(d.value(), clip.value(), request.value(), o.clip);
    if (!input) return input.status();
    x = std::move(input.value().features);
    settings = d.value().model().features;
    return Status::success();
  }
  if (!o.joint_map.empty()) return error_at("features", "--joint-map maps a clip onto a model's skeleton: give --model too");
  Result<ExperimentConfig> config = read_config(o.config, o.sets);
  if (!config) return config.status();
  settings = config.value().features;
  Result<ClipFeatures> f = extract_clip_features(clip.value(), settings);
  // The settings' joint names (CMU's by default) are read as they are: another rig lacks them.
  if (!f && f.message().find("is not in the skeleton") != std::string::npos)
    return located(o.clip, Error{f.message() + " (a clip on another rig: --model MODEL maps it onto that model's skeleton first)"});
  if (!f) return located(o.clip, f.status());
  x = std::move(f).value();
  return Status::success();
}

Status run_features(const FeaturesOptions& o) {
  ClipFeatures x;
  FeatureSettings settings;
  double frame_time = 0.0;
  DECOUPLE_RETURN_IF_ERROR(features_of(o, x, settings, frame_time));
  std::cout << o.clip << ": " << x.frames << " frames, " << x.dimension << " features, floor " << fixed_text(x.floor_height, 2)
            << ", actor height " << fixed_text(x.scale.height, 1) << ", hips height " << fixed_text(x.scale.hips_height, 1)
            << (o.model.empty() ? " (file units)\n" : " (the model's units: the clip mapped onto its skeleton)\n");
  if (const auto down = contact_fractions(x, settings)) {
    std::cout << "feet on the ground: left " << fixed_text(100.0 * (*down)[0], 1) << "%, right " << fixed_text(100.0 * (*down)[1], 1)
              << "% of frames\n";
    if (!o.contacts.empty()) {
      Result<std::string> planned = read_file(o.contacts);
      if (!planned) return planned.status();
      Result<ContactAgreement> score = score_contacts(x, settings, planned.value(), o.contacts);
      if (!score) return score.status();
      std::cout << "footstep accuracy against " << o.contacts << ": " << fixed_text(100.0 * score.value().agree / score.value().total, 2)
                << "% of " << score.value().total << " foot-frames\n";
    }
  }
  if (o.csv.empty()) return Status::success();
  DECOUPLE_RETURN_IF_ERROR(write_file_atomically(o.csv, features_csv(x, settings.names(), frame_time)));
  std::cout << "wrote " << o.csv << '\n';
  return Status::success();
}

struct DatasetOptions {
  std::string config;
  std::vector<std::string> sets;
  bool no_cache = false, verbose = false;
};

double peak_memory_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;  // Linux reports KiB
}

Status run_dataset(const DatasetOptions& o) {
  Result<ExperimentConfig> loaded = load_experiment(o.config, o.sets);
  if (!loaded) return loaded.status();
  const DataConfig& data = loaded.value().data;
  static bool verbose = false;
  verbose = o.verbose;
  auto log = [](const std::string& line) {
    if (verbose) std::cerr << "  " << line << '\n';
  };
  std::cout << "| set | clips | frames | train | test | pose dim | feature dim | frame rate | seconds | cache |\n"
               "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const SetSpec* spec : {&data.neutral, &data.unlabeled}) {
    const auto t0 = std::chrono::steady_clock::now();
    Result<PreparedSet> set = prepare_set(*spec, loaded.value().features, data.split, o.no_cache ? "" : data.cache_dir, log);
    if (!set) return set.status();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const PreparedSet& p = set.value();
    std::cout << "| " << p.name << " | " << p.clips.size() << " | " << p.frames << " | " << p.frames - p.test_frames() << " | "
              << p.test_frames() << " | " << p.pose_dim() << " | " << p.feature_dim() << " | " << fixed_text(spec->frame_rate, 1) << " | "
              << fixed_text(s, 2) << " | "
              << (o.no_cache     ? "off"
                  : p.from_cache ? "hit"
                                 : "written")
              << " |\n";
  }
  std::cout << "peak memory " << fixed_text(peak_memory_mib(), 1) << " MiB; split by " << enum_name(data.split.by) << ", "
            << fixed_text(100.0 * data.split.test_fraction, 0) << "% test, seed " << data.split.seed << '\n';
  return Status::success();
}

struct KeysOptions {
  std::vector<std::string> sections = {"data", "features", "network", "stages", "run"};
  std::string update;
};

Status run_keys(const KeysOptions& o) {
  if (!o.update.empty()) {
    Result<std::string> text = read_file(o.update);
    if (!text) return text.status();
    Result<std::string> updated = update_key_reference(text.value(), o.update);
    if (!updated) return updated.status();
    if (updated.value() == text.value()) {
      std::cout << o.update << ": the key reference is up to date\n";
      return Status::success();
    }
    DECOUPLE_RETURN_IF_ERROR(write_file_atomically(o.update, updated.value()));
    std::cout << o.update << ": key reference updated\n";
    return Status::success();
  }
  for (const std::string& section : o.sections) {
    const std::string table = experiment_reference(section);
    if (table.empty())
      return error_at("keys", "no config section " + decouple::quoted(section) + " (sections: data, features, network, stages, run)");
    std::cout << "## `" << section << ":`\n\n" << table << '\n';
  }
  return Status::success();
}

}  // namespace

void add_data_commands(CLI::App& app, Reporter& reporter) {
  {
    auto o = std::make_shared<KeysOptions>();
    CLI::App* cmd = app.add_subcommand("keys", "Print every experiment config key (meaning, values, default) as Markdown tables");
    cmd->add_option("sections", o->sections, "Sections to print (default: all)");
    cmd->add_option("--update", o->update, "Rewrite the '<!-- keys: SECTION -->' blocks of this file (configs/README.md) instead");
    cmd->callback(reporter.callback([o] { return run_keys(*o); }));
  }
  {
    auto o = std::make_shared<SynthOptions>();
    CLI::App* cmd = app.add_subcommand(
        "synth", "Write a synthetic corpus on the CMU skeleton: neutral and expressive clips, ground truth B and E, contacts");
    cmd->add_option("--out", o->out, "Output folder (created if missing; files written atomically)")->required();
    cmd->add_option("--seed", o->corpus.seed, "Random seed; the same seed and options give byte-identical files")
        ->capture_default_str()
        ->check(whole_number());
    cmd->add_option("--neutral", o->corpus.neutral, "Number of body-mechanics-only clips")->capture_default_str();
    cmd->add_option("--expressive", o->corpus.expressive, "Number of clips with gestures")->capture_default_str();
    cmd->add_option("--seconds", o->corpus.seconds, "Length of each clip in seconds")->capture_default_str();
    cmd->add_option("--fps", o->corpus.fps, "Frame rate in Hz")->capture_default_str();
    cmd->add_option("--actors", o->corpus.actors, "Number of distinct bodies (1.5 m to 1.95 m)")->capture_default_str();
    cmd->callback(reporter.callback([o] { return run_synth(*o); }));
  }
  {
    auto o = std::make_shared<FeaturesOptions>();
    CLI::App* cmd = app.add_subcommand("features", "Compute the dynamics features of a clip, frame by frame");
    cmd->add_option("clip", o->clip, "Clip file (BVH, AMC with its ASF, glTF or FBX)")->required();
    add_clip_read_options(cmd, o->read, false);
    cmd->add_option("--csv", o->csv, "Write every frame's features (and raw contact flags) to this CSV file");
    auto* config = cmd->add_option("--config", o->config, "Experiment config whose features: section to use (default settings otherwise)");
    auto* sets = cmd->add_option("--set", o->sets, "Override a config key, e.g. --set features.contact_speed=0.3");
    cmd->add_option("--model", o->model,
                    "Model file (.dcm): the features its network reads, with its settings, the clip on any humanoid rig mapped onto "
                    "its skeleton first as split maps it (file units are then the model's)")
        ->excludes(config)
        ->excludes(sets);
    add_joint_map_option(cmd, o->joint_map);
    cmd->add_option("--fps", o->fps, "Resample to this frame rate first (as a data set would)")->check(frame_rate());
    cmd->add_option("--contacts", o->contacts, "Planned contacts (frame,left,right CSV, as decouple synth writes) to score against");
    cmd->callback(reporter.callback([o] { return run_features(*o); }));
  }
  {
    auto o = std::make_shared<DatasetOptions>();
    CLI::App* cmd = app.add_subcommand(
        "dataset", "Prepare an experiment's data sets (poses, features, split, statistics) and report sizes, time and memory");
    cmd->add_option("config", o->config, "Experiment config (YAML)")->required();
    cmd->add_option("--set", o->sets, "Override a config key, e.g. --set data.split.by=frame");
    cmd->add_flag("--no-cache", o->no_cache, "Ignore and do not write the cache of prepared arrays");
    cmd->add_flag("-v,--verbose", o->verbose, "Print each clip as it is loaded");
    cmd->callback(reporter.callback([o] { return run_dataset(*o); }));
  }
}

}  // namespace decouple::cli
