// The deployment runtime: model file round trips and malformed files, the golden file, the network
// without allocations, the decoupling math and the editing operations' identities.

#include "core/bytes.h"
#include "core/file_io.h"
#include "decoupling/evaluation.h"
#include "decoupling/layers.h"
#include "features/clip_features.h"
#include "motion/bvh.h"
#include "motion/kinematics.h"
#include "runtime/decoupler.h"
#include "runtime/live_decoupler.h"
#include "synth/corpus.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <new>
#include <random>
#include <utility>

// Counts heap allocations while `g_counting` is set, to prove the streaming paths never allocate.
// The replaced operator new allocates with malloc, so freeing with free is right; GCC cannot see the
// replacement when it inlines std::allocator and warns about a mismatch that is not there.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
static std::atomic<bool> g_counting{false};
static std::atomic<long> g_allocations{0};
void* operator new(std::size_t size) {
  if (g_counting) ++g_allocations;
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace decouple {
namespace {

// A small random model on the CMU layout, with references from the runtime itself (the LibTorch
// parity test is in train_tests).
ModelData random_model(int hidden = 8, unsigned seed = 1) {
  const Skeleton s = synth::make_cmu_skeleton(synth::ActorShape{});
  const PoseLayout layout = PoseLayout::for_skeleton(s);
  ModelData m;
  m.skeleton = s;
  m.pose_joints = layout.joints;
  const int f = m.features.dimension(), p = layout.dimension();
  std::mt19937 rng(seed);
  std::normal_distribution<float> n(0.0f, 0.3f);
  auto tensor = [&](const std::string& name, std::vector<std::uint32_t> shape) {
    NamedTensor t{name, shape, {}};
    t.data.resize(t.size());
    for (float& v : t.data) v = n(rng);
    return t;
  };
  m.layers = {"input", "hidden", "decoder"};
  m.activations = {"tanh", "tanh", "linear"};
  m.tensors = {tensor("input.weight", {static_cast<std::uint32_t>(hidden), static_cast<std::uint32_t>(f)}),
               tensor("input.bias", {static_cast<std::uint32_t>(hidden)}),
               tensor("hidden.weight", {static_cast<std::uint32_t>(hidden), static_cast<std::uint32_t>(hidden)}),
               tensor("hidden.bias", {static_cast<std::uint32_t>(hidden)}),
               tensor("decoder.weight", {static_cast<std::uint32_t>(p), static_cast<std::uint32_t>(hidden)}),
               tensor("decoder.bias", {static_cast<std::uint32_t>(p)}),
               tensor("features.mean", {static_cast<std::uint32_t>(f)}),
               NamedTensor{"features.std", {static_cast<std::uint32_t>(f)}, std::vector<float>(f, 1.5f)},
               tensor("reference.features", {4, static_cast<std::uint32_t>(f)})};
  const auto net = Network::from(m);  // the references are not needed to build it
  const NamedTensor& x = m.tensors.back();
  const Network::RowMatrix y = net->run_batch(Eigen::Map<const Network::RowMatrix>(x.data.data(), 4, f));
  m.tensors.push_back(
      NamedTensor{"reference.poses", {4, static_cast<std::uint32_t>(p)}, std::vector<float>(y.data(), y.data() + y.size())});
  m.description = "random test model";
  return m;
}

TEST(ModelFile, RoundTripKeepsEverything) {
  const ModelData m = random_model();
  Result<ModelData> back = decode_model(encode_model(m), "m.dcm");
  ASSERT_TRUE(back.ok()) << back.message();
  ASSERT_EQ(back.value().skeleton.size(), m.skeleton.size());
  for (int j = 0; j < m.skeleton.size(); ++j) {
    const Joint &a = back.value().skeleton.joints[j], &b = m.skeleton.joints[j];
    EXPECT_EQ(a.name, b.name);
    EXPECT_EQ(a.parent, b.parent);
    EXPECT_EQ(a.offset, b.offset);  // shortest round-trip text: bit for bit
    EXPECT_EQ(a.channels, b.channels);
    EXPECT_EQ(a.end_site.has_value(), b.end_site.has_value());
    if (a.end_site && b.end_site) {
      EXPECT_EQ(*a.end_site, *b.end_site);
    }
  }
  EXPECT_TRUE(back.value().has_rest_pose);
  EXPECT_EQ(back.value().version, FormatVersion::kV2);
  EXPECT_EQ(back.value().pose_joints, m.pose_joints);
  EXPECT_EQ(back.value().features.fingerprint(), m.features.fingerprint());
  EXPECT_EQ(back.value().activations, m.activations);
  EXPECT_EQ(back.value().description, m.description);
  ASSERT_EQ(back.value().tensors.size(), m.tensors.size());
  for (std::size_t i = 0; i < m.tensors.size(); ++i) {
    EXPECT_EQ(back.value().tensors[i].name, m.tensors[i].name);
    EXPECT_EQ(back.value().tensors[i].shape, m.tensors[i].shape);
    EXPECT_EQ(back.value().tensors[i].data, m.tensors[i].data);
  }
  Result<Decoupler> d = Decoupler::from_bytes(encode_model(m), "m.dcm");
  ASSERT_TRUE(d.ok()) << d.message();
  EXPECT_LT(d.value().reference_error(), 1e-5);
}

TEST(ModelFile, NonDefaultFeatureSettingsSurvive) {
  ModelData m = random_model();
  m.features.heading_frame = false;
  m.features.contact_speed = 0.123;
  m.features.up = Axis::Z;
  m.features.forward = Axis::Y;
  Result<ModelData> back = decode_model(encode_model(m), "m.dcm");
  ASSERT_TRUE(back.ok()) << back.message();
  EXPECT_EQ(back.value().features.fingerprint(), m.features.fingerprint());
}

TEST(ModelFile, Float16HalvesTheSizeAndStillChecks) {
  const ModelData m = random_model(64);
  const std::string full = encode_model(m), half = encode_model(m, WeightStorage::kFloat16);
  const std::size_t weights = [&] {
    std::size_t n = 0;
    for (const auto& t : m.tensors)
      if (t.name.rfind("reference.", 0) != 0) n += t.size();
    return n;
  }();
  EXPECT_EQ(full.size() - half.size(), 2 * weights);
  Result<Decoupler> d = Decoupler::from_bytes(half, "half.dcm");
  ASSERT_TRUE(d.ok()) << d.message();
  EXPECT_LT(d.value().reference_error(), 5e-3);
  for (float v : {0.0f, 1.0f, -2.5f, 0.1f, 65504.0f, 6.1e-5f, 3e-7f})
    EXPECT_NEAR(half_to_float(float_to_half(v)), v, std::abs(v) * 1e-3 + 1e-7) << v;
}

// Recomputes the checksum after an edit, so that the check under test is the one reached.
std::string with_checksum(std::string bytes) {
  const std::uint64_t h = fnv1a(bytes.data() + 32, bytes.size() - 32);
  std::memcpy(&bytes[24], &h, 8);
  return bytes;
}

void expect_error(const std::string& bytes, const std::string& fragment) {
  Result<ModelData> r = decode_model(bytes, "bad.dcm");
  ASSERT_FALSE(r.ok()) << "expected: " << fragment;
  EXPECT_EQ(r.message().rfind("bad.dcm: error: ", 0), 0u) << r.message();
  EXPECT_NE(r.message().find(fragment), std::string::npos) << r.message();
}

TEST(ModelFile, MalformedFilesGetClearErrors) {
  const std::string good = encode_model(random_model());
  expect_error("", "file is 0 bytes, shorter than a model file's 32-byte header");
  expect_error("not a model file at all, just text", "bad magic");
  for (std::size_t cut : {std::size_t{8}, std::size_t{31}, std::size_t{40}, good.size() / 2, good.size() - 1})
    expect_error(good.substr(0, cut), cut < 32 ? "shorter than a model file's 32-byte header" : "truncated");
  std::string corrupted = good;
  corrupted[good.size() / 2] ^= 0x40;
  expect_error(corrupted, "checksum mismatch");
  std::string version = good;
  version[8] = 3;
  expect_error(version, "format version 3 is not supported (this build reads versions 1 and 2)");
  // A tensor count far past the cap, with a valid checksum: refused before allocating.
  std::string counted = good;
  std::uint32_t meta = 0;
  std::memcpy(&meta, &counted[32], 4);
  const std::uint32_t huge = 0x7fffffff;
  std::memcpy(&counted[36 + meta], &huge, 4);
  expect_error(with_checksum(counted), "tensor count");
  // A weight of the wrong shape.
  ModelData m = random_model();
  m.tensors[2].shape = {8, 7};
  m.tensors[2].data.resize(56);
  expect_error(encode_model(m), "hidden.weight");
  ModelData missing = random_model();
  missing.tensors.erase(missing.tensors.begin() + 5);  // decoder.bias
  expect_error(encode_model(missing), "decoder.bias' is missing");
  // A person's model's take speeds: one per take, none below 0.
  ModelData adapted = random_model();
  adapted.tensors.push_back({std::string(kAdaptationSpeeds), {2}, {0.7f, -1.0f}});
  expect_error(encode_model(adapted), "tensor 'adaptation.take_speeds' must be one speed per take, none below 0");
  adapted.tensors.back() = {std::string(kAdaptationSpeeds), {1, 2}, {0.7f, 1.0f}};
  expect_error(encode_model(adapted), "must be one speed per take");
  adapted.tensors.back() = {std::string(kAdaptationSpeeds), {2}, {0.7f, 1.0f}};
  EXPECT_TRUE(decode_model(encode_model(adapted), "ok.dcm").ok());
}

TEST(ModelFile, AFlippedStorageFlagIsCaughtThoughItIsOutsideTheChecksum) {
  // Flipping float32 -> float16 in the header once passed `check` with float16's looser tolerance.
  const ModelData m = random_model();
  std::string full = encode_model(m), half = encode_model(m, WeightStorage::kFloat16);
  full[12] = 1;
  expect_error(full, "tensor 'input.weight' is stored as float32 but the header says float16 weights (the header is damaged)");
  half[12] = 0;
  expect_error(half, "tensor 'input.weight' is stored as float16 but the header says float32 weights (the header is damaged)");
}

TEST(ModelFile, EveryTruncationIsAnErrorNeverACrash) {
  const std::string good = encode_model(random_model(4));
  for (std::size_t cut = 0; cut < good.size(); cut += 7) EXPECT_FALSE(decode_model(good.substr(0, cut), "t.dcm").ok()) << cut;
}

// Random byte edits with the checksum recomputed, so every later check is reached: each file is
// refused with a one-line error or, when the edit only changed values, loads into a network
// whose outputs are finite.
TEST(ModelFile, RandomEditsBehindAValidChecksumNeverCrash) {
  const std::string good = encode_model(random_model(6));
  std::mt19937 rng(5);
  std::uniform_int_distribution<std::size_t> at(32, good.size() - 1);
  std::uniform_int_distribution<int> byte(0, 255), edits(1, 3);
  int loaded = 0, refused = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string bytes = good;
    for (int e = edits(rng); e > 0; --e) bytes[at(rng)] = static_cast<char>(byte(rng));
    Result<ModelData> m = decode_model(with_checksum(bytes), "fuzz.dcm");
    if (!m.ok()) {
      ++refused;
      ASSERT_EQ(m.message().rfind("fuzz.dcm: error: ", 0), 0u) << m.message();
      ASSERT_EQ(m.message().find('\n'), std::string::npos) << m.message();
      continue;
    }
    ++loaded;
    const auto net = Network::from(m.value());
    Network::Workspace ws = net->make_workspace();
    std::vector<float> in(net->input_dim(), 0.5f), out(net->output_dim());
    net->run(in.data(), out.data(), ws);
    for (float v : out) ASSERT_TRUE(std::isfinite(v));
  }
  EXPECT_GT(loaded, 100);   // edits inside weights
  EXPECT_GT(refused, 100);  // edits in sizes, names, shapes, settings
}

TEST(ShippedModel, LoadsChecksItselfAndSplitsARealClip) {
  Result<Decoupler> d = Decoupler::load(std::string(DECOUPLE_SOURCE_DIR) + "/models/cmu-neutral-300.dcm");
  ASSERT_TRUE(d.ok()) << d.message();
  EXPECT_EQ(d.value().model().storage, WeightStorage::kFloat16);
  EXPECT_EQ(d.value().model().skeleton.size(), 31);
  EXPECT_EQ(d.value().model().version, FormatVersion::kV2);
  EXPECT_TRUE(d.value().model().has_rest_pose);  // clips on other rigs can be mapped onto it
  const std::string clip = testing::data_dir() + "/expressive/05_02.bvh";
  if (testing::data_dir().empty() || !std::filesystem::exists(clip)) {
    if (testing::data_is_optional()) GTEST_SKIP() << "no real clips to split";
    FAIL() << "DECOUPLE_REQUIRE_DATA is set but " << clip << " is missing";
  }
  Result<Clip> c = read_bvh(clip);
  ASSERT_TRUE(c.ok()) << c.message();
  Result<ClipLayers> l = d.value().split(c.value(), clip, ActivityFilter{});
  ASSERT_TRUE(l.ok()) << l.message();
  // E* B' = O on every joint of every frame (the root and hips are O in both layers).
  const std::vector<int>& global = l.value().global_joints;
  EXPECT_EQ(global, (std::vector<int>{0}));  // CMU's root is its hips
  double worst = 0;
  for (int f = 0; f < c.value().num_frames; ++f)
    for (int j = 1; j < c.value().num_joints(); ++j)
      worst = std::max(worst,
                       angle_between(l.value().expression.rotation(f, j) * l.value().mechanics.rotation(f, j), c.value().rotation(f, j)));
  EXPECT_LT(worst * kDegreesPerRadian, 1e-6);
}

TEST(GoldenFile, ModelMadeByTheExporterStillLoads) {
  // tests/data/golden_v1.dcm was written by `decouple-train export` (format version 1) from a tiny
  // quickstart run; every later build must still read it and reproduce its references.
  const std::string path = std::string(DECOUPLE_TEST_DATA) + "/golden_v1.dcm";
  Result<Decoupler> d = Decoupler::load(path);
  ASSERT_TRUE(d.ok()) << d.message();
  EXPECT_LT(d.value().reference_error(), 1e-5);
  EXPECT_EQ(d.value().model().skeleton.size(), 31);
  EXPECT_EQ(d.value().model().version, FormatVersion::kV1);
  EXPECT_FALSE(d.value().model().has_rest_pose);
  EXPECT_EQ(d.value().model().pose_joints.size(), 30u);
  EXPECT_EQ(d.value().network().input_dim(), 19);
  EXPECT_EQ(d.value().network().output_dim(), 120);
}

// The real-time path is marked where it is declared (design.md example 15): the functions
// documented as allocation-free are noexcept, and the tests below count their allocations.
static_assert(noexcept(std::declval<const Network&>().run(nullptr, nullptr, std::declval<Network::Workspace&>())));
static_assert(noexcept(std::declval<LiveDecoupler&>().push(nullptr, nullptr, nullptr, nullptr)));
static_assert(noexcept(std::declval<LiveDecoupler&>().layers(nullptr, nullptr, nullptr, nullptr)));
static_assert(noexcept(std::declval<FeatureExtractor&>().push(nullptr, nullptr, nullptr)));
static_assert(noexcept(split_joints(nullptr, nullptr, 0, ActivityFilter{}, nullptr)));
static_assert(noexcept(forward_kinematics_frame(std::declval<const Clip&>(), 0, nullptr, nullptr)));

TEST(Network, StreamingRunDoesNotAllocateAndMatchesBatch) {
  const ModelData m = random_model(300);
  for (Precision p : {Precision::kFloat32, Precision::kFloat16, Precision::kBFloat16}) {
    SCOPED_TRACE(precision_name(p));
    const auto net = Network::from(m, {p});
    Network::Workspace ws = net->make_workspace();
    std::vector<float> in(net->input_dim(), 0.25f), out(net->output_dim());
    net->run(in.data(), out.data(), ws);  // warm up
    g_allocations = 0;
    g_counting = true;
    for (int i = 0; i < 100; ++i) {
      in[i % in.size()] += 0.01f;
      net->run(in.data(), out.data(), ws);
    }
    g_counting = false;
    EXPECT_EQ(g_allocations.load(), 0);
    const Network::RowMatrix batch = net->run_batch(Eigen::Map<const Network::RowMatrix>(in.data(), 1, net->input_dim()));
    for (int c = 0; c < net->output_dim(); ++c) EXPECT_NEAR(batch(0, c), out[c], 1e-6);
  }
}

// Every vector unit and precision this CPU runs: the Eigen float32 path is the reference; float32
// kernels agree to rounding, float16 and bfloat16 within their documented error; and a batch
// (groups of four frames and the rest one at a time) gives exactly what the one-frame path gives.
TEST(Network, EveryVectorUnitAndPrecisionAgreesWithEigen) {
  int checked = 0;
  for (int hidden : {5, 37, 300}) {  // widths that fill no register exactly, and the shipped size
    const ModelData m = random_model(hidden, 7);
    const auto eigen = Network::from(m, {Precision::kFloat32, VectorUnit::kPortable});
    ASSERT_EQ(eigen->unit(), VectorUnit::kPortable);
    std::mt19937 rng(3);
    std::normal_distribution<float> n(0.0f, 1.0f);
    Network::RowMatrix x(11, eigen->input_dim());
    for (Eigen::Index i = 0; i < x.size(); ++i) x.data()[i] = n(rng);
    const Network::RowMatrix want = eigen->run_batch(x);
    const double scale = want.cwiseAbs().maxCoeff();
    for (VectorUnit unit : {VectorUnit::kAvx2, VectorUnit::kAvx512})
      for (Precision p : {Precision::kFloat32, Precision::kFloat16, Precision::kBFloat16}) {
        SCOPED_TRACE(std::to_string(hidden) + " units, " + vector_unit_name(unit) + ", " + precision_name(p));
        const auto net = Network::from(m, {p, unit});
        if (net->unit() != unit) continue;  // this CPU lacks the unit
        if (net->precision() != p) {
          // Only bfloat16 falls back on a unit that runs float32, and to float32.
          EXPECT_EQ(p, Precision::kBFloat16);
          EXPECT_EQ(net->precision(), Precision::kFloat32);
          EXPECT_FALSE(unit == VectorUnit::kAvx512 && kernels::cpu_features().avx512_bf16);
          continue;
        }
        const Network::RowMatrix got = net->run_batch(x);
        const double relative = (got - want).cwiseAbs().maxCoeff() / scale;
        EXPECT_LE(relative, p == Precision::kFloat32 ? 1e-5 : p == Precision::kFloat16 ? 2e-3 : 2e-2);
        EXPECT_GT(relative, p == Precision::kFloat32 ? -1.0 : 1e-6) << "the reduced precision should show";
        Network::Workspace ws = net->make_workspace();
        std::vector<float> out(net->output_dim());
        for (Eigen::Index r = 0; r < x.rows(); ++r) {
          net->run(x.row(r).data(), out.data(), ws);
          for (int c = 0; c < net->output_dim(); ++c) ASSERT_EQ(out[c], got(r, c)) << "frame " << r << ", output " << c;
        }
        ++checked;
      }
  }
  std::printf("checked %d (units x precisions x sizes) against the Eigen path\n", checked);
}

TEST(Network, BFloat16FallsBackToFloat32WithoutItsInstructions) {
  const ModelData m = random_model(16);
  const auto avx2 = Network::from(m, {Precision::kBFloat16, VectorUnit::kAvx2});
  EXPECT_EQ(avx2->precision(), Precision::kFloat32);
  const auto portable = Network::from(m, {Precision::kFloat16, VectorUnit::kPortable});
  EXPECT_EQ(portable->precision(), Precision::kFloat32);
  EXPECT_EQ(portable->unit(), VectorUnit::kPortable);
  Result<Precision> bad = parse_precision("float64", "--precision");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.message(), "--precision: unknown precision 'float64' (float32, float16 or bfloat16)");
  EXPECT_EQ(parse_precision("bfloat16", "x").value(), Precision::kBFloat16);
}

TEST(Network, FeatureExtractorPushDoesNotAllocate) {
  const Skeleton s = synth::make_cmu_skeleton(synth::ActorShape{});
  const FeatureSettings settings;
  Result<FeatureExtractor> x = FeatureExtractor::create(settings, s, 1.0 / 60, 0.0, rest_actor_scale(s, settings).value());
  ASSERT_TRUE(x.ok());
  std::vector<Quat> rotations(s.size(), Quat::Identity());
  std::vector<Eigen::Vector3d> translations(1, Eigen::Vector3d(0, 90, 0));
  std::vector<float> out(x.value().dimension());
  g_allocations = 0;
  g_counting = true;
  for (int i = 0; i < 200; ++i) {
    translations[0].x() += 1.0;
    x.value().push(rotations.data(), translations.data(), out.data());
  }
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 0);
}

