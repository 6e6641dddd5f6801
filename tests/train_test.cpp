// Training: module shapes and names, corruption statistics, scaled conjugate gradient on known
// problems and against L-BFGS, each stage on tiny data, config errors, determinism, non-finite loss,
// and resume after SIGKILL.

#include "core/file_io.h"
#include "core/text.h"
#include "cross_validation.h"
#include "data/dataset.h"
#include "data_parts.h"
#include "modules.h"
#include "motion/bvh.h"
#include "optimizers.h"
#include "run_lock.h"
#include "runtime/decoupler.h"
#include "runtime_info.h"
#include "style_classifier.h"
#include "sweep.h"
#include "synth/corpus.h"
#include "test_support.h"
#include "trainer.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

extern char** environ;

namespace decouple::train {
namespace {

namespace fs = std::filesystem;

TEST(Modules, ShapesAndStableNames) {
  torch::manual_seed(0);
  DenoisingAutoencoder ae(AutoencoderOptions{120, 50});
  const torch::Tensor x = torch::rand({7, 120});
  EXPECT_EQ(ae->encode(x).sizes(), (std::vector<int64_t>{7, 50}));
  EXPECT_EQ(ae->forward(x).sizes(), (std::vector<int64_t>{7, 120}));
  EXPECT_LE(ae->encode(x).abs().max().item<float>(), 1.0f);  // tanh codes
  std::vector<std::string> names;
  for (const auto& p : ae->named_parameters()) names.push_back(p.key());
  EXPECT_EQ(names, (std::vector<std::string>{"encoder.weight", "encoder.bias", "decoder.weight", "decoder.bias"}));

  CorrelationNet corr(CorrelationOptions{19, 30, 50});
  EXPECT_EQ(corr->forward(torch::rand({5, 19})).sizes(), (std::vector<int64_t>{5, 50}));
  StackedNet stacked(corr, ae);
  names.clear();
  for (const auto& p : stacked->named_parameters()) names.push_back(p.key());
  EXPECT_EQ(names,
            (std::vector<std::string>{"input.weight", "input.bias", "hidden.weight", "hidden.bias", "decoder.weight", "decoder.bias"}));
  // Initialised from the parts: the same function as decoder(correlation(features)).
  const torch::Tensor f = torch::rand({4, 19});
  EXPECT_TRUE(torch::allclose(stacked->forward(f), ae->decode(corr->forward(f))));
  // A copy, not shared weights: training the stack leaves the parts alone.
  torch::NoGradGuard no_grad;
  stacked->decoder->weight.add_(1.0);
  EXPECT_FALSE(torch::allclose(stacked->forward(f), ae->decode(corr->forward(f))));
}

TEST(Modules, CorruptionStatistics) {
  torch::manual_seed(3);
  const torch::Tensor ones = torch::ones({400, 250});
  const double dropped = (corrupt(ones, Corruption{CorruptionKind::kMask, 0.25}) == 0).to(torch::kFloat64).mean().item<double>();
  EXPECT_NEAR(dropped, 0.25, 0.005);
  const torch::Tensor noisy = corrupt(torch::zeros({400, 250}), Corruption{CorruptionKind::kGaussian, 0.2});
  EXPECT_NEAR(noisy.mean().item<double>(), 0.0, 0.005);
  EXPECT_NEAR(noisy.std().item<double>(), 0.2, 0.005);
  EXPECT_TRUE(torch::equal(corrupt(ones, Corruption{CorruptionKind::kNone, 0.5}), ones));
}

TEST(Modules, JointAngleError) {
  const torch::Tensor truth = torch::tensor({1.0, 0.0, 0.0, 0.0}).reshape({1, 4});
  const double c = std::cos(0.25), s = std::sin(0.25);                                 // 30 degrees... angle 0.5 rad
  const torch::Tensor pred = torch::tensor({2 * c, 2 * s, 0.0, 0.0}).reshape({1, 4});  // unnormalised on purpose
  EXPECT_NEAR(mean_joint_angle_error_deg(pred, truth), 0.5 * 180 / M_PI, 1e-4);
  EXPECT_NEAR(mean_joint_angle_error_deg(-truth, truth), 0.0, 1e-3);  // q and -q are one rotation
}

TEST(Scg, FindsTheMinimumOfAQuadratic) {
  torch::manual_seed(1);
  const int n = 12;
  const torch::Tensor m = torch::randn({n, n}, torch::kFloat64);
  const torch::Tensor a = m.mm(m.t()) + n * torch::eye(n, torch::kFloat64);  // SPD, condition ~ 4
  const torch::Tensor b = torch::randn({n}, torch::kFloat64);
  Objective f = [&](const torch::Tensor& w, torch::Tensor* g) {
    if (g) *g = a.mv(w) - b;
    return (0.5 * w.dot(a.mv(w)) - b.dot(w)).item<double>();
  };
  ScaledConjugateGradient scg(f, torch::zeros({n}, torch::kFloat64));
  for (int i = 0; i < 200 && scg.gradient_norm() > 1e-10; ++i) scg.step();
  const torch::Tensor exact = std::get<0>(torch::linalg_solve_ex(a, b));
  EXPECT_LT((scg.weights() - exact).abs().max().item<double>(), 1e-8);
}

TEST(Scg, FindsTheMinimumOfRosenbrock) {
  Objective f = [](const torch::Tensor& w, torch::Tensor* g) {
    const double x = w[0].item<double>(), y = w[1].item<double>();
    if (g) *g = torch::tensor({-2 * (1 - x) - 400 * x * (y - x * x), 200 * (y - x * x)}, torch::kFloat64);
    return (1 - x) * (1 - x) + 100 * (y - x * x) * (y - x * x);
  };
  ScaledConjugateGradient scg(f, torch::tensor({-1.2, 1.0}, torch::kFloat64));
  int iterations = 0;
  for (; iterations < 5000 && scg.gradient_norm() > 1e-9; ++iterations) scg.step();
  EXPECT_NEAR(scg.weights()[0].item<double>(), 1.0, 1e-4) << iterations << " iterations";
  EXPECT_NEAR(scg.weights()[1].item<double>(), 1.0, 1e-4);
  EXPECT_LT(scg.loss(), 1e-8);
}

TEST(Scg, RejectsNonFiniteSteps) {
  // A bowl whose loss is NaN beyond |w| > 2: SCG must never move there.
  Objective f = [](const torch::Tensor& w, torch::Tensor* g) {
    if (g) *g = 2 * (w - 1.5);
    const double r = w.norm().item<double>();
    return r > 2.0 ? std::nan("") : (w - 1.5).pow(2).sum().item<double>();
  };
  ScaledConjugateGradient scg(f, torch::tensor({0.0, 0.0}, torch::kFloat64), 5e-5, 1e-9);
  for (int i = 0; i < 100; ++i) {
    scg.step();
    ASSERT_LE(scg.weights().norm().item<double>(), 2.0 + 1e-12);
    ASSERT_TRUE(std::isfinite(scg.loss()));
  }
  EXPECT_LT(scg.loss(), 0.33);  // the best inside the disc: sqrt(2)*1.5 - 2 away from the centre
}

TEST(Scg, MatchesLbfgsOnASmallNetwork) {
  torch::manual_seed(5);
  const torch::Tensor x = torch::rand({256, 6}) * 2 - 1;
  const torch::Tensor y = torch::sin(x.sum(1, true)) * 0.5;
  auto make = [] {
    torch::manual_seed(11);
    return torch::nn::Sequential(torch::nn::Linear(6, 16), torch::nn::Tanh(), torch::nn::Linear(16, 1));
  };
  torch::nn::Sequential a = make(), b = make();
  Objective f = [&](const torch::Tensor& w, torch::Tensor* g) {
    set_flat_parameters(*a, w);
    a->zero_grad();
    const torch::Tensor loss = torch::mse_loss(a->forward(x), y);
    if (g) {
      loss.backward();
      *g = flat_gradients(*a);
    }
    return loss.item<double>();
  };
  ScaledConjugateGradient scg(f, flat_parameters(*a));
  for (int i = 0; i < 300; ++i) scg.step();
  torch::optim::LBFGS lbfgs(b->parameters(), torch::optim::LBFGSOptions(1).max_iter(300).line_search_fn("strong_wolfe"));
  auto closure = [&] {
    lbfgs.zero_grad();
    torch::Tensor loss = torch::mse_loss(b->forward(x), y);
    loss.backward();
    return loss;
  };
  lbfgs.step(closure);
  const double scg_loss = scg.loss();
  const double lbfgs_loss = torch::mse_loss(b->forward(x), y).item<double>();
  const double start = torch::mse_loss(make()->forward(x), y).item<double>();
  std::printf("small network: start %.3g, SCG %.3g, L-BFGS %.3g (300 iterations each)\n", start, scg_loss, lbfgs_loss);
  EXPECT_LT(scg_loss, start / 20);
  EXPECT_LT(scg_loss, 3.0 * lbfgs_loss + 1e-6);
}

// ---- whole experiments on tiny data ---------------------------------------------------------------

std::string tiny_config(const std::string& dir, const std::string& optimizer = "adam", int epochs = 12) {
  std::ostringstream y;
  y << "data:\n  cache_dir: ''\n  split: {by: frame}\n  neutral:\n    frame_rate: 30\n    synthetic: {seed: 2, neutral: 4, expressive: 2, "
       "seconds: 3, "
       "fps: 30, actors: 2, take: neutral}\n"
       "  unlabeled:\n    frame_rate: 30\n    synthetic: {seed: 2, neutral: 4, expressive: 2, seconds: 3, fps: 30, actors: 2}\n"
       "network: {hidden: 16, correlation_hidden: 16, corruption: {kind: mask, level: 0.1}}\n"
       "stages:\n";
  for (const char* s : {"autoencoder", "correlation", "finetune"})
    y << "  " << s << ": {optimizer: " << optimizer << ", learning_rate: 0.01, epochs: " << epochs << ", batch_size: 32, patience: 100}\n";
  y << "run: {seed: 4, threads: 1, output: '" << dir << "', name: tiny}\n";
  const std::string path = dir + "/tiny.yaml";
  fs::create_directories(dir);
  EXPECT_TRUE(write_file_atomically(path, y.str()).ok());
  return path;
}

ExperimentConfig load(const std::string& path, const std::vector<std::string>& sets = {}) {
  Result<ExperimentConfig> c = load_experiment(path, sets);
  EXPECT_TRUE(c.ok()) << c.message();
  return c.value();
}

// First-epoch training MSE of a stage, from metrics.jsonl.
double first_train_mse(const std::string& run, const std::string& stage) {
  std::ifstream in(run + "/metrics.jsonl");
  for (std::string line; std::getline(in, line);) {
    const nlohmann::json m = nlohmann::json::parse(line);
    if (m.at("stage") == stage && m.at("epoch") == 1) return m.at("train_mse").get<double>();
  }
  return std::nan("");
}

TEST(Stages, EachStageLowersItsLossOnTinyData) {
  // L-BFGS too: its checkpoint once failed to write (undefined tensors in its state).
  for (const std::string optimizer : {"adam", "scg", "lbfgs"}) {
    const std::string dir = testing::temp_path("tiny_" + optimizer);
    const ExperimentConfig c = load(tiny_config(dir, optimizer, optimizer == "adam" ? 12 : 40));
    const std::vector<StageResult> r = run_experiment(c, TrainOptions{});
    ASSERT_EQ(r.size(), 3u);
    for (const StageResult& s : r) {
      const std::string stage = enum_name(s.stage);
      const double first = first_train_mse(run_folder(c), stage);
      std::printf("%s %s: first-epoch train MSE %.4g -> final %.4g (test %.4g)\n", optimizer.c_str(), stage.c_str(), first, s.train_mse,
                  s.test_mse);
      // Stated factors: each stage at least halves its loss (the fine-tune starts from trained parts).
      EXPECT_LT(s.train_mse, first / (s.stage == Stage::kFinetune ? 1.2 : 2.0)) << optimizer << " " << stage;
      EXPECT_TRUE(std::isfinite(s.test_mse));
    }
    EXPECT_TRUE(std::isfinite(r[0].test_angle_deg));
    EXPECT_TRUE(std::isfinite(r[2].test_angle_deg));
    for (const char* f : {"config.yaml", "metrics.jsonl", "summary.json", "autoencoder.pt", "correlation.pt", "finetune.pt"})
      EXPECT_TRUE(fs::exists(run_folder(c) + "/" + f)) << f;
    // The resolved config loads again and names the same run.
    const ExperimentConfig again = load(run_folder(c) + "/config.yaml");
    EXPECT_EQ(again.to_yaml(), c.to_yaml());
  }
}

TEST(Stages, SameSeedSameMetrics) {
  const std::string a = testing::temp_path("det_a"), b = testing::temp_path("det_b");
  const auto ra = run_experiment(load(tiny_config(a, "adam", 4)), TrainOptions{});
  const auto rb = run_experiment(load(tiny_config(b, "adam", 4)), TrainOptions{});
  ASSERT_EQ(ra.size(), rb.size());
  for (std::size_t i = 0; i < ra.size(); ++i) {
    EXPECT_EQ(ra[i].test_mse, rb[i].test_mse) << enum_name(ra[i].stage);
    EXPECT_EQ(ra[i].train_mse, rb[i].train_mse) << enum_name(ra[i].stage);
  }
}

TEST(BalanceSubjects, EveryPersonsRowsWeighAlike) {
  PreparedSet set;
  set.frames = 40;
  set.clips.push_back({"neutral/02_01.bvh", 0, 10, 30.0, 1.7, 0.0});
  set.clips.push_back({"neutral/16_01.bvh", 10, 20, 30.0, 1.7, 0.0});
  set.clips.push_back({"neutral/16_02.bvh", 30, 10, 30.0, 1.7, 0.0});
  std::vector<std::int64_t> rows(40);
  for (int i = 0; i < 40; ++i) rows[i] = i;
  const std::vector<float> w = subject_weights(set, rows);
  // 10 rows of 02 and 30 of 16: each person's rows sum to 20, the mean weight is 1.
  EXPECT_FLOAT_EQ(w[0], 2.0f);
  EXPECT_FLOAT_EQ(w[15], 40.0f / 60.0f);
  EXPECT_FLOAT_EQ(w[35], 40.0f / 60.0f);
  double sum = 0.0;
  for (float x : w) sum += x;
  EXPECT_NEAR(sum / 40.0, 1.0, 1e-6);
}

TEST(ValidationPart, IsCutTheWayTheTestPartWas) {
  // Five people, two clips each (one with its mirror copy), 10 frames a clip; 02's clips are the
  // test part. By subject the validation part is whole people: every clip of a person on one
  // side. By clip it is whole clips with their copies. By frame it is a share of the frames.
  PreparedSet set;
  int frame = 0;
  for (const std::string person : {"02", "07", "08", "13", "16"})
    for (const std::string take : {"_01.bvh", "_02.bvh", "_02.bvh#mirrored"}) {
      set.clips.push_back({"neutral/" + person + take, frame, 10, 30.0, 1.7, 0.0});
      frame += 10;
    }
  set.frames = frame;
  set.is_test.assign(frame, false);
  std::fill(set.is_test.begin(), set.is_test.begin() + 30, true);
  const auto side_of = [&set](const Parts& p, std::size_t clip) {
    const std::int64_t first = set.clips[clip].first_frame;
    const bool in_validation = std::binary_search(p.validation.begin(), p.validation.end(), first);
    const bool in_train = std::binary_search(p.train.begin(), p.train.end(), first);
    EXPECT_NE(in_validation, in_train) << set.clips[clip].source;
    return in_validation;
  };
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const Parts people = split_rows(set, 0.25, SplitBy::kSubject, seed);
    EXPECT_EQ(people.test.size(), 30u);
    EXPECT_EQ(people.validation.size(), 30u) << "one of four people (0.25 of them), all three clips";
    for (std::size_t c = 3; c < set.clips.size(); c += 3) {
      EXPECT_EQ(side_of(people, c), side_of(people, c + 1)) << set.clips[c].source;
      EXPECT_EQ(side_of(people, c + 1), side_of(people, c + 2)) << set.clips[c].source;
    }
    const Parts clips = split_rows(set, 0.25, SplitBy::kClip, seed);
    EXPECT_EQ(clips.test.size(), 30u);
    std::size_t validation_clips = 0;
    for (std::size_t c = 3; c < set.clips.size(); ++c) validation_clips += side_of(clips, c) ? 1 : 0;
    for (std::size_t c = 4; c < set.clips.size(); c += 3) EXPECT_EQ(side_of(clips, c), side_of(clips, c + 1)) << "a copy with its clip";
    EXPECT_GE(validation_clips, 2u);
    EXPECT_LE(validation_clips, 4u) << "2 of the 8 clips, each with its copy or not";
    const Parts frames = split_rows(set, 0.25, SplitBy::kFrame, seed);
    EXPECT_EQ(frames.validation.size(), 30u) << "a quarter of the 120 training frames";
    EXPECT_EQ(frames.train.size() + frames.validation.size(), 120u);
  }
  // data.split.validation_by: "test" follows the test part's cut, the others name their own.
  SplitSpec split;
  EXPECT_EQ(split.validation(), SplitBy::kClip);
  split.by = SplitBy::kSubject;
  EXPECT_EQ(split.validation(), SplitBy::kSubject);
  split.validation_by = ValidationBy::kFrame;
  EXPECT_EQ(split.validation(), SplitBy::kFrame);
  split.by = SplitBy::kClip;
  split.validation_by = ValidationBy::kSubject;
  EXPECT_EQ(split.validation(), SplitBy::kSubject);
}

TEST(BalanceSubjects, OnePersonsDataTrainsAsWithout) {
  // The synthetic corpus is one "person" to clip_subject: every weight is 1 and the runs agree
  // bit for bit, with a mini-batch and a full-batch optimiser.
  for (const std::string optimizer : {"adam", "scg"}) {
    const std::string a = testing::temp_path("balance_off_" + optimizer), b = testing::temp_path("balance_on_" + optimizer);
    const auto off = run_experiment(load(tiny_config(a, optimizer, 3)), TrainOptions{});
    const auto on = run_experiment(load(tiny_config(b, optimizer, 3), {"data.balance_subjects=true"}), TrainOptions{});
    ASSERT_EQ(off.size(), on.size());
    for (std::size_t i = 0; i < off.size(); ++i) EXPECT_EQ(off[i].test_mse, on[i].test_mse) << optimizer << " " << enum_name(off[i].stage);
  }
}

std::string real_cv_config(const std::string& dir, const std::string& root);

TEST(BalanceSubjects, OnPeopleOfUnequalDataTheWeightsChangeTheTraining) {
  const std::vector<std::string> clips = testing::real_clips("neutral");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  const std::string a = testing::temp_path("people_off"), b = testing::temp_path("people_on");
  const auto off = run_experiment(load(real_cv_config(a, testing::data_dir())), TrainOptions{});
  const auto on = run_experiment(load(real_cv_config(b, testing::data_dir()), {"data.balance_subjects=true"}), TrainOptions{});
  ASSERT_EQ(off.size(), on.size());
  for (std::size_t i = 0; i < off.size(); ++i) EXPECT_NE(off[i].train_mse, on[i].train_mse) << enum_name(off[i].stage);
}

TEST(Stages, MinImprovementStopsAValidationLossThatOnlyCreepsDown) {
  const std::string a = testing::temp_path("creep_any"), b = testing::temp_path("creep_half");
  const std::vector<std::string> patience = {"stages.autoencoder.patience=2", "stages.correlation.patience=2",
                                             "stages.finetune.patience=2"};
  const auto any = run_experiment(load(tiny_config(a, "adam", 12), patience), TrainOptions{});
  std::vector<std::string> half = patience;
  for (const char* s : {"autoencoder", "correlation", "finetune"}) half.push_back(std::string("stages.") + s + ".min_improvement=0.5");
  const auto strict = run_experiment(load(tiny_config(b, "adam", 12), half), TrainOptions{});
  ASSERT_EQ(any.size(), strict.size());
  for (std::size_t i = 0; i < any.size(); ++i) {
    // Halving the best loss is rare after the first epoch: a stage then stops two checks later.
    EXPECT_LE(strict[i].epochs, any[i].epochs) << enum_name(strict[i].stage);
    EXPECT_LT(strict[i].epochs, 12) << enum_name(strict[i].stage);
  }
  EXPECT_LT(strict[0].epochs, any[0].epochs);
}

TEST(Stages, DropoutChangesMiniBatchTrainingAndNeedsAMiniBatchOptimiser) {
  const std::string a = testing::temp_path("dropout_off"), b = testing::temp_path("dropout_on");
  const auto off = run_experiment(load(tiny_config(a, "adam", 3)), TrainOptions{});
  const auto on = run_experiment(load(tiny_config(b, "adam", 3), {"network.dropout=0.3"}), TrainOptions{});
  EXPECT_EQ(off[0].test_mse, on[0].test_mse);  // the autoencoder has no dropout
  EXPECT_NE(off[1].test_mse, on[1].test_mse);
  EXPECT_NE(off[2].test_mse, on[2].test_mse);
  // The model file is the same network either way (inference uses every unit).
  EXPECT_EQ(load(b + "/tiny/config.yaml").network.dropout, 0.3);
  Result<ExperimentConfig> scg = load_experiment(tiny_config(testing::temp_path("dropout_scg"), "scg", 3), {"network.dropout=0.3"});
  ASSERT_FALSE(scg.ok());
  EXPECT_NE(scg.message().find("network.dropout: needs a mini-batch optimiser (adam, sgd) in the correlation stage, which uses scg"),
            std::string::npos)
      << scg.message();
}

TEST(Sweep, OneRunPerSizeThenTheTableAndAFinishedRunIsKept) {
  const std::string dir = testing::temp_path("sweep");
  SweepOptions o;
  o.config = tiny_config(dir, "adam", 2);
  o.hidden = {12, 6};
  o.gnuplot = "";  // the plot needs gnuplot; the table is what is checked here
  const std::string folder = run_sweep(o);
  EXPECT_EQ(folder, dir + "/tiny-sweep");
  std::ifstream csv(folder + "/sweep.csv");
  std::vector<std::string> lines;
  for (std::string line; std::getline(csv, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0].rfind("hidden,autoencoder_test_mse,autoencoder_test_angle_error_deg,autoencoder_epochs,autoencoder_seconds,", 0), 0u);
  // Each row is that size's own run: its summary's fine-tuned test MSE, and its network's size.
  for (int h : {12, 6}) {
    const std::string run = folder + "/h" + std::to_string(h);
    const ExperimentConfig c = load(run + "/config.yaml");
    EXPECT_EQ(c.network.hidden, h);
    EXPECT_EQ(c.network.correlation_hidden, h);
    const nlohmann::json summary = nlohmann::json::parse(std::ifstream(run + "/summary.json"));
    const double finetune = summary.at("stages").at(2).at("test_mse").get<double>();
    const std::string& row = lines[h == 12 ? 1 : 2];
    EXPECT_EQ(row.rfind(std::to_string(h) + ",", 0), 0u) << row;
    EXPECT_NE(row.find("," + number_text(finetune, 9) + ","), std::string::npos) << row;
  }
  std::ifstream md(folder + "/sweep.md");
  const std::string table((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(table.find("| 12 | "), std::string::npos);
  // Again: both runs are kept as they are; with another setting, the existing run is refused.
  const auto before = fs::last_write_time(folder + "/h12/summary.json");
  run_sweep(o);
  EXPECT_EQ(fs::last_write_time(folder + "/h12/summary.json"), before);
  o.sets = {"stages.autoencoder.epochs=3"};
  try {
    run_sweep(o);
    ADD_FAILURE() << "a run made with another config was reused";
  } catch (const TrainError& e) {
    EXPECT_NE(std::string(e.what()).find("/tiny-sweep/h12: error: this run was trained with another config"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(parse_sizes("300,,15"), TrainError);
  EXPECT_THROW(parse_sizes("300,300"), TrainError);
  EXPECT_EQ(parse_sizes("300,150,50,15"), (std::vector<int>{300, 150, 50, 15}));
}

TEST(StyleClassifier, AStyleOnTheArmIsRecognisedInUnseenContentAndNoStyleIsChance) {
  // Three contents (synthetic walk, run, turn) by one actor, each in three "styles": the left arm
  // held 0, 25 or 50 degrees further out. Layer O has the styles; layer "plain" is the same clips
  // without them, so its windows are alike across styles and exactly a third are right.
  const std::string dir = testing::temp_path("styles");
  fs::create_directories(dir);
  synth::CorpusOptions o;
  o.neutral = 10;
  o.expressive = 0;
  o.seconds = 3.0;
  o.actors = 1;
  std::string table = "file\tcontent\tstyle\tlayer\n";
  const char* styles[] = {"plain", "out", "far"};
  for (int program : {1, 2, 3}) {
    const Clip base = synth::make_corpus_clip(o, program).original;
    const int arm = base.skeleton.find("LeftArm");
    for (int k = 0; k < 3; ++k) {
      Clip styled = base;
      for (int f = 0; f < styled.num_frames; ++f)
        styled.rotation(f, arm) = (styled.rotation(f, arm) * quat_from_axis_angle(Axis::Z, k * 25.0 * kPi / 180.0)).normalized();
      const std::string name = std::to_string(program) + "_" + styles[k];
      ASSERT_TRUE(write_bvh(styled, dir + "/" + name + ".bvh").ok());
      ASSERT_TRUE(write_bvh(base, dir + "/" + name + "_plain.bvh").ok());
      table += name + ".bvh\tc" + std::to_string(program) + "\t" + styles[k] + "\tO\n";
      table += name + "_plain.bvh\tc" + std::to_string(program) + "\t" + styles[k] + "\tplain\n";
    }
  }
  ASSERT_TRUE(write_file_atomically(dir + "/styles.tsv", table).ok());
  Result<std::vector<StyleSample>> samples = read_style_table(dir + "/styles.tsv");
  ASSERT_TRUE(samples.ok()) << samples.message();
  StyleOptions options;
  options.epochs = 150;
  Result<std::vector<StyleAccuracy>> r = style_accuracy(samples.value(), dir, options, nullptr);
  ASSERT_TRUE(r.ok()) << r.message();
  ASSERT_EQ(r.value().size(), 2u);
  EXPECT_EQ(r.value()[0].layer, "O");
  EXPECT_GT(r.value()[0].within, 0.85);  // far above the third that chance gets
  EXPECT_EQ(r.value()[0].within_by_content.size(), 3u);
  EXPECT_NEAR(r.value()[0].chance, 1.0 / 3, 1e-12);
  EXPECT_NEAR(r.value()[1].within, 1.0 / 3, 1e-12);
  EXPECT_NEAR(r.value()[1].from_original, 1.0 / 3, 1e-12);
  // The same seed gives the same answer; tables with errors are named by line.
  EXPECT_EQ(style_accuracy(samples.value(), dir, options, nullptr).value()[0].within_by_content, r.value()[0].within_by_content);
  ASSERT_TRUE(write_file_atomically(dir + "/bad.tsv", "file\tcontent\tstyle\tlayer\na.bvh\twalk\n").ok());
  EXPECT_NE(read_style_table(dir + "/bad.tsv").message().find("bad.tsv:2: error: expected 4 tab-separated fields"), std::string::npos);
  // A table saved with CRLF line ends reads the same (its layer is "O", not "O\r").
  ASSERT_TRUE(write_file_atomically(dir + "/crlf.tsv", "file\tcontent\tstyle\tlayer\r\na.bvh\twalk\tsad\tO\r\n").ok());
  Result<std::vector<StyleSample>> crlf = read_style_table(dir + "/crlf.tsv");
  ASSERT_TRUE(crlf.ok()) << crlf.message();
  EXPECT_EQ(crlf.value()[0].layer, "O");
  // Issue 29: one content or one style is refused (they gave NaN, or "100 % (chance 100 %)").
  std::vector<StyleSample> one_content, one_style;
  for (const StyleSample& x : samples.value()) {
    if (x.content == samples.value()[0].content) one_content.push_back(x);
    if (x.style == samples.value()[0].style) one_style.push_back(x);
  }
  for (const auto* few : {&one_content, &one_style}) {
    Result<std::vector<StyleAccuracy>> refused = style_accuracy(*few, dir, options, nullptr);
    ASSERT_FALSE(refused.ok());
    EXPECT_NE(refused.message().find("style recognition needs at least 2 of each"), std::string::npos) << refused.message();
  }
}

TEST(Stages, LaterStageAloneNeedsItsParts) {
  const std::string dir = testing::temp_path("alone");
  const ExperimentConfig c = load(tiny_config(dir));
  TrainOptions o;
  o.stages = {Stage::kCorrelation};
  try {
    run_experiment(c, o);
    FAIL() << "expected an error";
  } catch (const TrainError& e) {
    EXPECT_NE(std::string(e.what()).find("stage 'correlation' needs the trained autoencoder"), std::string::npos) << e.what();
  }
}

TEST(Stages, NonFiniteLossStopsWithStageAndEpoch) {
  const std::string dir = testing::temp_path("nan");
  ExperimentConfig c = load(tiny_config(dir), {"stages.autoencoder.optimizer=sgd"});
  c.stage(Stage::kAutoencoder).learning_rate = 1e8;  // far past what a config accepts: the weights blow up
  try {
    run_experiment(c, TrainOptions{});
    FAIL() << "expected a non-finite loss";
  } catch (const TrainError& e) {
    EXPECT_NE(std::string(e.what()).find("stage autoencoder, epoch"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("not finite"), std::string::npos) << e.what();
  }
}

TEST(Config, ErrorsNameTheKey) {
  const std::string dir = testing::temp_path("cfg");
  const std::string path = tiny_config(dir);
  auto error = [&](const std::vector<std::string>& sets) {
    Result<ExperimentConfig> c = load_experiment(path, sets);
    return c.ok() ? std::string() : c.message();
  };
  EXPECT_NE(error({"stages.autoencoder.epoch=3"}).find("stages.autoencoder.epoch: unknown key (did you mean 'epochs'?)"),
            std::string::npos);
  EXPECT_NE(error({"stages.finetune.optimizer=rmsprop"}).find("stages.finetune.optimizer: must be one of adam, sgd, lbfgs, scg"),
            std::string::npos);
  EXPECT_NE(error({"network.hidden=0"}).find("network.hidden: must be in [1, 100000], found 0"), std::string::npos);
  EXPECT_NE(error({"run.threads=many"}).find("run.threads: expected a whole number, found 'many'"), std::string::npos);
  EXPECT_NE(error({"netwrk.hidden=3"}).find("netwrk: unknown key (did you mean 'network'?)"), std::string::npos);
  EXPECT_EQ(error({}), "");
}

// Runs the real decouple-train binary; returns its pid.
// The path of the log that spawn() writes its child's output to.
std::string slurp_log(const std::string& path) {
  Result<std::string> text = read_file(path);
  return text.ok() ? text.value() : "(" + path + " unreadable)";
}

const std::string& spawn_log() {
  static const std::string path = testing::temp_path("train.log");
  return path;
}

pid_t spawn(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  // The child's progress lines go to a log file, not into the test's output.
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 1, spawn_log().c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&files, 1, 2);
  pid_t pid = 0;
  EXPECT_EQ(posix_spawn(&pid, argv[0], &files, nullptr, argv.data(), environ), 0);
  posix_spawn_file_actions_destroy(&files);
  return pid;
}

int wait_for(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return status;
}

std::string stage_metrics(const std::string& summary_path) {
  Result<std::string> text = read_file(summary_path);
  EXPECT_TRUE(text.ok()) << summary_path;
  // Everything of each stage except wall time and throughput, which differ between runs.
  std::string out;
  const nlohmann::json summary = nlohmann::json::parse(text.ok() ? text.value() : "{\"stages\": []}");
  for (nlohmann::json stage : summary.at("stages")) {
    stage.erase("seconds");
    stage.erase("samples_per_second");
    out += stage.dump() + "\n";
  }
  return out;
}

TEST(Resume, KilledRunResumesToTheSameFinalMetrics) {
  const std::string bin = DECOUPLE_TRAIN_BIN;
  const std::string dir = testing::temp_path("resume");
  const std::string config = tiny_config(dir, "adam", 15);
  // The uninterrupted reference.
  ASSERT_EQ(wait_for(spawn({bin, config, "--set", "run.name=reference"})), 0);
  const std::string reference = stage_metrics(dir + "/reference/summary.json");
  ASSERT_NE(reference.find("finetune"), std::string::npos);
  // Kill another run with SIGKILL once metrics.jsonl has a random number of lines (1 to 40 of the
  // 45 epochs), then resume it.
  std::mt19937 rng(static_cast<unsigned>(std::chrono::steady_clock::now().time_since_epoch().count()));
  const int kill_after = std::uniform_int_distribution<int>(1, 40)(rng);
  const pid_t pid = spawn({bin, config, "--set", "run.name=killed"});
  const std::string metrics = dir + "/killed/metrics.jsonl";
  bool killed = false;
  for (int waited = 0; waited < 60000; waited += 2) {
    std::ifstream in(metrics);
    int lines = 0;
    for (std::string l; std::getline(in, l);) ++lines;
    if (lines >= kill_after) {
      kill(pid, SIGKILL);
      killed = true;
      break;
    }
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) break;  // finished before the chosen point
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (killed) {
    const int status = wait_for(pid);
    EXPECT_TRUE(WIFSIGNALED(status));
  }
  std::printf("killed after %d metric lines: %s\n", kill_after, killed ? "yes" : "no (it finished first)");
  ASSERT_EQ(wait_for(spawn({bin, "--resume", dir + "/killed"})), 0);
  EXPECT_EQ(stage_metrics(dir + "/killed/summary.json"), reference);
  // metrics.jsonl is whole again: one line per epoch of each stage.
  std::ifstream in(metrics);
  int lines = 0;
  for (std::string l; std::getline(in, l);) ++lines;
  EXPECT_EQ(lines, 45);
}

// ---- several ranks (train/distributed.h) -----------------------------------------------------------

// A free TCP port on loopback for the ranks to meet on.
int free_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t size = sizeof a;
  EXPECT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  EXPECT_EQ(getsockname(fd, reinterpret_cast<sockaddr*>(&a), &size), 0);
  close(fd);
  return ntohs(a.sin_port);
}

// Rank `rank` of `world` running `args`, meeting on `port`, its output in `log`.
pid_t spawn_rank(const std::vector<std::string>& args, int rank, int world, int port, const std::string& log,
                 const std::vector<std::string>& extra_env = {}) {
  std::vector<std::string> env = {"WORLD_SIZE=" + std::to_string(world), "RANK=" + std::to_string(rank),
                                  "LOCAL_WORLD_SIZE=" + std::to_string(world), "MASTER_ADDR=127.0.0.1",
                                  "MASTER_PORT=" + std::to_string(port)};
  env.insert(env.end(), extra_env.begin(), extra_env.end());
  // The rest of this process's environment, as the one-process runs get it: variables such as
  // OPENBLAS_CORETYPE choose other BLAS kernels, which round otherwise.
  for (char** e = environ; *e; ++e) {
    const std::string entry = *e;
    const std::string name = entry.substr(0, entry.find('='));
    const bool ours =
        name == "WORLD_SIZE" || name == "RANK" || name == "LOCAL_WORLD_SIZE" || name == "MASTER_ADDR" || name == "MASTER_PORT";
    const bool given = std::any_of(extra_env.begin(), extra_env.end(), [&](const std::string& x) { return x.rfind(name + "=", 0) == 0; });
    if (!ours && !given) env.push_back(entry);
  }
  std::vector<char*> argv, envp;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  for (const std::string& e : env) envp.push_back(const_cast<char*>(e.c_str()));
  envp.push_back(nullptr);
  posix_spawn_file_actions_t files;
  posix_spawn_file_actions_init(&files);
  posix_spawn_file_actions_addopen(&files, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&files, 1, 2);
  pid_t pid = 0;
  EXPECT_EQ(posix_spawn(&pid, argv[0], &files, nullptr, argv.data(), envp.data()), 0);
  posix_spawn_file_actions_destroy(&files);
  return pid;
}

// Two ranks on localhost, checking after every epoch that they hold the same weights
// (DECOUPLE_DIST_VERIFY=1 makes a difference an error), reach the one-process run's metrics: for
// the mini-batch optimiser (gradients summed per batch) and the full-batch ones (losses and
// gradients summed per evaluation, over chunks of 64 rows so that both ranks take some). The
// full-batch sums are the one process's to float32 rounding (whole chunks, summed in double).
TEST(Distributed, TwoRanksHoldIdenticalWeightsAndMatchOneProcess) {
  const std::string bin = DECOUPLE_TRAIN_BIN;
  for (const std::string optimizer : {"adam", "scg", "lbfgs"}) {
    SCOPED_TRACE(optimizer);
    const std::string dir = testing::temp_path("ranks-" + optimizer);
    const std::string config = tiny_config(dir, optimizer, 3);
    const std::vector<std::string> chunks = {"--set", "stages.autoencoder.chunk=64", "--set", "stages.correlation.chunk=64",
                                             "--set", "stages.finetune.chunk=64"};
    std::vector<std::string> alone = {bin, config, "--set", "run.name=one"};
    alone.insert(alone.end(), chunks.begin(), chunks.end());
    ASSERT_EQ(wait_for(spawn(alone)), 0) << slurp_log(spawn_log());
    const int port = free_port();
    std::vector<std::string> args = {bin, config, "--set", "run.name=two"};
    args.insert(args.end(), chunks.begin(), chunks.end());
    const pid_t r0 = spawn_rank(args, 0, 2, port, dir + "/rank0.log", {"DECOUPLE_DIST_VERIFY=1"});
    const pid_t r1 = spawn_rank(args, 1, 2, port, dir + "/rank1.log", {"DECOUPLE_DIST_VERIFY=1"});
    EXPECT_EQ(wait_for(r0), 0) << slurp_log(dir + "/rank0.log");
    EXPECT_EQ(wait_for(r1), 0) << slurp_log(dir + "/rank1.log");
    // Rank 0 wrote the run; its metrics are the one-process run's up to the order of the sums.
    const nlohmann::json one = nlohmann::json::parse(slurp_log(dir + "/one/summary.json"));
    const nlohmann::json two = nlohmann::json::parse(slurp_log(dir + "/two/summary.json"));
    ASSERT_EQ(one.at("stages").size(), 3u);
    ASSERT_EQ(two.at("stages").size(), 3u);
    double worst = 0.0;
    for (std::size_t i = 0; i < 3; ++i)
      for (const char* key : {"train_mse", "test_mse"})
        worst = std::max(worst, std::abs(one["stages"][i][key].get<double>() - two["stages"][i][key].get<double>()));
    EXPECT_LE(worst, 1e-4);
    std::printf("%s: largest difference from one process %.3g\n", optimizer.c_str(), worst);
  }
}

// --nproc starts the ranks itself; the run records them. A process that is a rank already refuses it.
TEST(Distributed, NprocStartsTheRanksOnThisMachine) {
  const std::string bin = DECOUPLE_TRAIN_BIN;
  const std::string dir = testing::temp_path("nproc");
  const std::string config = tiny_config(dir, "scg", 2);
  ASSERT_EQ(wait_for(spawn({bin, config, "--nproc", "2"})), 0) << slurp_log(spawn_log());
  const nlohmann::json summary = nlohmann::json::parse(slurp_log(dir + "/tiny/summary.json"));
  EXPECT_EQ(summary.at("ranks"), 2);
  EXPECT_EQ(summary.at("stages").size(), 3u);
  const int port = free_port();
  const pid_t pid = spawn_rank({bin, config, "--set", "run.name=again", "--nproc", "2"}, 0, 2, port, dir + "/again.log");
  const int status = wait_for(pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1);
  EXPECT_NE(slurp_log(dir + "/again.log").find("--nproc: error: WORLD_SIZE is set already"), std::string::npos)
      << slurp_log(dir + "/again.log");
}

// Rank 1 of two sent `signal` once training runs; rank 0 must stop with an error on its own
// (its timeout is `timeout` seconds) and never hang. Returns rank 0's log.
std::string rank_0_after_rank_1_gets(int signal, const std::string& name, int timeout) {
  const std::string bin = DECOUPLE_TRAIN_BIN;
  const std::string dir = testing::temp_path("ranks-" + name);
  const std::string config = tiny_config(dir, "adam", 100000);  // far longer than the test waits
  const int port = free_port();
  const std::vector<std::string> args = {bin, config, "--set", "run.name=" + name};
  const std::string env = "DECOUPLE_DIST_TIMEOUT=" + std::to_string(timeout);
  const pid_t r0 = spawn_rank(args, 0, 2, port, dir + "/rank0.log", {env});
  const pid_t r1 = spawn_rank(args, 1, 2, port, dir + "/rank1.log", {env});
  // Once training runs (rank 0 has written an epoch), rank 1 goes.
  const std::string metrics = dir + "/" + name + "/metrics.jsonl";
  for (int waited = 0; waited < 60000 && !fs::exists(metrics); waited += 10) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_TRUE(fs::exists(metrics)) << slurp_log(dir + "/rank0.log");
  kill(r1, signal);
  const auto start = std::chrono::steady_clock::now();
  int status = 0;
  bool ended = false;
  while (std::chrono::steady_clock::now() - start < std::chrono::seconds(60)) {
    if (waitpid(r0, &status, WNOHANG) == r0) {
      ended = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  kill(r1, SIGKILL);
  wait_for(r1);
  if (!ended) {
    kill(r0, SIGKILL);
    wait_for(r0);
  }
  EXPECT_TRUE(ended) << "rank 0 still ran 60 s after rank 1 got signal " << signal;
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) != 0);
  const std::string log = slurp_log(dir + "/rank0.log");
  EXPECT_NE(log.find("lost the other ranks"), std::string::npos) << log;
  std::printf("rank 0 stopped %.1f s after rank 1 got signal %d: %s", seconds, signal,
              log.substr(log.rfind('\n', log.size() - 2) + 1).c_str());
  return log;
}

// A rank that dies stops the others with an error at once (the connection closes).
TEST(Distributed, AKilledRankStopsTheOtherWithAnError) { rank_0_after_rank_1_gets(SIGKILL, "killed", 20); }

// A rank that hangs (stopped, its connections open) stops the others at the timeout.
TEST(Distributed, AFrozenRankStopsTheOtherAtTheTimeout) {
  const std::string log = rank_0_after_rank_1_gets(SIGSTOP, "frozen", 2);
  EXPECT_NE(log.find("timeout"), std::string::npos) << log;
}

// Three ranks, where a ring's sums could differ between the ranks: they hold the same weights at
// every epoch (DECOUPLE_DIST_VERIFY=1) and end where one process ends.
TEST(Distributed, ThreeRanksHoldIdenticalWeights) {
  const std::string bin = DECOUPLE_TRAIN_BIN;
  const std::string dir = testing::temp_path("ranks-three");
  const std::string config = tiny_config(dir, "adam", 2);
  ASSERT_EQ(wait_for(spawn({bin, config, "--set", "run.name=one"})), 0) << slurp_log(spawn_log());
  const int port = free_port();
  const std::vector<std::string> args = {bin, config, "--set", "run.name=three"};
  std::vector<pid_t> ranks;
  for (int r = 0; r < 3; ++r)
    ranks.push_back(spawn_rank(args, r, 3, port, dir + "/rank" + std::to_string(r) + ".log", {"DECOUPLE_DIST_VERIFY=1"}));
  for (int r = 0; r < 3; ++r)
    EXPECT_EQ(wait_for(ranks[static_cast<std::size_t>(r)]), 0) << slurp_log(dir + "/rank" + std::to_string(r) + ".log");
  const nlohmann::json one = nlohmann::json::parse(slurp_log(dir + "/one/summary.json"));
  const nlohmann::json three = nlohmann::json::parse(slurp_log(dir + "/three/summary.json"));
  ASSERT_EQ(three.at("stages").size(), 3u);
  for (std::size_t i = 0; i < 3; ++i)
    EXPECT_NEAR(one["stages"][i]["test_mse"].get<double>(), three["stages"][i]["test_mse"].get<double>(), 1e-4);
}

// ---- hardening (issue 14) -------------------------------------------------------------------------

std::string slurp(const std::string& path) {
  Result<std::string> text = read_file(path);
  return text.ok() ? text.value() : "";
}

// Files under `dir` whose name marks them as a temporary left behind.
std::vector<std::string> temporaries_under(const std::string& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.find(".tmp") != std::string::npos) out.push_back(it->path().string());
  }
  return out;
}

// Issue 29: a run folder belongs to one process. The test holds a run's lock the way a training
// that is still loading its data does; a second training, a resume and an export of that folder
// are refused with one line (before the lock, the second training ran into the same folder).
TEST(Hardening, ARunFolderInUseRefusesASecondTraining) {
  const std::string bin = DECOUPLE_TRAIN_BIN;
  const std::string dir = testing::temp_path("locked");
  const std::string config = tiny_config(dir, "adam", 1);
  {
    const RunLock held = RunLock::acquire(dir + "/busy");
    EXPECT_THROW(RunLock::acquire(dir + "/busy"), TrainError);  // a second open of the lock, even in one process
    const int status = wait_for(spawn({bin, config, "--set", "run.name=busy", "--set", "network.hidden=20"}));
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) != 0);
    const std::string log = slurp_log(spawn_log());
    EXPECT_NE(log.find(dir + "/busy: error: another training is running in this run folder (pid " + std::to_string(getpid()) + ")"),
              std::string::npos)
        << log;
    EXPECT_FALSE(fs::exists(dir + "/busy/config.yaml"));
  }
  EXPECT_FALSE(fs::exists(dir + "/busy")) << "a folder the lock made and nobody used is removed with it";
  // A finished run: --resume and export take the same lock.
  ASSERT_EQ(wait_for(spawn({bin, config, "--set", "run.name=done"})), 0) << slurp_log(spawn_log());
  const RunLock held = RunLock::acquire(dir + "/done");
  for (const std::vector<std::string>& args : {std::vector<std::string>{bin, "--resume", dir + "/done"}, {bin, "export", dir + "/done"}}) {
    const int status = wait_for(spawn(args));
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) != 0) << args[1];
    EXPECT_NE(slurp_log(spawn_log()).find("another training is running"), std::string::npos) << slurp_log(spawn_log());
  }
  EXPECT_TRUE(fs::exists(dir + "/done/config.yaml"));
}

