#include "data/dataset.h"

#include "prepare_source_hash.h"  // generated: DECOUPLE_PREPARE_SOURCE_HASH

#include "core/bytes.h"
#include "core/file_io.h"
#include "core/machine.h"
#include "core/text.h"
#include "motion/asf_amc.h"
#include "motion/bvh.h"
#include "motion/mirror.h"
#include "motion/proportions.h"
#include "motion/resample.h"
#include "synth/rng.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <numeric>

namespace decouple {
namespace {

// Version 3: the set's skeleton carries its rest pose (OFFSETs, channels, End Sites) for the model file.
constexpr char kCacheMagic[8] = {'D', 'C', 'P', 'R', 'E', 'P', 0, 3};

// ---- cache file: a flat little-endian record, read back with every size checked -----------------
class Writer {
 public:
  template <class T>
  void pod(const T& v) {
    put_bytes(out, v);
  }
  void text(const std::string& s) {
    pod(static_cast<std::uint32_t>(s.size()));
    out += s;
  }
  void floats(const std::vector<float>& v) {
    pod(static_cast<std::uint64_t>(v.size()));
    out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(float));
  }
  std::string out;
};

// The cache record's strings and arrays on top of the checked byte reader.
class Reader {
 public:
  explicit Reader(const std::string& data) : in_(data) {}
  template <class T>
  bool pod(T& v) {
    return in_.get(v);
  }
  bool text(std::string& s) {
    std::uint32_t n;
    std::string_view bytes;
    if (!pod(n) || n > (1u << 20) || !in_.bytes(n, bytes)) return false;
    s.assign(bytes);
    return true;
  }
  bool floats(std::vector<float>& v, std::uint64_t expected) {
    std::uint64_t n;
    std::string_view bytes;
    if (!pod(n) || n != expected || in_.left() / sizeof(float) < n || !in_.bytes(n * sizeof(float), bytes)) return false;
    v.resize(n);
    std::memcpy(v.data(), bytes.data(), bytes.size());
    return true;
  }
  bool at_end() const { return in_.left() == 0; }