// ---- the decoupling math ---------------------------------------------------------------------------

TEST(Layers, ConventionAndExactRecomposition) {
  const Quat b = quat_from_euler(Eigen::Vector3d(0.3, -0.2, 0.5), EulerOrder{});
  const Quat e = quat_from_axis_angle(Axis::Y, 0.8);
  const Quat o = e * b;  // O = E * B
  const ActivityFilter filter;
  const JointLayers l = split_joint(o, b, filter);
  // A large residual is fully active: E* = E, B' = B.
  EXPECT_LT(angle_between(l.expression, e), 1e-12);
  EXPECT_LT(angle_between(l.mechanics, b), 1e-12);
  EXPECT_NEAR(l.activity, 1.0, 1e-12);
  // A small one is filtered: A = (tanh(angle) g)^b, E* = E^A, and still E* * B' = O.
  const Quat small = quat_from_axis_angle(Axis::X, 0.1) * b;
  const JointLayers s = split_joint(small, b, filter);
  EXPECT_NEAR(s.activity, std::pow(std::tanh(0.1) * 2.0, 4.0), 1e-9);
  EXPECT_NEAR(quat_angle(s.expression), 0.1 * s.activity, 1e-9);
  EXPECT_LT(angle_between(s.expression * s.mechanics, small), 1e-12);
  EXPECT_EQ(filter.activity(0.0), 0.0);
  EXPECT_EQ((ActivityFilter{2.0, 4.0}.activity(3.0)), 1.0);
}