// The pids of processes that have `argument` as one of their arguments (this test's own excluded).
std::vector<pid_t> processes_with(const std::string& argument) {
  std::vector<pid_t> out;
  for (const fs::directory_entry& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos || std::stoi(name) == getpid()) continue;
    std::ifstream in(e.path() / "cmdline", std::ios::binary);
    // Whole arguments (NUL-separated): "run.name=kill" must not match another test's
    // "run.name=killed", which ctest -j2 may run at the same time.
    const std::string cmdline = std::string(1, '\0') + std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (cmdline.find('\0' + argument + '\0') != std::string::npos) out.push_back(std::stoi(name));
  }
  return out;
}

// Issue 29: the ranks of --nproc end with their launcher, whether it is asked to stop (SIGTERM,
// passed on) or killed (SIGKILL: the ranks' parent-death signal); before, they went on training
// as orphans and later overwrote a resumed run's files.
TEST(Distributed, RanksEndWithTheirLauncher) {
  const std::string bin = DECOUPLE_TRAIN_BIN;
  const std::string dir = testing::temp_path("launcher");
  const std::string config = tiny_config(dir, "adam", 100000);  // far longer than the test waits
  for (const int sig : {SIGTERM, SIGKILL}) {
    const std::string name = sig == SIGTERM ? "term" : "kill";
    const pid_t launcher = spawn({bin, config, "--set", "run.name=" + name, "--nproc", "2"});
    const std::string metrics = dir + "/" + name + "/metrics.jsonl";
    for (int waited = 0; waited < 60000 && !fs::exists(metrics); waited += 10) std::this_thread::sleep_for(std::chrono::milliseconds(10));
    ASSERT_TRUE(fs::exists(metrics)) << slurp_log(spawn_log());
    EXPECT_EQ(processes_with("run.name=" + name).size(), 3u);  // the launcher and its two ranks
    kill(launcher, sig);
    const int status = wait_for(launcher);
    if (sig == SIGTERM) {
      EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 128 + SIGTERM) << slurp_log(spawn_log());
    }
    std::vector<pid_t> left = processes_with("run.name=" + name);
    for (int waited = 0; waited < 20000 && !left.empty(); waited += 20) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      left = processes_with("run.name=" + name);
    }
    EXPECT_TRUE(left.empty()) << left.size() << " ranks still run 20 s after the launcher got signal " << sig;
    for (pid_t p : left) kill(p, SIGKILL);
  }
}