 private:
  ByteReader in_;
};

std::string encode(const PreparedSet& s) {
  Writer w;
  w.out.append(kCacheMagic, sizeof kCacheMagic);
  w.pod(s.key);
  w.pod(static_cast<std::int32_t>(s.frames));
  w.pod(static_cast<std::uint32_t>(s.skeleton.joints.size()));
  for (const Joint& j : s.skeleton.joints) {
    w.text(j.name);
    w.pod(static_cast<std::int32_t>(j.parent));
    for (int k = 0; k < 3; ++k) w.pod(j.offset[k]);
    w.pod(static_cast<std::uint8_t>(j.channels.size()));
    for (Channel c : j.channels) w.pod(static_cast<std::uint8_t>(c));
    w.pod(static_cast<std::uint8_t>(j.end_site ? 1 : 0));
    if (j.end_site)
      for (int k = 0; k < 3; ++k) w.pod((*j.end_site)[k]);
  }
  for (const auto* names : {&s.joint_names, &s.pose_names, &s.feature_names}) {
    w.pod(static_cast<std::uint32_t>(names->size()));
    for (const std::string& n : *names) w.text(n);
  }
  w.pod(static_cast<std::uint32_t>(s.clips.size()));
  for (const auto& c : s.clips) {
    w.text(c.source);
    w.pod(static_cast<std::int32_t>(c.first_frame));
    w.pod(static_cast<std::int32_t>(c.frames));
    w.pod(c.frame_rate);
    w.pod(c.actor_height);
    w.pod(c.floor_height);
  }
  w.floats(s.poses);
  w.floats(s.features);
  return w.out;
}

// The set in `data`, or nullopt when it is not a complete cache record for `key`.
std::optional<PreparedSet> decode(const std::string& data, std::uint64_t key) {
  if (data.size() < sizeof kCacheMagic || std::memcmp(data.data(), kCacheMagic, sizeof kCacheMagic) != 0) return std::nullopt;
  Reader r(data);
  char magic[sizeof kCacheMagic];
  for (char& c : magic) r.pod(c);
  PreparedSet s;
  std::int32_t frames;
  if (!r.pod(s.key) || s.key != key || !r.pod(frames) || frames < 0) return std::nullopt;
  s.frames = frames;
  std::uint32_t joints;
  if (!r.pod(joints) || joints > 100000) return std::nullopt;
  s.skeleton.joints.resize(joints);
  for (Joint& j : s.skeleton.joints) {
    std::int32_t parent;
    std::uint8_t channels, end_site;
    if (!r.text(j.name) || !r.pod(parent) || !r.pod(j.offset[0]) || !r.pod(j.offset[1]) || !r.pod(j.offset[2]) || !r.pod(channels) ||
        channels > 6)
      return std::nullopt;
    j.parent = parent;
    for (std::uint8_t k = 0; k < channels; ++k) {
      std::uint8_t c;
      if (!r.pod(c) || c > static_cast<std::uint8_t>(Channel::Zrotation)) return std::nullopt;
      j.channels.push_back(static_cast<Channel>(c));
    }
    if (!r.pod(end_site) || end_site > 1) return std::nullopt;
    if (end_site) {
      Eigen::Vector3d e;
      if (!r.pod(e[0]) || !r.pod(e[1]) || !r.pod(e[2])) return std::nullopt;
      j.end_site = e;
    }
  }
  if (!s.skeleton.validate()) return std::nullopt;
  for (auto* names : {&s.joint_names, &s.pose_names, &s.feature_names}) {
    std::uint32_t n;
    if (!r.pod(n) || n > 100000) return std::nullopt;
    names->resize(n);
    for (std::string& name : *names)
      if (!r.text(name)) return std::nullopt;
  }
  std::uint32_t clips;
  if (!r.pod(clips) || clips > 10000000) return std::nullopt;
  s.clips.resize(clips);
  for (auto& c : s.clips) {
    std::int32_t first, count;
    if (!r.text(c.source) || !r.pod(first) || !r.pod(count) || !r.pod(c.frame_rate) || !r.pod(c.actor_height) || !r.pod(c.floor_height))
      return std::nullopt;
    c.first_frame = first;
    c.frames = count;
  }
  if (!r.floats(s.poses, static_cast<std::uint64_t>(s.frames) * s.pose_names.size())) return std::nullopt;
  if (!r.floats(s.features, static_cast<std::uint64_t>(s.frames) * s.feature_names.size())) return std::nullopt;
  if (!r.at_end()) return std::nullopt;
  return s;
}

// A T-pose frame: every joint but the root within 2 degrees of its rest rotation.
bool is_tpose(const Clip& clip, int frame) {
  for (int j = 1; j < clip.num_joints(); ++j)
    if (quat_angle(clip.rotation(frame, j)) > 2.0 * kRadiansPerDegree) return false;
  return true;
}

Clip drop_first_frame(const Clip& c) {
  Clip out = Clip::make(c.skeleton, c.num_frames - 1, c.frame_time);
  const std::size_t j = c.num_joints(), t = c.num_translated;
  std::copy(c.rotations.begin() + j, c.rotations.end(), out.rotations.begin());
  std::copy(c.translations.begin() + t, c.translations.end(), out.translations.begin());
  return out;
}

}  // namespace

int PreparedSet::test_frames() const { return static_cast<int>(std::count(is_test.begin(), is_test.end(), std::uint8_t{1})); }

std::string clip_file(const std::string& source) { return source.substr(0, source.find('#')); }

std::string clip_subject(const std::string& source_or_copy) {
  const std::string source = clip_file(source_or_copy);
  // An AMC clip is its ASF's person (HDM05's HDM_bd_... clips all go with HDM_bd.asf, where the
  // name up to the first '_' would make its three actors one "HDM").
  if (is_amc_path(source))
    if (const Result<std::string> asf = asf_beside(source); asf) return std::filesystem::path(asf.value()).stem().string();
  const std::string name = std::filesystem::path(source).stem().string();
  return name.substr(0, name.find('_'));
}