// The split as design.md states it, with libm: what split_joints' polynomials must reproduce.
JointLayers reference_split(const Quat& o, const Quat& b, double gain, double exponent) {
  const Quat e = canonical(o * b.conjugate());
  const double s = e.vec().norm();
  const double angle = 2.0 * std::atan2(s, e.w());
  const double a = std::min(1.0, std::pow(std::max(0.0, std::tanh(angle) * gain), exponent));
  JointLayers l;
  l.activity = a;
  l.expression = s < 1e-15 ? e : Quat(std::cos(0.5 * a * angle), 0, 0, 0);
  if (s >= 1e-15) l.expression.vec() = e.vec() * (std::sin(0.5 * a * angle) / s);
  l.mechanics = l.expression.conjugate() * o;
  return l;
}

TEST(Layers, ActivitySummaryAndExpressionErrorsOnAKnownSplit) {
  const synth::CorpusClip c = synth::make_corpus_clip(synth::CorpusOptions{}, 45);  // an expressive clip
  ASSERT_TRUE(c.expressive);
  // B = B_true exactly: the raw residual is E_true, so its error is zero; the activity is high
  // exactly where the gestures are.
  const int joints = c.original.num_joints();
  const ClipLayers l = split_clip(c.original, c.mechanics.clip.rotations, {0, 1}, ActivityFilter{});
  const std::vector<JointActivity> a = activity_summary(l);
  ASSERT_EQ(static_cast<int>(a.size()), joints);
  EXPECT_EQ(a[0].mean, 0.0);  // the root is global
  for (const JointActivity& j : a) {
    EXPECT_LE(j.mean, j.max);
    EXPECT_LE(j.max, 1.0);
  }
  ExpressionErrors errors;
  errors.add(c.original, l, c.expression);
  const auto rows = errors.rows();
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(rows.back().first, "all joints");
  EXPECT_EQ(rows.back().second.joint_frames, static_cast<long>(c.original.num_frames) * (joints - 2));
  EXPECT_LT(rows.back().second.raw / rows.back().second.joint_frames, 1e-6);
  EXPECT_GT(rows.back().second.truth, 0.0);
  EXPECT_EQ(joint_group("LeftForeArm"), "left arm");
  EXPECT_EQ(joint_group("RightUpLeg"), "legs");
  EXPECT_EQ(joint_group("Neck1"), "neck and head");
}