// Issue 29: "--hidden 30,20," was taken as 30,20.
TEST(CrossValidation, AucCountsPairsAndTiesHalf) {
  EXPECT_DOUBLE_EQ(auc({3, 4}, {1, 2}), 1.0);
  EXPECT_DOUBLE_EQ(auc({1, 2}, {3, 4}), 0.0);
  EXPECT_DOUBLE_EQ(auc({2}, {2}), 0.5);
  EXPECT_DOUBLE_EQ(auc({1, 3}, {2}), 0.5);
  EXPECT_DOUBLE_EQ(auc({}, {1}), -1);
}

// The take cv calibrates a clip on for e_calibrated_alike_deg: the nearest mean motion among the
// person's other clips, not the next in order, never the clip itself.
TEST(CrossValidation, MostAlikeIsTheNearestOtherClip) {
  // A stand, a walk, a run and a slow walk (forward speed, sideways speed; actor heights a second).
  const std::vector<std::vector<double>> motion = {{0.0, 0.0}, {0.9, 0.1}, {2.0, 0.0}, {0.7, 0.0}};
  EXPECT_EQ(most_alike(motion, {0, 1, 2, 3}, 1), 3);  // the slow walk, not the stand next in order
  EXPECT_EQ(most_alike(motion, {0, 1, 2, 3}, 2), 1);
  EXPECT_EQ(most_alike(motion, {1, 2}, 0), 1);  // only among the candidates given
  EXPECT_EQ(most_alike(motion, {0}, 0), -1);    // none but itself
  EXPECT_EQ(most_alike(motion, {}, 0), -1);
  const std::vector<std::vector<double>> twins = {{1.0, 0.0}, {0.0, 0.0}, {2.0, 0.0}};
  EXPECT_EQ(most_alike(twins, {1, 2, 0}, 0), 1);  // equally near: the first candidate
  EXPECT_EQ(most_alike(twins, {2, 1, 0}, 0), 2);
}

