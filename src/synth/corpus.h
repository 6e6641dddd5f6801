#pragma once
// The synthetic corpus: actors, clips and their ground truth, written as BVH with a manifest.
//
// Layout of a corpus folder:
//   MANIFEST.tsv                  one row per clip (columns documented in src/synth/README.md)
//   neutral/NAME.bvh              body mechanics only (B_true == O, E_true == identity)
//   expressive/NAME.bvh           O = E_true * B_true
//   truth/NAME.mechanics.bvh      B_true of an expressive clip
//   truth/NAME.expression.bvh     E_true of an expressive clip: rotations on the rest pose, root of O
//   contacts/NAME.csv             planned foot contacts per frame (frame,left,right), every clip
// All on the CMU skeleton layout (src/synth/actor.h), centimetres, Y up.

#include "core/result.h"
#include "core/settings.h"
#include "synth/actor.h"
#include "synth/body_mechanics.h"
#include "synth/gestures.h"

#include <cstdint>
#include <string>
#include <vector>

namespace decouple::synth {

struct CorpusOptions {
  std::uint64_t seed = 1;
  int neutral = 40;       ///< clips of body mechanics only
  int expressive = 20;    ///< clips with gestures layered over body mechanics
  double seconds = 10.0;  ///< length of each clip
  double fps = 60.0;      ///< frame rate
  int actors = 8;         ///< distinct bodies, 1.5 m to 1.95 m tall; clips cycle through them

  /// The settings table (a config's `synthetic:` section, the synth command's options).
  void visit(SettingsVisitor& v);
  /// Checks ranges; the message names the command-line option ("synth: error: --fps: ...").
  Status validate() const;
};

/// One generated clip with everything known about it.
struct CorpusClip {
  std::string name;  ///< e.g. "synth_007_turn" or "synth_041_walk_wave"
  bool expressive = false;
  int actor = 0;
  ActorShape shape;
  MechanicsProgram program = MechanicsProgram::Walk;
  Params params;
  std::vector<GestureEvent> gestures;  ///< empty for neutral clips
  MechanicsClip mechanics;             ///< B_true and planned contacts
  Clip original;                       ///< O (== B_true for neutral clips)
  Clip expression;                     ///< E_true on the rest pose with O's root (identity for neutral)
};

/// The actors of a corpus (deterministic in seed and count).
std::vector<ActorShape> make_actors(std::uint64_t seed, int count);

/// Clip `index` of the corpus: indices [0, neutral) are neutral, then expressive ones. Each clip
/// has its own random stream, so a clip does not change when others are added.
CorpusClip make_corpus_clip(const CorpusOptions& options, int index);

/// Writes the whole corpus into `dir` (created if missing). Every file is written atomically.
/// Same options give byte-identical files.
Status write_corpus(const CorpusOptions& options, const std::string& dir);

/// One row of a corpus folder's MANIFEST.tsv: the paths are relative to the folder.
struct CorpusEntry {
  std::string file;  ///< "expressive/synth_041_walk_wave.bvh"
  bool expressive = false;
  std::string program;     ///< walk, turn, run, ...
  std::string mechanics;   ///< truth/NAME.mechanics.bvh (B_true), "" for neutral clips
  std::string expression;  ///< truth/NAME.expression.bvh (E_true), "" for neutral clips
  std::string contacts;    ///< contacts/NAME.csv
};

/// Reads `dir`/MANIFEST.tsv as write_corpus wrote it; a missing column is an error naming it.
Result<std::vector<CorpusEntry>> read_corpus_manifest(const std::string& dir);

}  // namespace decouple::synth