void split_and_normalize(PreparedSet& set, const SplitSpec& split) {
  synth::Rng rng(split.seed * 0x9E3779B97F4A7C15ull + 17);
  set.is_test.assign(set.frames, 0);
  auto shuffled = [&](int n) {
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    for (int i = n - 1; i > 0; --i) std::swap(order[i], order[rng.index(i + 1)]);  // Fisher-Yates
    return order;
  };
  // The units the split deals out: frames, clips, or subjects (each a list of clips).
  std::vector<std::vector<int>> groups;  // clip indices per unit (empty for frames)
  if (split.by == SplitBy::kClip) {
    // A clip's mirror image goes where the clip goes: it is the same motion.
    std::map<std::string, int> index;
    for (int c = 0; c < static_cast<int>(set.clips.size()); ++c) {
      const auto [it, fresh] = index.emplace(clip_file(set.clips[c].source), static_cast<int>(groups.size()));
      if (fresh) groups.emplace_back();
      groups[it->second].push_back(c);
    }
  } else if (split.by == SplitBy::kSubject) {
    std::map<std::string, int> index;
    for (int c = 0; c < static_cast<int>(set.clips.size()); ++c) {
      const std::string subject = clip_subject(set.clips[c].source);
      const auto [it, fresh] = index.emplace(subject, static_cast<int>(groups.size()));
      if (fresh) groups.emplace_back();
      groups[it->second].push_back(c);
    }
  }
  const int units = split.by == SplitBy::kFrame ? set.frames : static_cast<int>(groups.size());
  const std::vector<int> order = shuffled(units);
  std::vector<int> test_units;
  if (split.folds >= 2) {
    for (int i = 0; i < units; ++i)
      if (i % split.folds == split.fold) test_units.push_back(order[i]);
  } else {
    int test = static_cast<int>(std::lround(split.test_fraction * units));
    if (split.by != SplitBy::kFrame && split.test_fraction > 0.0 && units >= 2) test = std::max(1, std::min(test, units - 1));
    test_units.assign(order.begin(), order.begin() + test);
  }
  if (split.by == SplitBy::kSubject) {
    // A subject's side comes from its name and the seed alone (or from test_subjects), so the
    // neutral and the unlabeled sets (which hold different subjects) hold the same subjects out.
    test_units.clear();
    for (int u = 0; u < units; ++u) {
      const std::string subject = clip_subject(set.clips[groups[u].front()].source);
      if (!split.test_subjects.empty()) {
        if (std::find(split.test_subjects.begin(), split.test_subjects.end(), subject) != split.test_subjects.end())
          test_units.push_back(u);
        continue;
      }
      synth::Rng draw(fnv1a(subject.data(), subject.size()) ^ (split.seed * 0x9E3779B97F4A7C15ull));
      const std::uint64_t h = draw.next_u64();
      const bool test = split.folds >= 2 ? static_cast<std::int64_t>(h % static_cast<std::uint64_t>(split.folds)) == split.fold
                                         : static_cast<double>(h >> 11) * 0x1.0p-53 < split.test_fraction;
      if (test) test_units.push_back(u);
    }
  }
  for (int u : test_units) {
    if (split.by == SplitBy::kFrame) {
      set.is_test[u] = 1;
      continue;
    }
    for (int c : groups[u]) {
      const auto& clip = set.clips[c];
      std::fill(set.is_test.begin() + clip.first_frame, set.is_test.begin() + clip.first_frame + clip.frames, 1);
    }
  }
  auto stats = [&](const std::vector<float>& data, int dim) {
    Normalization n;
    std::vector<double> sum(dim, 0.0), sq(dim, 0.0);
    long count = 0;
    for (int f = 0; f < set.frames; ++f) {
      if (set.is_test[f]) continue;
      ++count;
      for (int d = 0; d < dim; ++d) {
        const double v = data[static_cast<std::size_t>(f) * dim + d];
        sum[d] += v;
        sq[d] += v * v;
      }
    }
    n.mean.resize(dim);
    n.stddev.resize(dim);
    for (int d = 0; d < dim; ++d) {
      const double mean = count ? sum[d] / count : 0.0;
      const double var = count ? std::max(0.0, sq[d] / count - mean * mean) : 0.0;
      n.mean[d] = static_cast<float>(mean);
      n.stddev[d] = static_cast<float>(std::sqrt(var) < 1e-6 ? 1.0 : std::sqrt(var));
    }
    return n;
  };
  set.pose_stats = stats(set.poses, set.pose_dim());
  set.feature_stats = stats(set.features, set.feature_dim());
}