// Real clips of four people (02, 06, 07, 08; 06 with expressive clips too), tiny networks.
std::string real_cv_config(const std::string& dir, const std::string& root) {
  std::ostringstream y;
  y << "data:\n  root: '" << root << "'\n  cache_dir: ''\n  split: {by: clip, seed: 3}\n"
    << "  neutral:\n    frame_rate: 30\n    clips: [neutral/02_*.bvh, neutral/06_*.bvh, neutral/07_*.bvh, neutral/08_*.bvh]\n"
    << "  unlabeled:\n    frame_rate: 15\n    clips: [neutral/02_*.bvh, neutral/06_*.bvh, neutral/07_*.bvh, neutral/08_*.bvh, "
       "expressive/06_*.bvh]\n"
    << "network: {hidden: 16, correlation_hidden: 16, corruption: {kind: mask, level: 0.1}}\nstages:\n";
  for (const char* s : {"autoencoder", "correlation", "finetune"})
    y << "  " << s << ": {optimizer: adam, learning_rate: 0.01, epochs: 2, batch_size: 64, patience: 100}\n";
  y << "run: {seed: 4, threads: 1, output: '" << dir << "', name: people}\n";
  fs::create_directories(dir);
  EXPECT_TRUE(write_file_atomically(dir + "/people.yaml", y.str()).ok());
  return dir + "/people.yaml";
}