TEST(Layers, ActivityMatchesTheFormulaOverEveryAngle) {
  for (const ActivityFilter filter : {ActivityFilter{}, ActivityFilter{1.5, 2.5}, ActivityFilter{8.0, 1.0}, ActivityFilter{0.5, 4.0}}) {
    double worst = 0.0;
    for (int i = 0; i <= 20000; ++i) {
      const double angle = kPi * i / 20000.0;
      const double want = std::min(1.0, std::pow(std::max(0.0, std::tanh(angle) * filter.gain), filter.exponent));
      worst = std::max(worst, std::abs(filter.activity(angle) - want));
    }
    EXPECT_LT(worst, 1e-14) << "g " << filter.gain << ", b " << filter.exponent;
  }
}

TEST(Layers, BlockSplitMatchesLibmOnRandomAndEdgeRotations) {
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<Quat> o, b;
  auto random_rotation = [&] { return Quat(normal(rng), normal(rng), normal(rng), normal(rng)).normalized(); };
  for (int i = 0; i < 4000; ++i) {
    const Quat bi = random_rotation();
    // Residuals of every size: tiny, around the saturation angle, up to and at 180 degrees.
    const double angle = i % 4 == 0   ? kPi * uniform(rng)
                         : i % 4 == 1 ? 1e-9 + 1e-3 * uniform(rng)
                         : i % 4 == 2 ? 0.4 + 0.3 * uniform(rng)
                                      : kPi - 1e-6 * uniform(rng);
    const Eigen::Vector3d axis = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized();
    o.push_back(Quat(Eigen::AngleAxisd(angle, axis)) * bi);
    b.push_back(bi);
  }
  o.push_back(b.back());  // E = identity
  b.push_back(b.back());
  o.push_back(Quat(0, 1, 0, 0));  // exactly 180 degrees
  b.push_back(Quat::Identity());
  std::vector<JointLayers> got(o.size());
  for (const ActivityFilter filter : {ActivityFilter{}, ActivityFilter{1.5, 2.5}}) {
    split_joints(o.data(), b.data(), static_cast<int>(o.size()), filter, got.data());
    double activity = 0.0, expression = 0.0, mechanics = 0.0, recomposed = 0.0;
    for (std::size_t i = 0; i < o.size(); ++i) {
      const JointLayers want = reference_split(o[i], b[i], filter.gain, filter.exponent);
      activity = std::max(activity, std::abs(got[i].activity - want.activity));
      // Both from the same canonical E, so the signs agree and components compare directly.
      expression = std::max(expression, (got[i].expression.coeffs() - want.expression.coeffs()).cwiseAbs().maxCoeff());
      mechanics = std::max(mechanics, (got[i].mechanics.coeffs() - want.mechanics.coeffs()).cwiseAbs().maxCoeff());
      recomposed = std::max(recomposed, ((got[i].expression * got[i].mechanics).coeffs() - o[i].coeffs()).cwiseAbs().maxCoeff());
      // One joint alone gives the same bits as inside a block.
      const JointLayers single = split_joint(o[i], b[i], filter);
      ASSERT_EQ(single.activity, got[i].activity) << i;
      ASSERT_EQ(single.expression.coeffs(), got[i].expression.coeffs()) << i;
    }
    EXPECT_LT(activity, 1e-13);
    EXPECT_LT(expression, 1e-13);
    EXPECT_LT(mechanics, 1e-13);
    EXPECT_LT(recomposed, 1e-14);
  }
}