double estimate_set_bytes(const SetSpec& spec) {
  // Per loaded frame of a 31-joint clip: rotations and the root's translation (about 1 KB); per
  // prepared frame: the pose and feature rows, twice (the set and its cache encoding).
  constexpr double kJoints = 31, kLoadedFrame = kJoints * 32 + 24, kPreparedFrame = 2 * 4 * ((kJoints - 1) * 4 + 19);
  double bytes = 0;
  if (spec.synthetic) {
    const auto& o = spec.synthetic->options;
    const double clips = static_cast<double>(o.neutral) + o.expressive;
    bytes += clips * o.seconds * (o.fps * kLoadedFrame + spec.frame_rate * kPreparedFrame);
  }
  for (const std::string& path : spec.files) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(path, ec);
    // The text is held while the clip is parsed (a BVH frame line is about as long as the clip's
    // frame in memory), then the prepared rows.
    if (!ec) bytes += 2.0 * static_cast<double>(size) + static_cast<double>(size) * kPreparedFrame / kLoadedFrame;
  }
  const double tempo = spec.tempo_change > 0 ? 1.0 + (1.0 / (1.0 + spec.tempo_change)) + (1.0 + spec.tempo_change) : 1.0;  // frames
  return bytes * (spec.mirror ? 2.0 : 1.0) * tempo * static_cast<double>(1 + spec.proportion_copies);                      // every copy
}

namespace {

// The bytes of a set's clip files (and of the ASF skeletons of its AMC clips, each read and
// parsed once), hashed into `key`: the skeleton is part of what an AMC clip means.
struct ClipFiles {
  std::vector<std::string> texts;  // clip bytes, kept to parse after hashing
  struct Skeleton {
    AsfSkeleton asf;
    std::uint64_t hash;  // of the ASF's bytes
  };
  std::map<std::string, Skeleton> skeletons;    // by ASF path
  std::vector<const AsfSkeleton*> skeleton_of;  // per file: its ASF, null for BVH
};

Status read_clip_files(const SetSpec& spec, std::uint64_t& key, ClipFiles& out) {
  for (const std::string& path : spec.files) {
    Result<std::string> text = read_file(path);
    if (!text) return text.status();
    key = fnv1a(path.data(), path.size(), key);
    key = fnv1a(text.value().data(), text.value().size(), key);
    const AsfSkeleton* skeleton = nullptr;
    if (is_amc_path(path)) {
      Result<std::string> asf = spec.asf.empty() ? asf_beside(path) : Result<std::string>(spec.asf);
      if (!asf) return asf.status();
      auto found = out.skeletons.find(asf.value());
      if (found == out.skeletons.end()) {
        Result<std::string> asf_text = read_file(asf.value());
        if (!asf_text) return asf_text.status();
        Result<AsfSkeleton> parsed = parse_asf(asf_text.value(), asf.value());
        if (!parsed) return parsed.status();
        const std::uint64_t hash = fnv1a(asf_text.value().data(), asf_text.value().size());
        found = out.skeletons.emplace(asf.value(), ClipFiles::Skeleton{std::move(parsed).value(), hash}).first;
      }
      key = fnv1a(&found->second.hash, sizeof found->second.hash, key);
      skeleton = &found->second.asf;
    }
    out.texts.push_back(std::move(text).value());
    out.skeleton_of.push_back(skeleton);
  }
  return Status::success();
}

// A clip of a set as loaded, before its arrays are made.
struct Loaded {
  std::string source;
  Clip clip;
};

// spec.proportion_copies copies of every loaded clip on other bodies (SOURCE#proportionsK): each
// bone's factor drawn from the copy's own stream (the clip file's name and K), partners alike.
void add_proportion_copies(const SetSpec& spec, std::vector<Loaded>& loaded) {
  const std::size_t originals = loaded.size();
  for (std::size_t i = 0; i < originals && spec.proportion_copies > 0; ++i) {
    const Result<std::vector<int>> partners = mirror_partners(loaded[i].clip.skeleton, loaded[i].source);
    for (std::int64_t k = 1; k <= spec.proportion_copies; ++k) {
      const Clip& clip = loaded[i].clip;  // again each copy: push_back moves the clips
      const std::string stream = clip_file(loaded[i].source) + "#proportions" + std::to_string(k);
      synth::Rng rng(fnv1a(stream.data(), stream.size()));
      std::vector<double> scale(clip.num_joints(), 1.0);
      for (int j = 1; j < clip.num_joints(); ++j) {
        const int partner = partners ? partners.value()[j] : j;
        scale[j] = partner < j ? scale[partner] : rng.uniform(1.0 - spec.proportion_spread, 1.0 + spec.proportion_spread);
      }
      loaded.push_back({loaded[i].source + "#proportions" + std::to_string(k), with_proportions(clip, scale)});
    }
  }
}

// With spec.tempo_change f > 0, two copies of every loaded clip played at other speeds: the same
// frames 1 + f times closer in time (SOURCE#faster) and 1 + f times further apart (SOURCE#slower).
// prepare_set then resamples them to the set's frame rate like any clip, so a faster copy has
// fewer frames and each feature sees its poses sooner.
void add_tempo_copies(const SetSpec& spec, std::vector<Loaded>& loaded) {
  if (!(spec.tempo_change > 0)) return;
  const std::size_t originals = loaded.size();
  for (std::size_t i = 0; i < originals; ++i) {
    for (const bool faster : {false, true}) {
      Clip clip = loaded[i].clip;
      clip.frame_time = faster ? clip.frame_time / (1.0 + spec.tempo_change) : clip.frame_time * (1.0 + spec.tempo_change);
      loaded.push_back({loaded[i].source + (faster ? "#faster" : "#slower"), std::move(clip)});
    }
  }
}

}  // namespace