TEST(CrossValidation, EveryPersonIsHeldOutOnceAndScoredByAModelThatNeverSawThem) {
  const std::vector<std::string> clips = testing::real_clips("neutral");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  const std::string dir = testing::temp_path("cv");
  CvOptions o;
  o.config = real_cv_config(dir, testing::data_dir());
  o.folds = 3;
  o.gnuplot = "";
  const std::string folder = run_cv(o);
  EXPECT_EQ(folder, dir + "/people-cv");
  const nlohmann::json j = nlohmann::json::parse(std::ifstream(folder + "/cv.json"));
  ASSERT_EQ(j.at("per_fold").size(), 3u);
  EXPECT_EQ(j.at("folds"), 3);  // every fold scored, as many as asked for: a finished study
  EXPECT_EQ(j.at("folds_planned"), 3);
  std::multiset<std::string> held_out;
  for (const nlohmann::json& f : j.at("per_fold")) {
    const std::vector<std::string> subjects = f.at("subjects").get<std::vector<std::string>>();
    EXPECT_FALSE(subjects.empty());
    held_out.insert(subjects.begin(), subjects.end());
    // The fold's run trained with exactly these people held out, and scores only their clips.
    const ExperimentConfig c = load(f.at("run").get<std::string>() + "/config.yaml");
    EXPECT_EQ(c.data.split.by, SplitBy::kSubject);
    EXPECT_EQ(c.data.split.test_subjects, subjects);
    for (const nlohmann::json& clip : f.at("clips")) {
      const std::string subject = clip.at("subject").get<std::string>();
      EXPECT_EQ(subject, clip_subject(clip.at("clip").get<std::string>()));
      EXPECT_NE(std::find(subjects.begin(), subjects.end(), subject), subjects.end()) << clip.dump();
      EXPECT_GT(clip.at("e_deg").get<double>(), 0.0);
      const std::string on = clip.at("calibrated_on").get<std::string>();
      if (on.empty()) continue;
      EXPECT_NE(on, clip.at("clip").get<std::string>()) << "a clip calibrated on itself";
      EXPECT_EQ(clip_subject(on), subject) << "calibrated on another person";
      EXPECT_TRUE(clip.at("e_calibrated_deg").is_number());
      // The clip that moves most like it: another of the same person's, never itself.
      const std::string alike = clip.at("calibrated_on_alike").get<std::string>();
      EXPECT_NE(alike, clip.at("clip").get<std::string>()) << "a clip calibrated on itself";
      EXPECT_EQ(clip_subject(alike), subject) << "calibrated on another person";
      EXPECT_TRUE(clip.at("e_calibrated_alike_deg").is_number());
      // Adapted (runtime/adapt.h) to the same two takes instead.
      EXPECT_GE(clip.at("e_adapted_deg").get<double>(), 0.0);
      EXPECT_GE(clip.at("e_adapted_alike_deg").get<double>(), 0.0);
      if (alike == on) {
        EXPECT_EQ(clip.at("e_adapted_alike_deg"), clip.at("e_adapted_deg"));
      }
    }
  }
  EXPECT_TRUE(j.at("adapted_to_the_next_take").at("neutral_e_calibrated_deg").is_number());
  EXPECT_TRUE(j.at("adapted_to_the_most_alike_take").at("neutral_e_calibrated_deg").is_number());
  EXPECT_EQ(held_out, (std::multiset<std::string>{"02", "06", "07", "08"}));
  // 06's expressive clips are scored (and calibrated on 06's one neutral clip) in 06's fold.
  bool expressive = false;
  for (const nlohmann::json& f : j.at("per_fold"))
    for (const nlohmann::json& clip : f.at("clips"))
      if (clip.at("expressive").get<bool>()) {
        expressive = true;
        EXPECT_EQ(clip.at("subject"), "06");
        EXPECT_EQ(fs::path(clip.at("calibrated_on").get<std::string>()).filename(), "06_01.bvh");
        // 06 has one neutral clip: calibrated on every other one is calibrated on it.
        EXPECT_EQ(clip.at("calibrated_on_every"), 1);
        EXPECT_EQ(clip.at("e_calibrated_every_deg"), clip.at("e_calibrated_deg"));
        EXPECT_EQ(clip.at("calibrated_on_alike"), clip.at("calibrated_on"));
        EXPECT_EQ(clip.at("e_calibrated_alike_deg"), clip.at("e_calibrated_deg"));
      }
  EXPECT_TRUE(expressive);
  EXPECT_TRUE(j.at("pooled").at("auc").is_number());
  // Only 06's fold holds both kinds: the within-fold AUC is that fold's.
  for (const nlohmann::json& f : j.at("per_fold")) {
    if (f.at("score").at("auc").is_number()) {
      EXPECT_EQ(j.at("pooled").at("auc_within_folds"), f.at("score").at("auc"));
    }
  }
  // Where the E* is: per joint, largest first, and their mean is the clips' (every clip has the
  // model's joints, so the mean over joints of the means over clips is the mean over clips).
  const nlohmann::json& joints = j.at("pooled").at("neutral_joints");
  ASSERT_GT(joints.size(), 20u);
  double sum = 0.0;
  for (std::size_t k = 0; k < joints.size(); ++k) {
    sum += joints[k].at("e_deg").get<double>();
    if (k > 0) {
      EXPECT_LE(joints[k].at("e_deg").get<double>(), joints[k - 1].at("e_deg").get<double>());
    }
    EXPECT_TRUE(joints[k].at("e_calibrated_deg").is_number());
  }
  EXPECT_NEAR(sum / static_cast<double>(joints.size()), j.at("pooled").at("neutral_e_deg").get<double>(), 1e-9);
  EXPECT_TRUE(j.at("calibrated_on_every_other_take").at("neutral_e_calibrated_deg").is_number());
  EXPECT_TRUE(j.at("calibrated_on_the_most_alike_take").at("neutral_e_calibrated_deg").is_number());
  // With the fingers' posture the model's: scored beside, never below the default's, which takes
  // each clip's own.
  EXPECT_TRUE(j.at("finger_posture_model").at("neutral_e_deg").is_number());
  EXPECT_GE(j.at("finger_posture_model").at("neutral_e_deg").get<double>(), j.at("pooled").at("neutral_e_deg").get<double>());
  std::ifstream md(folder + "/cv.md");
  const std::string table((std::istreambuf_iterator<char>(md)), std::istreambuf_iterator<char>());
  EXPECT_NE(table.find("| all | | "), std::string::npos) << table;
  EXPECT_NE(table.find("| joint | mean E* | calibrated |"), std::string::npos) << table;
  // Again: every fold's run is kept, and the scores are the same.
  const auto before = fs::last_write_time(folder + "/fold0/summary.json");
  run_cv(o);
  EXPECT_EQ(fs::last_write_time(folder + "/fold0/summary.json"), before);
  EXPECT_EQ(nlohmann::json::parse(std::ifstream(folder + "/cv.json")).at("pooled"), j.at("pooled"));
  // More folds than people, or the synthetic corpus (no people), are refused with one line.
  o.folds = 5;
  try {
    run_cv(o);
    ADD_FAILURE() << "5 folds of 4 people ran";
  } catch (const TrainError& e) {
    EXPECT_NE(std::string(e.what()).find("--folds 5: the config's clips hold only 4 people"), std::string::npos) << e.what();
  }
  o.config = tiny_config(dir);
  o.folds = 2;
  try {
    run_cv(o);
    ADD_FAILURE() << "cv ran on the synthetic corpus";
  } catch (const TrainError& e) {
    EXPECT_NE(std::string(e.what()).find("data.neutral.synthetic: cv holds people out"), std::string::npos) << e.what();
  }
}