struct SplitFixture {
  synth::CorpusClip a, b;
  ClipLayers la, lb;
};

// Two synthetic clips split with a random network (what the identities need is the algebra, not
// a good model).
SplitFixture two_splits() {
  synth::CorpusOptions o;
  o.neutral = 2;
  o.expressive = 2;
  o.seconds = 2.0;
  SplitFixture s{synth::make_corpus_clip(o, 2), synth::make_corpus_clip(o, 3), {}, {}};
  Result<Decoupler> d = Decoupler::from_bytes(encode_model(random_model(16)), "r.dcm");
  EXPECT_TRUE(d.ok()) << d.message();
  s.la = d.value().split(s.a.original, "a").value();
  s.lb = d.value().split(s.b.original, "b").value();
  return s;
}

double max_angle(const Clip& x, const Clip& y) {
  double worst = 0.0;
  for (int f = 0; f < x.num_frames; ++f)
    for (int j = 0; j < x.num_joints(); ++j) worst = std::max(worst, angle_between(x.rotation(f, j), y.rotation(f, j)));
  return worst;
}

// ---- live decoupling ------------------------------------------------------------------------------

// Frame by frame, a LiveDecoupler given the offline floor reproduces the offline split of the whole
// clip (the only difference is gemv against gemm rounding in the network).
void expect_live_equals_offline(const Decoupler& d, const Clip& clip, const std::string& name) {
  Result<ClipLayers> offline = d.split(clip, name);
  ASSERT_TRUE(offline.ok()) << offline.message();
  const double floor = estimate_floor_height(clip, d.model().features);
  Result<LiveDecoupler> live = LiveDecoupler::create(d, clip.skeleton, clip.frame_time, floor, ActivityFilter{}, name);
  ASSERT_TRUE(live.ok()) << live.message();
  const int joints = clip.num_joints();
  std::vector<Quat> mechanics(joints), expression(joints);
  double worst_mechanics = 0.0, worst_expression = 0.0;
  for (int f = 0; f < clip.num_frames; ++f) {
    live.value().push(&clip.rotations[static_cast<std::size_t>(f) * joints],
                      clip.translations.data() + static_cast<std::size_t>(f) * clip.num_translated, mechanics.data(), expression.data());
    for (int j = 0; j < joints; ++j) {
      worst_mechanics = std::max(worst_mechanics, angle_between(mechanics[j], offline.value().mechanics.rotation(f, j)));
      worst_expression = std::max(worst_expression, angle_between(expression[j], offline.value().expression.rotation(f, j)));
    }
  }
  EXPECT_LT(worst_mechanics, 1e-5) << name;
  EXPECT_LT(worst_expression, 1e-5) << name;
  EXPECT_EQ(live.value().frames(), clip.num_frames);
}

