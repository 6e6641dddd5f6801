#include "synth/corpus.h"

#include "core/file_io.h"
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

std::string fixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

}  // namespace

Status CorpusOptions::validate() const {
  if (neutral < 0 || neutral > 100000) return Error{"synth: error: --neutral must be 0 to 100000, got " + std::to_string(neutral)};
  if (expressive < 0 || expressive > 100000)
    return Error{"synth: error: --expressive must be 0 to 100000, got " + std::to_string(expressive)};
  if (neutral + expressive == 0) return Error{"synth: error: --neutral and --expressive are both 0: nothing to make"};
  if (!(seconds >= 1.0 && seconds <= 3600.0)) return Error{"synth: error: --seconds must be 1 to 3600, got " + fixed(seconds, 3)};
  if (!(fps >= 10.0 && fps <= 480.0)) return Error{"synth: error: --fps must be 10 to 480, got " + fixed(fps, 3)};
  if (actors < 1 || actors > 1000) return Error{"synth: error: --actors must be 1 to 1000, got " + std::to_string(actors)};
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
  c.program = c.expressive ? programs[rng.index(static_cast<int>(programs.size()))]
                           : programs[index % programs.size()];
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
    if (ec) return Error{dir + "/" + sub + ": error: cannot create folder (" + ec.message() + ")"};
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
      csv += std::to_string(f) + "," + std::to_string(c.mechanics.contact[2 * f]) + "," +
             std::to_string(c.mechanics.contact[2 * f + 1]) + "\n";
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
    manifest += file + "\t" + set + "\t" + std::to_string(c.actor) + "\t" + fixed(standing_height(s), 1) + "\t" +
                fixed(rest_pose_facts(s).height, 1) + "\t" + std::string(program_name(c.program)) + "\t" +
                c.params.describe() + "\t" + gestures + "\t" + joined_gesture_joints(c.gestures) + "\t" +
                std::to_string(c.original.num_frames) + "\t" + fixed(options.fps, 3) + "\t" + mechanics + "\t" +
                expression + "\t" + contacts + "\n";
  }
  return write_file_atomically(dir + "/MANIFEST.tsv", manifest);
}

}  // namespace decouple::synth