TEST(Sweep, ASizeListEndingInACommaIsRefused) {
  EXPECT_EQ(parse_sizes("30,20"), (std::vector<int>{30, 20}));
  try {
    parse_sizes("30,20,");
    FAIL() << "expected a refusal";
  } catch (const TrainError& e) {
    EXPECT_NE(std::string(e.what()).find("--hidden: '30,20,' ends with a comma"), std::string::npos) << e.what();
  }
}

TEST(Hardening, RunNameIsOnePlainComponent) {
  const std::string config = tiny_config(testing::temp_path("names"));
  for (const std::string bad : {"..", ".", "a/b", "../escape"}) {
    Result<ExperimentConfig> c = load_experiment(config, {"run.name=" + bad});
    ASSERT_FALSE(c.ok()) << bad;
    EXPECT_NE(c.message().find("run.name: must be a plain folder name"), std::string::npos) << c.message();
  }
  Result<ExperimentConfig> empty = load_experiment(config, {"run.name="});
  ASSERT_FALSE(empty.ok());
  EXPECT_EQ(empty.message(), "--set: error: run.name: no value after '=' (write key=\"\" for an empty string)");
}

TEST(Hardening, ANetworkThatCannotFitIsRefusedBeforeAnyStage) {
  const std::string dir = testing::temp_path("huge");
  const ExperimentConfig c = load(tiny_config(dir), {"network.hidden=100000", "network.correlation_hidden=100000"});
  try {
    run_experiment(c, TrainOptions{});
    FAIL() << "expected the memory estimate to refuse";
  } catch (const TrainError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("network: error: needs about ", 0), 0u) << m;
    EXPECT_NE(m.find("this machine has available; hidden 100000 and correlation_hidden 100000 make 1e+10 parameters"), std::string::npos)
        << m;
  }
  EXPECT_FALSE(fs::exists(run_folder(c) + "/config.yaml")) << "nothing written before the refusal";
}