TEST(LiveDecoupler, EqualsTheOfflineSplitOnSyntheticClips) {
  const Decoupler d = Decoupler::from_bytes(encode_model(random_model(16)), "r.dcm").value();
  synth::CorpusOptions o;
  o.neutral = 2;
  o.expressive = 2;
  o.seconds = 3.0;
  for (int i = 0; i < 4; ++i) {
    const synth::CorpusClip c = synth::make_corpus_clip(o, i);
    expect_live_equals_offline(d, c.original, c.name);
  }
}

TEST(LiveDecoupler, EqualsTheOfflineSplitOnRealClips) {
  const std::vector<std::string> clips = testing::real_clips("expressive");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  const Decoupler d = Decoupler::from_bytes(encode_model(random_model(16)), "r.dcm").value();
  for (std::size_t i = 0; i < std::min<std::size_t>(3, clips.size()); ++i) {
    Result<Clip> clip = read_bvh(clips[i]);
    ASSERT_TRUE(clip.ok()) << clip.message();
    expect_live_equals_offline(d, clip.value(), clips[i]);
  }
}

TEST(LiveDecoupler, FloorFromTheFirstFrameAndAgainAfterReset) {
  const Decoupler d = Decoupler::from_bytes(encode_model(random_model(8)), "r.dcm").value();
  synth::CorpusOptions o;
  o.seconds = 2.0;
  Clip clip = synth::make_corpus_clip(o, 1).original;
  for (Eigen::Vector3d& t : clip.translations) t.y() += 7.0;  // the capture's floor at y = 7
  Result<LiveDecoupler> live = LiveDecoupler::create(d, clip.skeleton, clip.frame_time, std::nullopt, ActivityFilter{}, "s");
  ASSERT_TRUE(live.ok()) << live.message();
  EXPECT_TRUE(std::isnan(live.value().floor_height()));
  const int joints = clip.num_joints();
  std::vector<Quat> out(joints);
  std::vector<Eigen::Vector3d> p(joints);
  std::vector<Quat> q(joints);
  auto first_frame_toe = [&](int f) {
    forward_kinematics_frame(clip, f, p.data(), q.data());
    return FloorContact(clip.skeleton, d.model().features).height(p.data());
  };
  live.value().push(&clip.rotations[0], &clip.translations[0], out.data(), nullptr);
  EXPECT_DOUBLE_EQ(live.value().floor_height(), first_frame_toe(0));
  EXPECT_NEAR(live.value().floor_height(), 7.0 + estimate_floor_height(synth::make_corpus_clip(o, 1).original, d.model().features), 3.0);
  live.value().reset();
  EXPECT_TRUE(std::isnan(live.value().floor_height()));
  live.value().push(&clip.rotations[30 * static_cast<std::size_t>(joints)], &clip.translations[30 * clip.num_translated], nullptr,
                    out.data());
  EXPECT_DOUBLE_EQ(live.value().floor_height(), first_frame_toe(30));
  EXPECT_EQ(live.value().frames(), 1);
}

