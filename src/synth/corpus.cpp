#include "synth/corpus.h"

#include "core/file_io.h"
#include "core/text.h"
#include "core/tsv.h"
#include "motion/bvh.h"
#include "motion/rest_pose.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <system_error>

namespace decouple::synth {
namespace {

// Mixes seed and a stream number into an independent 64-bit seed (SplitMix64 finaliser).
std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t stream) {
  Rng r(seed ^ (0x9E3779B97F4A7C15ull * (stream + 1)));
  return r.next_u64();
}

std::string joined_gesture_joints(const std::vector<GestureEvent>& gestures) {
  std::vector<std::string> all;
  for (const GestureEvent& g : gestures)
    for (const std::string& j : gesture_joints(g)) all.push_back(j);
  std::sort(all.begin(), all.end());
  all.erase(std::unique(all.begin(), all.end()), all.end());
  std::string out;
  for (const std::string& j : all) out += (out.empty() ? "" : ",") + j;
  return out.empty() ? "-" : out;
}

}  // namespace

void CorpusOptions::visit(SettingsVisitor& v) {
  v.whole("seed", seed, Range::closed(0, 2147483647), "generator seed; the same seed and options give byte-identical clips");
  v.whole("neutral", neutral, Range::closed(0, 100000), "number of clips of body mechanics only");
  v.whole("expressive", expressive, Range::closed(0, 100000), "number of clips with gestures layered over body mechanics");
  v.number("seconds", seconds, Range::closed(1, 3600), "s", "length of each clip");
  v.number("fps", fps, Range::closed(10, 480), "Hz", "generated frame rate");
  v.whole("actors", actors, Range::closed(1, 1000), "distinct bodies, 1.5 to 1.95 m tall; clips cycle through them");
}

Status CorpusOptions::validate() const {
  DECOUPLE_RETURN_IF_ERROR(located("synth", validate_settings(*this, "--")));
  if (neutral + expressive == 0) return error_at("synth", "--neutral and --expressive are both 0: nothing to make");
  return Status::success();
}

std::vector<ActorShape> make_actors(std::uint64_t seed, int count) {
  Rng rng(stream_seed(seed, 0xAC7095));
  std::vector<ActorShape> actors;
  for (int a = 0; a < count; ++a) {
    ActorShape s;
    // Spread statures evenly over 1.5 to 1.95 m (jittered), so every corpus spans the range.
    s.stature_cm = 150.0 + 45.0 * (count == 1 ? 0.5 : (a + rng.uniform(0.0, 1.0)) / count);
    s.leg_scale = rng.uniform(0.95, 1.05);
    s.arm_scale = rng.uniform(0.95, 1.05);
    s.torso_scale = rng.uniform(0.96, 1.04);
    s.width_scale = rng.uniform(0.92, 1.08);
    actors.push_back(s);
  }
  return actors;
}

CorpusClip make_corpus_clip(const CorpusOptions& options, int index) {
  Rng rng(stream_seed(options.seed, static_cast<std::uint64_t>(index) + 1));
  CorpusClip c;
  c.expressive = index >= options.neutral;
  c.actor = index % options.actors;
  c.shape = make_actors(options.seed, options.actors)[c.actor];
  const auto& programs = all_mechanics_programs();
  // Neutral clips cycle through every program; expressive ones draw theirs.
  c.program = c.expressive ? programs[rng.index(static_cast<int>(programs.size()))] : programs[index % programs.size()];
  c.params = random_params(c.program, rng);
  c.params.set("start_x_cm", rng.uniform(-150.0, 150.0));
  c.params.set("start_z_cm", rng.uniform(-150.0, 150.0));
  const Skeleton skeleton = make_cmu_skeleton(c.shape);
  c.mechanics = generate_mechanics(skeleton, c.program, c.params, options.seconds, options.fps, rng);
  char prefix[32];
  std::snprintf(prefix, sizeof prefix, "synth_%03d_", index);
  c.name = prefix + std::string(program_name(c.program));

  c.original = c.mechanics.clip;
  c.expression = Clip::make(skeleton, c.original.num_frames, c.original.frame_time);
  for (int f = 0; f < c.original.num_frames; ++f) {
    c.expression.rotation(f, 0) = c.original.rotation(f, 0);
    c.expression.set_local_translation(f, 0, c.original.root_position(f));
  }
  if (!c.expressive) return c;

  c.gestures = random_gestures(options.seconds, rng);
  c.name += "_" + std::string(gesture_name(c.gestures.front().kind));
  const std::vector<Quat> e = expressive_layer(c.mechanics.clip, c.gestures);
  const int joints = skeleton.size();
  for (int f = 0; f < c.original.num_frames; ++f)
    for (int j = 1; j < joints; ++j) {
      const Quat& ej = e[static_cast<std::size_t>(f) * joints + j];
      c.expression.rotation(f, j) = ej;
      c.original.rotation(f, j) = (ej * c.mechanics.clip.rotation(f, j)).normalized();
    }
  return c;
}