TEST(Hardening, AFirstStartThatFailsOnItsDataCanBeRetriedUnderTheSameName) {
  const std::string dir = testing::temp_path("retry");
  const std::string config = tiny_config(dir, "adam", 1);
  const std::string not_a_clip = dir + "/notes.bvh";
  ASSERT_TRUE(write_file_atomically(not_a_clip, "not motion capture\n").ok());
  ExperimentConfig broken = load(config, {"data.neutral.clips=" + not_a_clip});
  broken.data.neutral.synthetic.reset();
  EXPECT_THROW(run_experiment(broken, TrainOptions{}), TrainError);
  EXPECT_FALSE(fs::exists(run_folder(broken) + "/config.yaml"));
  TrainOptions o;
  o.stages = {Stage::kAutoencoder};
  EXPECT_NO_THROW(run_experiment(load(config), o));
}

TEST(Hardening, ThreadsAreCappedAtTheUsableCores) {
  const std::string dir = testing::temp_path("threads");
  const ExperimentConfig c = load(tiny_config(dir, "adam", 1), {"run.threads=1024"});
  std::vector<std::string> lines;
  TrainOptions o;
  o.stages = {Stage::kAutoencoder};
  o.log = [&](const std::string& l) { lines.push_back(l); };
  run_experiment(c, o);
  const std::string expected = "run.threads: 1024 capped at the " + std::to_string(usable_cores()) + " cores this process may use";
  EXPECT_NE(std::find(lines.begin(), lines.end(), expected), lines.end()) << expected;
  EXPECT_EQ(nlohmann::json::parse(slurp(run_folder(c) + "/summary.json")).at("threads"), usable_cores());
}