TEST(LiveDecoupler, RefusesAnotherSkeletonAndDoesNotAllocate) {
  const Decoupler d = Decoupler::from_bytes(encode_model(random_model(300)), "r.dcm").value();
  Skeleton other = synth::make_cmu_skeleton(synth::ActorShape{});
  other.joints[5].name = "Knee";
  Result<LiveDecoupler> refused = LiveDecoupler::create(d, other, 1.0 / 60, 0.0, ActivityFilter{}, "live");
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("live: error: the clip's skeleton is not the model's: 'Knee' where the model has"), std::string::npos)
      << refused.message();
  EXPECT_FALSE(
      LiveDecoupler::create(d, synth::make_cmu_skeleton(synth::ActorShape{}), 1.0 / 60, std::nan(""), ActivityFilter{}, "live").ok());

  synth::CorpusOptions o;
  o.seconds = 2.0;
  const Clip clip = synth::make_corpus_clip(o, 1).original;
  Result<LiveDecoupler> live = LiveDecoupler::create(d, clip.skeleton, clip.frame_time, std::nullopt, ActivityFilter{}, "live");
  ASSERT_TRUE(live.ok()) << live.message();
  const int joints = clip.num_joints();
  std::vector<Quat> mechanics(joints), expression(joints);
  live.value().push(&clip.rotations[0], &clip.translations[0], mechanics.data(), expression.data());  // warm up
  g_allocations = 0;
  g_counting = true;
  for (int f = 1; f < 100; ++f)
    live.value().push(&clip.rotations[static_cast<std::size_t>(f) * joints],
                      &clip.translations[static_cast<std::size_t>(f) * clip.num_translated], mechanics.data(), expression.data());
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 0);
}

TEST(Layers, SplitThenRecomposeGivesTheClip) {
  const SplitFixture s = two_splits();
  EXPECT_LT(max_angle(mix(s.la, s.la), s.a.original), 1e-5);
  Clip recomposed = s.la.mechanics;
  for (int f = 0; f < recomposed.num_frames; ++f)
    for (int j = 1; j < recomposed.num_joints(); ++j)
      recomposed.rotation(f, j) = s.la.expression.rotation(f, j) * s.la.mechanics.rotation(f, j);
  EXPECT_LT(max_angle(recomposed, s.a.original), 1e-5);
  EXPECT_EQ(recomposed.root_position(5), s.a.original.root_position(5));
}

TEST(Layers, ModulateWithGainOneIsTheInput) {
  const SplitFixture s = two_splits();
  EXPECT_LT(max_angle(modulate(s.la, 1.0), s.a.original), 1e-5);
  EXPECT_LT(max_angle(modulate(s.la, 0.0), s.la.mechanics), 1e-9);
  EXPECT_GT(max_angle(modulate(s.la, 1.5), s.a.original), 1e-3);
}

TEST(Layers, MixOfAClipWithItselfIsTheInput) {
  const SplitFixture s = two_splits();
  EXPECT_LT(max_angle(mix(s.lb, s.lb), s.b.original), 1e-5);
}

TEST(Layers, ModulatingSomeJointsLeavesTheOthersAsTheyWere) {
  const SplitFixture s = two_splits();
  const Skeleton& sk = s.la.mechanics.skeleton;
  Result<JointControl> c = read_joint_control(sk, s.la.global_joints, "left_arm,head", "1.5", 1.0, 0.0, 4.0);
  ASSERT_TRUE(c.ok()) << c.message();
  const Clip part = modulate(s.la, c.value()), whole = modulate(s.la, 1.5);
  for (int j = 0; j < sk.size(); ++j) {
    double to_input = 0;
    bool as_whole = true;
    for (int f = 0; f < part.num_frames; ++f) {
      to_input = std::max(to_input, angle_between(part.rotation(f, j), s.a.original.rotation(f, j)));
      as_whole = as_whole && part.rotation(f, j).coeffs() == whole.rotation(f, j).coeffs();
    }
    if (c.value().edited[j]) {
      EXPECT_TRUE(as_whole) << sk.joints[j].name;  // the same arithmetic as the whole-body edit
    } else {
      EXPECT_LT(to_input, 1e-9) << sk.joints[j].name;  // E* B' = O (the CLI then copies O bit for bit)
    }
  }
  // Gains of 1 everywhere are the plain command, bit for bit.
  Result<JointControl> ones = read_joint_control(sk, s.la.global_joints, "", "arms=1,*=1", 1.0, 0.0, 4.0);
  ASSERT_TRUE(ones.ok());
  EXPECT_EQ(modulate(s.la, ones.value()).rotations, modulate(s.la, 1.0).rotations);
  EXPECT_EQ(mix(s.la, {{&s.lb, 1.0}}, ones.value()).rotations, mix(s.la, s.lb).rotations);
}

