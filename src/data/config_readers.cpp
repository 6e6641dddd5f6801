#include "data/config_readers.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <glob.h>

namespace decouple {

template <>
const std::vector<const char*>& enum_names<Take>() {
  static const std::vector<const char*> names = {"neutral", "expressive", "all"};
  return names;
}
template <>
const std::vector<const char*>& enum_names<TrimTpose>() {
  static const std::vector<const char*> names = {"auto", "true", "false"};
  return names;
}
template <>
const std::vector<const char*>& enum_names<SplitBy>() {
  static const std::vector<const char*> names = {"clip", "frame", "subject"};
  return names;
}
template <>
const std::vector<const char*>& enum_names<ValidationBy>() {
  static const std::vector<const char*> names = {"test", "clip", "frame", "subject"};
  return names;
}

SplitBy SplitSpec::validation() const {
  switch (validation_by) {
    case ValidationBy::kClip:
      return SplitBy::kClip;
    case ValidationBy::kFrame:
      return SplitBy::kFrame;
    case ValidationBy::kSubject:
      return SplitBy::kSubject;
    case ValidationBy::kTest:
      break;
  }
  return by;
}

void SyntheticSource::visit(SettingsVisitor& v) {
  options.visit(v);
  v.choice("take", take, "which clips of the corpus the set uses (default: neutral for the neutral set, all otherwise)");
}

void SetSpec::visit(SettingsVisitor& v) {
  v.text_list("clips", files,
              "clip files (BVH, or AMC with its ASF beside it): a glob or a list of globs (relative to data.root); all clips of a set "
              "must share one skeleton hierarchy");
  v.optional_section("synthetic", synthetic, SyntheticSource{{}, name == "neutral" ? Take::kNeutral : Take::kAll},
                     "instead of (or besides) clips: the synthetic corpus, generated in memory (src/synth/README.md)");
  v.number("frame_rate", frame_rate, Range::closed(1, 1000), "Hz",
           "clips at another rate are resampled to this (default: 60 for the neutral set, 30 for the unlabeled one, as the paper)");
  v.number("amc_frame_rate", amc_frame_rate, Range::closed(1, 1000), "Hz",
           "frame rate of .amc clips (CMU's ASF/AMC, the skeleton SS.asf beside SS_TT.amc), which carry none; CMU captured at 120");
  v.text("asf", asf,
         "ASF skeleton of every .amc clip of the set (relative to data.root); \"\": each clip's own, found beside it (the longest "
         "leading part of its name before a '_': SS.asf for CMU's SS_TT.amc, HDM_bd.asf for HDM05's HDM_bd_..._120.amc, else the "
         "folder's only .asf)");
  v.flag("mirror", mirror,
         "also each clip's mirror image (left and right swapped, reflected through the body's side plane), named SOURCE#mirrored; "
         "it goes with its clip to the same side of every split (but by: frame)");
  v.whole("proportion_copies", proportion_copies, Range::closed(0, 8),
          "also this many copies of each clip (and mirror image) on bodies with other segment lengths, named SOURCE#proportionsK, on "
          "their clip's side of every split: the motion's angles on another body, its features computed there");
  v.number("proportion_spread", proportion_spread, Range::closed(0, 0.5), "",
           "with proportion_copies: each bone's length is scaled by a factor drawn from [1 - spread, 1 + spread] (a bone and its "
           "left/right partner alike), the root's path by the legs' ratio");
  v.number("tempo_change", tempo_change, Range::closed(0, 1), "",
           "above 0: also two copies of each clip (and mirror image) played 1 / (1 + tempo_change) and 1 + tempo_change times as "
           "fast, named SOURCE#slower and SOURCE#faster, on their clip's side of every split: the same poses at other speeds");
  v.choice("trim_tpose", trim_tpose,
           "drop the first frame when it is a T-pose (all joints but the root within 2 degrees of rest, as some CMU conversions add); "
           "true always drops it, false never");
}

void SplitSpec::visit(SettingsVisitor& v) {
  v.number("test_fraction", test_fraction, Range::closed(0, 0.9), "", "share held out for testing");
  v.choice("by", by,
           "clip: whole clips go to the test part (no frame of a test clip is seen in training); frame: random frames (the paper's way); "
           "subject: whole subjects (a clip's subject: its ASF's name for an AMC clip, HDM05's HDM_bd; else its file name up to the first "
           "'_', CMU's SS of SS_TT)");
  v.whole("seed", seed, Range::closed(0, 2147483647), "seed of the split's shuffle");
  v.whole("folds", folds, Range::closed(0, 100), "cross-validation: 0 for one split by test_fraction, else the number of folds");
  v.whole("fold", fold, Range::closed(0, 99), "with folds: which fold is the test part (0 to folds - 1)");
  v.text_list("test_subjects", test_subjects,
              "with by: subject: exactly these subjects are the test part (folds and test_fraction unused); empty: drawn from "
              "each subject's name and the seed");
  v.choice("validation_by", validation_by,
           "how the stages' validation part (early stopping) is cut from the training part: test (as the test part is), clip, "
           "frame or subject (whole people: stopping judges people the stage does not train on, as a model shipped to new "
           "people meets them)");
}

void DataConfig::visit(SettingsVisitor& v) {
  v.text("root", root,
         "folder that relative clip globs start from (\"\": the config file's folder); ${VAR} and ${VAR:-fallback} expand from the "
         "environment; a relative root is relative to the config file's folder");
  v.text("cache_dir", cache_dir,
         "where prepared arrays are cached (keyed by a hash of every clip's bytes, every setting and the source code that prepares them; a "
         "stale entry is never used), "
         "relative to the working folder; \"\" turns the cache off");
  v.section("split", split, "how the test part is held out");
  v.flag("balance_subjects", balance_subjects,
         "weigh every person's training frames alike in every stage's loss (a frame's weight: the training frames over the people "
         "times that person's frames), so a person with many clips does not outweigh the others");
  v.section("neutral", neutral, "the neutral set: dynamics features -> poses, for the correlation network and fine-tuning");
  v.section("unlabeled", unlabeled, "the unlabeled set: poses, for the autoencoder");
}

SetSpec DataConfig::named_set(const std::string& name, double frame_rate) {
  SetSpec s;
  s.name = name;
  s.frame_rate = frame_rate;
  return s;
}

namespace {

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

// The set's globs resolved into files; errors name the set's `clips` key and line.
Status resolve_clips(ConfigMap set_map, SetSpec& spec, const std::string& root) {
  std::vector<std::string> files;
  for (const std::string& pattern : spec.files) {
    std::string bad, why;
    const std::vector<std::string> found = glob_files(expand_variables(pattern), root, bad, why);
    if (!bad.empty()) return set_map.error_at("clips", "'" + pattern + "' matches '" + bad + "', which is " + why);
    if (found.empty())
      return set_map.error_at("clips", "'" + pattern + "' matches no file" + (root.empty() ? "" : " (relative to " + root + ")"));
    files.insert(files.end(), found.begin(), found.end());
  }
  std::sort(files.begin(), files.end());
  files.erase(std::unique(files.begin(), files.end()), files.end());
  spec.files = files;
  if (spec.files.empty() && !spec.synthetic) return set_map.error_at("clips", "the set has no clips: give clips (globs) or synthetic");
  if (!spec.asf.empty()) {
    std::filesystem::path asf = expand_variables(spec.asf);
    if (asf.is_relative() && !root.empty()) asf = std::filesystem::path(root) / asf;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(asf, ec)) return set_map.error_at("asf", "'" + asf.string() + "' is not a file");
    spec.asf = asf.lexically_normal().string();
  }
  return Status::success();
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

Status resolve_data_config(ConfigMap data, DataConfig& c) {
  const std::filesystem::path folder = std::filesystem::path(data.source()).parent_path();
  std::string root = c.root.empty() ? folder.string() : expand_variables(c.root);
  // A relative root is relative to the config file's folder, not to where the command runs.
  if (!c.root.empty() && std::filesystem::path(root).is_relative()) root = (folder / root).string();
  root = std::filesystem::path(root).lexically_normal().string();
  c.cache_dir = expand_variables(c.cache_dir);
  DECOUPLE_RETURN_IF_ERROR(resolve_clips(data.map("neutral"), c.neutral, root));
  DECOUPLE_RETURN_IF_ERROR(resolve_clips(data.map("unlabeled"), c.unlabeled, root));
  c.root = root;
  return Status::success();
}

}  // namespace decouple
