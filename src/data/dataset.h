#pragma once
// Data sets: clips -> pose vectors and dynamics features, ready for training.
//
// Two sets, as the paper: `neutral` (dynamics features -> poses, for the correlation network and
// fine-tuning) and `unlabeled` (poses, for the autoencoder). Each lists BVH globs or names the
// synthetic corpus, and has its own frame rate. Prepared arrays are cached on disk keyed by a hash
// of the clips' bytes, every setting and the code that prepares them (src/CMakeLists.txt hashes the
// readers, features and corpus sources at build time), so a second run skips parsing and a stale cache is never
// used. The 70/30 split and the normalisation statistics (training part only) are computed after
// loading, so changing the split does not invalidate the cache.

#include "core/settings.h"
#include "features/clip_features.h"
#include "synth/corpus.h"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace decouple {

/// Which clips of the synthetic corpus a set takes.
enum class Take { kNeutral, kExpressive, kAll };
/// Whether a set drops a clip's first frame when it is a T-pose: "auto" (when it is one), "true"
/// (always), "false" (never).
enum class TrimTpose { kAuto, kAlways, kNever };
/// How the test part is cut: whole clips ("clip"), random frames ("frame", the paper's way) or
/// whole subjects ("subject": every clip of an actor, CMU's SS of SS_TT, on one side).
enum class SplitBy { kClip, kFrame, kSubject };
/// How the validation part (early stopping's) is cut from the training part: as the test part
/// was ("test"), or by clip, frame or subject whatever the test part's cut.
enum class ValidationBy { kTest, kClip, kFrame, kSubject };
template <>
const std::vector<const char*>& enum_names<Take>();
template <>
const std::vector<const char*>& enum_names<TrimTpose>();
template <>
const std::vector<const char*>& enum_names<SplitBy>();
template <>
const std::vector<const char*>& enum_names<ValidationBy>();

/// A set's `synthetic:` section: the corpus generated in memory.
struct SyntheticSource {
  synth::CorpusOptions options;
  Take take = Take::kNeutral;

  void visit(SettingsVisitor& v);
};

/// One data set (`data.neutral`, `data.unlabeled`).
struct SetSpec {
  std::string name;  ///< "neutral" or "unlabeled"
  /// Clip globs as a config lists them; resolve_data_config resolves them into sorted
  /// paths without duplicates.
  std::vector<std::string> files;
  std::optional<SyntheticSource> synthetic;  ///< instead of (or besides) files
  double frame_rate = 60.0;                  ///< Hz; clips at another rate are resampled
  TrimTpose trim_tpose = TrimTpose::kAuto;
  double amc_frame_rate = 120.0;  ///< Hz of .amc clips (AMC files carry none; CMU captured at 120)
  std::string asf;                ///< ASF of every .amc clip; "" = each clip's own (asf_beside)
  /// Also each clip's mirror image (motion/mirror.h), as "SOURCE#mirrored": it goes with its clip
  /// to the same side of every split but a split by frames.
  bool mirror = false;
  /// Also `proportion_copies` copies of each clip (and mirror image) on bodies with other segment
  /// lengths (motion/proportions.h): every bone scaled by a factor drawn from [1 - spread,
  /// 1 + spread], a bone and its mirror partner alike, as "SOURCE#proportionsK"; on the clip's side.
  std::int64_t proportion_copies = 0;
  double proportion_spread = 0.15;
  /// With tempo_change f > 0, also two copies of each clip (and mirror image) played at other
  /// speeds, 1 / (1 + f) and 1 + f times the captured one, as "SOURCE#slower" and "SOURCE#faster":
  /// the same poses at other hips' velocities and step rates, so the network meets the speeds
  /// people other than the ones captured walk and run at (Bandai's dash, 3.08 actor heights a
  /// second, is faster than any CMU clip). On the clip's side of every split. Over five draws of
  /// experiments/generalisation's folds 0.25 is a wash, so the shipped recipe leaves it off.
  double tempo_change = 0.0;

  void visit(SettingsVisitor& v);
};