TEST(Layers, MixingSomeJointsKeepsTheMechanicsClipsOwnPoseElsewhere) {
  const SplitFixture s = two_splits();
  const Skeleton& sk = s.la.mechanics.skeleton;
  Result<JointControl> c = read_joint_control(sk, s.la.global_joints, "right_arm", "", 1.0, 0.0, 4.0);
  ASSERT_TRUE(c.ok()) << c.message();
  const Clip part = mix(s.la, {{&s.lb, 1.0}}, c.value()), whole = mix(s.la, s.lb);
  for (int j = 0; j < sk.size(); ++j)
    for (int f = 0; f < part.num_frames; ++f) {
      const Quat& want = c.value().edited[j] ? whole.rotation(f, j) : s.a.original.rotation(f, j);
      ASSERT_LT(angle_between(part.rotation(f, j), want), 1e-9) << sk.joints[j].name << " frame " << f;
    }
  // A gain scales the mixed-in expression: 0 leaves B'_a on the edited joints.
  Result<JointControl> zero = read_joint_control(sk, s.la.global_joints, "right_arm", "0", 1.0, 0.0, 4.0);
  ASSERT_TRUE(zero.ok());
  const Clip none = mix(s.la, {{&s.lb, 1.0}}, zero.value());
  const int elbow = sk.find("RightForeArm");
  for (int f = 0; f < none.num_frames; ++f) EXPECT_LT(angle_between(none.rotation(f, elbow), s.la.mechanics.rotation(f, elbow)), 1e-12);
}

TEST(Layers, AWeightedMixOfExpressionSources) {
  const SplitFixture s = two_splits();
  const JointControl all = JointControl::all(s.la.mechanics.num_joints(), s.la.global_joints);
  // Weights 1, 0 are the single-source mix; equal sources give that source's mix.
  EXPECT_EQ(mix(s.la, {{&s.lb, 1.0}, {&s.la, 0.0}}, all).rotations, mix(s.la, s.lb).rotations);
  EXPECT_LT(max_angle(mix(s.la, {{&s.lb, 0.5}, {&s.lb, 0.5}}, all), mix(s.la, s.lb)), 1e-12);
  // 70/30 of two sources: per joint, the expression is the slerp 30% of the way from the first's
  // E* to the second's.
  const Clip blended = mix(s.la, {{&s.la, 0.7}, {&s.lb, 0.3}}, all);
  double worst = 0, moved = 0;
  for (int f = 0; f < blended.num_frames; ++f)
    for (int j = 1; j < blended.num_joints(); ++j) {
      const Quat e = quat_slerp(s.la.expression.rotation(f, j), s.lb.expression.rotation(f, j), 0.3);
      worst = std::max(worst, angle_between(blended.rotation(f, j), e * s.la.mechanics.rotation(f, j)));
      moved = std::max(moved, angle_between(blended.rotation(f, j), s.a.original.rotation(f, j)));
    }
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(moved, 1e-3);
}

TEST(Layers, BlendWithEqualWindowsIsTheNaiveBlend) {
  const SplitFixture s = two_splits();
  const Clip async = blend(s.la, s.lb, 0.5, 1.5, 0.5, 1.5, false);
  const Clip naive = blend(s.la, s.lb, 0.5, 1.5, 0.0, 0.0, true);
  EXPECT_LT(max_angle(async, naive), 1e-6);
  // Before the windows it is A, after them B: every joint, the root and hips too.
  const Clip shifted = blend(s.la, s.lb, 0.2, 0.6, 1.0, 1.6, false);
  const int last = shifted.num_frames - 1;
  EXPECT_LT((shifted.root_position(0) - s.a.original.root_position(0)).norm(), 1e-9);
  EXPECT_LT((shifted.root_position(last) - s.b.original.root_position(last)).norm(), 1e-9);
  for (int j = 0; j < shifted.num_joints(); ++j) {
    EXPECT_LT(angle_between(shifted.rotation(0, j), s.a.original.rotation(0, j)), 1e-5) << j;
    EXPECT_LT(angle_between(shifted.rotation(last, j), s.b.original.rotation(last, j)), 1e-5) << j;
    // Between the windows: B's mechanics with A's expression (B's root and hips).
    const int mid = static_cast<int>(0.8 / shifted.frame_time);
    const bool global = std::find(s.la.global_joints.begin(), s.la.global_joints.end(), j) != s.la.global_joints.end();
    const Quat want = global ? s.b.original.rotation(mid, j) : s.la.expression.rotation(mid, j) * s.lb.mechanics.rotation(mid, j);
    EXPECT_LT(angle_between(shifted.rotation(mid, j), want), 1e-5) << j;
  }
}

TEST(Decoupler, RefusesAnotherSkeletonNamingTheJoints) {
  Result<Decoupler> d = Decoupler::from_bytes(encode_model(random_model()), "r.dcm");
  ASSERT_TRUE(d.ok());
  Skeleton s = synth::make_cmu_skeleton(synth::ActorShape{});
  s.joints[16].name = "Skull";
  const Status st = d.value().check_skeleton(s, "clip.bvh");
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("clip.bvh: error: the clip's skeleton is not the model's: 'Skull' where the model has 'Head'"),
            std::string::npos)
      << st.message();
  // Another actor's bone lengths on the same hierarchy are fine.
  synth::ActorShape tall;
  tall.stature_cm = 190;
  EXPECT_TRUE(d.value().check_skeleton(synth::make_cmu_skeleton(tall), "tall.bvh").ok());
}

}  // namespace
}  // namespace decouple