Result<PreparedSet> prepare_set(const SetSpec& spec, const FeatureSettings& features, const SplitSpec& split, const std::string& cache_dir,
                                void (*log)(const std::string&)) {
  // ---- the cache key: every input byte and setting that shapes the arrays ------------------------
  std::string settings =
      "prepare/v1 code=" DECOUPLE_PREPARE_SOURCE_HASH " " + features.fingerprint() + " rate=" + std::to_string(spec.frame_rate) +
      " trim=" + enum_name(spec.trim_tpose) + " amc=" + std::to_string(spec.amc_frame_rate) + (spec.mirror ? " mirror" : "") +
      (spec.proportion_copies ? " proportions=" + std::to_string(spec.proportion_copies) + "x" + std::to_string(spec.proportion_spread)
                              : std::string()) +
      (spec.tempo_change > 0 ? " tempo=" + std::to_string(spec.tempo_change) : std::string());
  std::uint64_t key = fnv1a(settings.data(), settings.size());
  if (spec.synthetic) {
    const auto& o = spec.synthetic->options;
    const std::string s = "synthetic seed=" + std::to_string(o.seed) + " n=" + std::to_string(o.neutral) +
                          " e=" + std::to_string(o.expressive) + " s=" + std::to_string(o.seconds) + " fps=" + std::to_string(o.fps) +
                          " a=" + std::to_string(o.actors) + " take=" + enum_name(spec.synthetic->take);
    key = fnv1a(s.data(), s.size(), key);
  }
  DECOUPLE_RETURN_IF_ERROR(
      check_memory_estimate("data." + spec.name, estimate_set_bytes(spec), "use fewer or shorter clips, or a lower frame_rate"));
  ClipFiles files;
  DECOUPLE_RETURN_IF_ERROR(read_clip_files(spec, key, files));
  std::vector<std::string>& texts = files.texts;
  const std::string cache_path = cache_dir.empty() ? "" : cache_dir + "/" + spec.name + "-" + hex_text(key) + ".bin";
  if (!cache_path.empty()) {
    if (Result<std::string> cached = read_file(cache_path)) {
      if (std::optional<PreparedSet> set = decode(cached.value(), key)) {
        set->name = spec.name;
        set->from_cache = true;
        split_and_normalize(*set, split);
        return std::move(*set);
      }
      if (log) log("cache: ignoring unreadable " + cache_path);
    }
  }

  // ---- load every clip ------------------------------------------------------------------------
  std::vector<Loaded> loaded;
  if (spec.synthetic) {
    const auto& o = spec.synthetic->options;
    const int total = o.neutral + o.expressive;
    for (int i = 0; i < total; ++i) {
      const bool expressive = i >= o.neutral;
      if ((spec.synthetic->take == Take::kNeutral && expressive) || (spec.synthetic->take == Take::kExpressive && !expressive)) continue;
      synth::CorpusClip c = synth::make_corpus_clip(o, i);
      loaded.push_back({"synthetic:" + c.name, std::move(c.original)});
    }
  }
  for (std::size_t i = 0; i < spec.files.size(); ++i) {
    Result<Clip> clip = files.skeleton_of[i] ? parse_amc(texts[i], *files.skeleton_of[i], spec.amc_frame_rate, spec.files[i])
                                             : parse_bvh(texts[i], spec.files[i]);
    if (!clip) return Error{clip.message()};
    loaded.push_back({spec.files[i], std::move(clip).value()});
    texts[i].clear();
    texts[i].shrink_to_fit();
  }
  if (loaded.empty()) return error_at("data", "data." + spec.name + ": no clips");
  if (spec.mirror) {
    const std::size_t originals = loaded.size();
    for (std::size_t i = 0; i < originals; ++i) {
      Result<Clip> m = mirrored(loaded[i].clip, loaded[i].source);
      if (!m) return Error{m.message()};
      loaded.push_back({loaded[i].source + "#mirrored", std::move(m).value()});
    }
  }
  add_tempo_copies(spec, loaded);
  add_proportion_copies(spec, loaded);

  PreparedSet set;
  set.name = spec.name;
  set.key = key;
  set.feature_names = features.names();
  const Skeleton reference = loaded.front().clip.skeleton;  // a copy: the clips are moved from below
  const PoseLayout layout = PoseLayout::for_skeleton(reference);
  set.joint_names = layout.joints;
  set.skeleton = reference;
  set.pose_names = layout.names();
  // Every clip on one hierarchy before any work, so a stray clip is named as such.
  for (const Loaded& l : loaded)
    if (!l.clip.skeleton.same_hierarchy(reference))
      return error_at(l.source, "skeleton differs from '" + loaded.front().source +
                                    "' (the set's first clip): " + l.clip.skeleton.hierarchy_differences(reference));
  for (Loaded& l : loaded) {
    Clip clip = std::move(l.clip);
    const bool trim =
        spec.trim_tpose == TrimTpose::kAlways || (spec.trim_tpose == TrimTpose::kAuto && clip.num_frames > 1 && is_tpose(clip, 0));
    if (trim && clip.num_frames > 1) clip = drop_first_frame(clip);
    if (std::abs(clip.frame_rate() - spec.frame_rate) > 1e-3 * spec.frame_rate) {
      Result<Clip> r = resample(clip, spec.frame_rate);
      if (!r) return located(l.source, r.status().error());
      clip = std::move(r).value();
    }
    Result<ClipFeatures> f = extract_clip_features(clip, features);
    if (!f) return located(l.source, f.status().error());
    const std::vector<float> poses = pose_vectors(clip, layout);
    set.clips.push_back({l.source, set.frames, clip.num_frames, clip.frame_rate(), f.value().scale.height, f.value().floor_height});
    set.poses.insert(set.poses.end(), poses.begin(), poses.end());
    set.features.insert(set.features.end(), f.value().values.begin(), f.value().values.end());
    set.frames += clip.num_frames;
    if (log) log(l.source + ": " + std::to_string(clip.num_frames) + " frames");
  }
  if (!cache_path.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(cache_dir, ec);
    const Status written = ec ? Status(error_at(cache_dir, "cannot create cache folder (" + ec.message() + ")"))
                              : write_file_atomically(cache_path, encode(set));
    if (!written.ok() && log) log("cache: not written: " + written.message());
  }
  split_and_normalize(set, split);
  return set;
}

}  // namespace decouple