TEST(Hardening, ACorruptCheckpointIsNamedWithTheWayOut) {
  const std::string dir = testing::temp_path("corrupt");
  const ExperimentConfig c = load(tiny_config(dir, "adam", 2));
  TrainOptions first;
  first.stages = {Stage::kAutoencoder};
  run_experiment(c, first);
  const std::string checkpoint = run_folder(c) + "/checkpoints/correlation.pt";
  ASSERT_TRUE(write_file_atomically(checkpoint, "PK\x03\x04 half a zip file").ok());
  TrainOptions resume;
  resume.resume = true;
  try {
    run_experiment(c, resume);
    FAIL() << "expected the damaged checkpoint to be refused";
  } catch (const TrainError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind(checkpoint + ": error: cannot read it as a LibTorch archive (", 0), 0u) << m;
    EXPECT_NE(m.find("); delete it to restart this stage from its first epoch"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << "one line";
  }
}

TEST(Hardening, AFullDiskAtACheckpointStopsWithOneLine) {
  const std::string bin = DECOUPLE_TRAIN_BIN;
  // The checkpoint path made a link to /dev/full: every write there fails with ENOSPC.
  const std::string dir = testing::temp_path("full");
  const std::string config = tiny_config(dir, "adam", 3);
  fs::create_directories(dir + "/tiny/checkpoints");
  fs::create_symlink("/dev/full", dir + "/tiny/checkpoints/autoencoder.pt");
  const int status = wait_for(spawn({bin, config}));
  ASSERT_TRUE(WIFEXITED(status)) << "killed by a signal (an uncaught exception aborts)";
  EXPECT_EQ(WEXITSTATUS(status), 1);
  const std::string log = slurp(spawn_log());
  EXPECT_NE(log.find(dir + "/tiny/checkpoints/autoencoder.pt: error: cannot write (No space left on device)"), std::string::npos) << log;
  EXPECT_EQ(log.find("terminate called"), std::string::npos) << log;
  EXPECT_TRUE(temporaries_under(dir).empty()) << temporaries_under(dir).front();
}

TEST(Hardening, ARealFullDiskKeepsThePreviousCheckpoint) {
  // The case as reported: run.output on a 200 KB tmpfs. Mounting needs root (CI runs as root).
  const std::string bin = DECOUPLE_TRAIN_BIN;
  const std::string mount_point = testing::temp_path("tmpfs");
  fs::create_directories(mount_point);
  const std::string mount = "mount -t tmpfs -o size=200k tmpfs '" + mount_point + "' 2>/dev/null";
  if (std::system(mount.c_str()) != 0) GTEST_SKIP() << "cannot mount a tmpfs here (not root)";
  const std::string config = tiny_config(testing::temp_path("full_config"), "adam", 40);
  const int status = wait_for(spawn({bin, config, "--set", "run.output=" + mount_point}));
  const std::string log = slurp(spawn_log());
  const std::vector<std::string> left = temporaries_under(mount_point);
  bool previous_loads = true;
  for (const char* stage : {"autoencoder", "correlation", "finetune"}) {
    const std::string ckpt = mount_point + "/tiny/checkpoints/" + stage + ".pt";
    if (!fs::exists(ckpt)) continue;
    torch::serialize::InputArchive a;
    try {
      a.load_from(ckpt);
    } catch (const c10::Error&) {
      previous_loads = false;
    }
  }
  std::system(("umount '" + mount_point + "'").c_str());
  ASSERT_TRUE(WIFEXITED(status)) << log;
  EXPECT_EQ(WEXITSTATUS(status), 1) << log;
  EXPECT_NE(log.find(": error: cannot write (No space left on device)"), std::string::npos) << log;
  EXPECT_EQ(log.find("terminate called"), std::string::npos) << log;
  EXPECT_TRUE(left.empty()) << left.front();
  EXPECT_TRUE(previous_loads) << "a checkpoint in place must be whole";
}

}  // namespace
}  // namespace decouple::train

namespace decouple::train {
namespace {

TEST(Export, RuntimeMatchesLibTorchWithin1e5) {
  const std::string dir = testing::temp_path("export");
  const ExperimentConfig c = load(tiny_config(dir, "adam", 3));
  run_experiment(c, TrainOptions{});
  const std::string run = run_folder(c);
  Result<Decoupler> d = Decoupler::load(run + "/model.dcm");  // written at the end of training
  ASSERT_TRUE(d.ok()) << d.message();
  EXPECT_LT(d.value().reference_error(), 1e-5);
  // The same weights in LibTorch, on inputs the export never saw.
  DenoisingAutoencoder ae(AutoencoderOptions{120, 16});
  CorrelationNet corr(CorrelationOptions{19, 16, 16});
  StackedNet net(corr, ae);
  torch::serialize::InputArchive archive;
  archive.load_from(run + "/finetune.pt");
  net->load(archive);
  net->eval();
  const NamedTensor& mean = *d.value().model().find("features.mean");
  const NamedTensor& stddev = *d.value().model().find("features.std");
  torch::manual_seed(9);
  const torch::Tensor x = torch::randn({50, 19});
  const torch::Tensor m = torch::from_blob(const_cast<float*>(mean.data.data()), {1, 19}).clone();
  const torch::Tensor s = torch::from_blob(const_cast<float*>(stddev.data.data()), {1, 19}).clone();
  torch::Tensor want;
  {
    torch::NoGradGuard no_grad;
    want = net->forward((x - m) / s).contiguous();
  }
  const Network::RowMatrix got = d.value().network().run_batch(Eigen::Map<const Network::RowMatrix>(x.data_ptr<float>(), 50, 19));
  const Network::RowMatrix expected = Eigen::Map<const Network::RowMatrix>(want.data_ptr<float>(), 50, 120);
  EXPECT_LT((got - expected).cwiseAbs().maxCoeff(), 1e-5);

  // float16 storage: half the weight bytes, still within its tolerance of LibTorch.
  const std::string half = export_model(run, dir + "/half.dcm", true);
  Result<Decoupler> h = Decoupler::load(half);
  ASSERT_TRUE(h.ok()) << h.message();
  std::size_t weights = 0;  // references stay float32
  for (const NamedTensor& t : d.value().model().tensors)
    if (t.name.rfind("reference.", 0) != 0) weights += t.size();
  const std::string full = export_model(run, dir + "/full.dcm", false);
  EXPECT_EQ(fs::file_size(full) - fs::file_size(half), 2 * weights);
  EXPECT_THROW(export_model(dir + "/no-such-run"), TrainError);
}

}  // namespace
}  // namespace decouple::train