struct SplitSpec {
  double test_fraction = 0.3;
  SplitBy by = SplitBy::kClip;
  std::uint64_t seed = 1;
  /// Cross-validation: with folds >= 2 the units (clips, frames or subjects) are dealt into `folds`
  /// folds and fold `fold` is the test part (test_fraction unused). Clips and frames are shuffled
  /// by the seed and dealt in turn; a subject's fold is drawn from its name and the seed, so every
  /// set holds the same subjects out (folds may then differ in size).
  std::int64_t folds = 0, fold = 0;
  /// With by: subject, when not empty: exactly these subjects (clip_subject) are the test part,
  /// whatever folds and test_fraction say (`decouple-train cv` deals its folds this way).
  std::vector<std::string> test_subjects = {};
  /// How early stopping's validation part is cut (train/data_parts.h); validation() resolves it.
  ValidationBy validation_by = ValidationBy::kTest;

  void visit(SettingsVisitor& v);
  /// The cut of the validation part: `by` when validation_by is kTest, else validation_by's own.
  SplitBy validation() const;
};

/// The `data:` section.
struct DataConfig {
  std::string root;                      ///< folder relative globs start from; "" = the config file's folder
  std::string cache_dir = "runs/cache";  ///< "" disables the cache
  SplitSpec split;
  bool balance_subjects = false;  ///< every person's training frames weigh alike in the losses (train/data_parts.h)
  SetSpec neutral = named_set("neutral", 60.0), unlabeled = named_set("unlabeled", 30.0);

  void visit(SettingsVisitor& v);
  /// A set with the paper's defaults: 60 Hz for the neutral set, 30 Hz for the unlabeled one.
  static SetSpec named_set(const std::string& name, double frame_rate);
};

/// Per-dimension mean and standard deviation (dimensions with std < 1e-6 get std 1).
struct Normalization {
  std::vector<float> mean, stddev;
};

struct PreparedSet {
  std::string name;
  Skeleton skeleton;                       ///< the set's skeleton, with its first clip's rest pose
  std::vector<std::string> joint_names;    ///< pose layout: joints in order (4 values each, w x y z)
  std::vector<std::string> pose_names;     ///< "LeftUpLeg.w", ...
  std::vector<std::string> feature_names;  ///< FeatureSettings::names()
  int frames = 0;
  std::vector<float> poses;     ///< [frames * pose_names.size()]
  std::vector<float> features;  ///< [frames * feature_names.size()]
  struct ClipEntry {
    std::string source;  ///< path, or "synthetic:NAME"
    int first_frame = 0, frames = 0;
    double frame_rate = 0.0, actor_height = 0.0, floor_height = 0.0;
  };
  std::vector<ClipEntry> clips;
  std::vector<std::uint8_t> is_test;        ///< [frames] 1 for the test part
  Normalization pose_stats, feature_stats;  ///< on the training part only
  bool from_cache = false;
  std::uint64_t key = 0;  ///< the cache key

  int pose_dim() const { return static_cast<int>(pose_names.size()); }
  int feature_dim() const { return static_cast<int>(feature_names.size()); }
  int test_frames() const;
};

/// Roughly how many bytes preparing `spec` holds at its peak (clips loaded, rows built, cache
/// encoded), from its synthetic counts and its files' sizes; prepare_set refuses a set that would
/// not fit in the machine's available memory with this estimate in the message.
double estimate_set_bytes(const SetSpec& spec);

/// Loads (or takes from the cache) one set, then splits it and computes its statistics. Errors
/// name the clip that failed. `log` (may be null) receives one line per clip loaded.
Result<PreparedSet> prepare_set(const SetSpec& spec, const FeatureSettings& features, const SplitSpec& split, const std::string& cache_dir,
                                void (*log)(const std::string&) = nullptr);

/// The subject of a clip for `by: subject`: for an AMC clip its ASF's name (asf_beside: "02" for
/// asf-amc/02/02_01.amc, "HDM_bd" for HDM05's HDM_bd_..._120.amc), else its file name up to the
/// first '_' ("02" for neutral/02_01.bvh; the whole name when it has none).
std::string clip_subject(const std::string& source);

/// The clip file a set's clip comes from: `source` up to a '#' ("x.bvh#mirrored" -> "x.bvh").
std::string clip_file(const std::string& source);

/// Marks the test part of `set` (deterministic in split.seed) and recomputes its statistics.
void split_and_normalize(PreparedSet& set, const SplitSpec& split);

}  // namespace decouple