Status write_corpus(const CorpusOptions& options, const std::string& dir) {
  DECOUPLE_RETURN_IF_ERROR(options.validate());
  std::error_code ec;
  for (const char* sub : {"neutral", "expressive", "truth", "contacts"}) {
    std::filesystem::create_directories(std::filesystem::path(dir) / sub, ec);
    if (ec) return error_at(dir + "/" + sub, "cannot create folder (" + ec.message() + ")");
  }
  std::string manifest =
      "file\tset\tactor\theight_cm\trest_height_cm\tprogram\tparams\tgestures\tgesture_joints\tframes\tfps\t"
      "mechanics\texpression\tcontacts\n";
  const int total = options.neutral + options.expressive;
  for (int i = 0; i < total; ++i) {
    const CorpusClip c = make_corpus_clip(options, i);
    const std::string set = c.expressive ? "expressive" : "neutral";
    const std::string file = set + "/" + c.name + ".bvh";
    const std::string contacts = "contacts/" + c.name + ".csv";
    DECOUPLE_RETURN_IF_ERROR(write_bvh(c.original, dir + "/" + file));
    std::string csv = "frame,left,right\n";
    for (int f = 0; f < c.mechanics.clip.num_frames; ++f)
      csv += std::to_string(f) + "," + std::to_string(c.mechanics.contact[2 * f]) + "," + std::to_string(c.mechanics.contact[2 * f + 1]) +
             "\n";
    DECOUPLE_RETURN_IF_ERROR(write_file_atomically(dir + "/" + contacts, csv));
    std::string mechanics = "-", expression = "-", gestures = "-";
    if (c.expressive) {
      mechanics = "truth/" + c.name + ".mechanics.bvh";
      expression = "truth/" + c.name + ".expression.bvh";
      DECOUPLE_RETURN_IF_ERROR(write_bvh(c.mechanics.clip, dir + "/" + mechanics));
      DECOUPLE_RETURN_IF_ERROR(write_bvh(c.expression, dir + "/" + expression));
      gestures.clear();
      for (const GestureEvent& g : c.gestures) gestures += (gestures.empty() ? "" : ",") + g.describe();
    }
    const Skeleton& s = c.original.skeleton;
    manifest += file + "\t" + set + "\t" + std::to_string(c.actor) + "\t" + fixed_text(standing_height(s), 1) + "\t" +
                fixed_text(rest_pose_facts(s).height, 1) + "\t" + std::string(program_name(c.program)) + "\t" + c.params.describe() + "\t" +
                gestures + "\t" + joined_gesture_joints(c.gestures) + "\t" + std::to_string(c.original.num_frames) + "\t" +
                fixed_text(options.fps, 3) + "\t" + mechanics + "\t" + expression + "\t" + contacts + "\n";
  }
  return write_file_atomically(dir + "/MANIFEST.tsv", manifest);
}

Result<std::vector<CorpusEntry>> read_corpus_manifest(const std::string& dir) {
  const std::string path = dir + "/MANIFEST.tsv";
  Result<TsvTable> t = read_tsv(path);
  if (!t) return Error{t.message()};
  const TsvTable& table = t.value();
  for (const char* column : {"file", "set", "program", "mechanics", "expression", "contacts"})
    if (table.column(column) < 0) return error_at(path, std::string("no '") + column + "' column: not a corpus manifest");
  std::vector<CorpusEntry> entries;
  for (std::size_t r = 0; r < table.rows.size(); ++r) {
    auto path_or_empty = [&](const char* column) { return table.cell(r, column) == "-" ? std::string() : table.cell(r, column); };
    entries.push_back({table.cell(r, "file"), table.cell(r, "set") == "expressive", table.cell(r, "program"), path_or_empty("mechanics"),
                       path_or_empty("expression"), table.cell(r, "contacts")});
  }
  return entries;
}

}  // namespace decouple::synth
