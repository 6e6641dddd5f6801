#include "trainer.h"

#include "core/file_io.h"
#include "core/machine.h"
#include "core/text.h"
#include "export.h"
#include "modules.h"
#include "optimizers.h"
#include "runtime/decoupler.h"
#include "runtime_info.h"
#include "synth/rng.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>
#include <thread>

#include <unistd.h>

namespace decouple::train {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}

void write_or_throw(const std::string& path, const std::string& content) {
  const Status st = write_file_atomically(path, content);
  if (!st.ok()) throw TrainError(st.message());
}

torch::Tensor to_tensor(const std::vector<float>& data, int64_t rows, int64_t cols) {
  return torch::from_blob(const_cast<float*>(data.data()), {rows, cols}, torch::kFloat32).clone();
}

// Row indices [train, validation, test] of a prepared set. The validation part is a deterministic
// share of the training part, cut the way the test part was (whole clips when the split is by
// clip, so early stopping sees unseen clips as the test does), drawn with the project's own RNG so
// that it does not depend on LibTorch's generator state.
struct Parts {
  torch::Tensor train, validation, test;
};

Parts split_rows(const PreparedSet& set, double validation_fraction, const std::string& by, std::uint64_t seed) {
  std::vector<int64_t> train, val, test;
  synth::Rng rng(seed * 0x2545F4914F6CDD1Dull + 3);
  auto shuffle = [&rng](std::vector<int64_t>& v) {
    for (std::size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[rng.index(static_cast<int>(i))]);
  };
  if (by == "clip") {
    std::vector<int64_t> clips;  // training clips
    for (std::size_t c = 0; c < set.clips.size(); ++c)
      if (!set.is_test[set.clips[c].first_frame]) clips.push_back(static_cast<int64_t>(c));
    shuffle(clips);
    std::size_t n_val = static_cast<std::size_t>(std::lround(validation_fraction * clips.size()));
    if (validation_fraction > 0.0 && clips.size() >= 2) n_val = std::max<std::size_t>(1, std::min(n_val, clips.size() - 1));
    for (std::size_t i = 0; i < clips.size(); ++i) {
      const auto& c = set.clips[clips[i]];
      for (int f = c.first_frame; f < c.first_frame + c.frames; ++f) (i < n_val ? val : train).push_back(f);
    }
    for (int f = 0; f < set.frames; ++f)
      if (set.is_test[f]) test.push_back(f);
  } else {
    for (int f = 0; f < set.frames; ++f) (set.is_test[f] ? test : train).push_back(f);
    shuffle(train);
    const std::size_t n_val = static_cast<std::size_t>(std::lround(validation_fraction * train.size()));
    val.assign(train.begin(), train.begin() + n_val);
    train.erase(train.begin(), train.begin() + n_val);
  }
  std::sort(train.begin(), train.end());
  std::sort(val.begin(), val.end());
  auto t = [](const std::vector<int64_t>& v) { return torch::tensor(v, torch::kInt64); };
  return {t(train), t(val), t(test)};
}

// What one stage trains: a module, the function from inputs to outputs (with corruption when
// training), inputs and targets for each part.
struct Problem {
  std::string stage;
  std::shared_ptr<torch::nn::Module> module;
  std::function<torch::Tensor(const torch::Tensor&, bool training)> forward;
  torch::Tensor x_train, y_train, x_val, y_val, x_test, y_test;
  bool pose_targets = true;
  bool corrupted = false;  // the training inputs are corrupted (the autoencoder)
};

// Mean squared error of `forward` over rows, computed in chunks to bound memory. With
// `accumulate_gradient`, gradients of that mean are added to the module's .grad.
double evaluate(Problem& p, const torch::Tensor& x, const torch::Tensor& y, int64_t chunk, bool training,
                bool accumulate_gradient) {
  const int64_t n = x.size(0);
  if (n == 0) return std::nan("");
  const double scale = 1.0 / static_cast<double>(n * y.size(1));
  double total = 0.0;
  for (int64_t at = 0; at < n; at += chunk) {
    const int64_t end = std::min(n, at + chunk);
    const torch::Tensor xs = x.slice(0, at, end), ys = y.slice(0, at, end);
    if (accumulate_gradient) {
      const torch::Tensor sum = (p.forward(xs, training) - ys).pow(2).sum();
      (sum * scale).backward();
      total += sum.item<double>();
    } else {
      torch::NoGradGuard no_grad;
      total += (p.forward(xs, training) - ys).pow(2).sum().item<double>();
    }
  }
  return total * scale;
}

double angle_error(Problem& p, const torch::Tensor& x, const torch::Tensor& y) {
  if (!p.pose_targets || x.size(0) == 0) return std::nan("");
  torch::NoGradGuard no_grad;
  return mean_joint_angle_error_deg(p.forward(x, false), y);
}

std::string eta(double seconds) {
  char buf[32];
  const int s = static_cast<int>(seconds + 0.5);
  std::snprintf(buf, sizeof buf, "%d:%02d", s / 60, s % 60);
  return buf;
}

// Serialises `archive` in memory, then writes it through write_file_atomically, so a full disk is
// reported as one line naming the path ("No space left on device") and the previous file stays
// whole. (LibTorch's own save_to(path) throws a c10::Error with a backtrace instead, and leaves its
// partial file behind.)
void save_archive_atomically(torch::serialize::OutputArchive& archive, const std::string& path) {
  std::ostringstream bytes;
  archive.save_to(bytes);
  write_or_throw(path, bytes.str());
}

// Reads a LibTorch archive, turning LibTorch's multi-line c10::Error (a damaged or truncated file)
// into one line naming the file, with `recovery` saying what to do about it.
void load_archive(torch::serialize::InputArchive& archive, const std::string& path, const std::string& recovery) {
  try {
    archive.load_from(path);
  } catch (const c10::Error& e) {
    std::string reason = e.what_without_backtrace();
    reason = reason.substr(0, reason.find('\n'));
    throw TrainError(path + ": error: cannot read it as a LibTorch archive (" + reason.substr(0, 160) + "); " + recovery);
  }
}

// ---- checkpoints -------------------------------------------------------------------------------
// One archive per stage in progress, replaced atomically after every epoch: the module, the
// optimiser, LibTorch's RNG, the loop counters, the best weights so far, and the stage's metric
// lines (so metrics.jsonl can be rebuilt exactly on resume).
struct LoopState {
  int epoch = 0;  // epochs completed
  double best_validation = INFINITY;
  int bad_checks = 0;
  torch::Tensor best_weights;
  std::vector<std::string> metric_lines;
  double seconds = 0.0;
};

void save_checkpoint(const std::string& path, Problem& p, const std::function<void(torch::serialize::OutputArchive&)>& save_optimizer,
                     const LoopState& s) {
  torch::serialize::OutputArchive a;
  p.module->save(a);
  torch::serialize::OutputArchive opt;
  save_optimizer(opt);
  a.write("optimizer", opt);
  a.write("rng", at::detail::getDefaultCPUGenerator().get_state());
  a.write("loop", torch::tensor({static_cast<double>(s.epoch), s.best_validation, static_cast<double>(s.bad_checks), s.seconds},
                                torch::kFloat64));
  a.write("best_weights", s.best_weights.defined() ? s.best_weights : torch::empty({0}));
  std::string lines;
  for (const std::string& l : s.metric_lines) lines += l + "\n";
  a.write("metric_lines", torch::from_blob(lines.data(), {static_cast<int64_t>(lines.size())}, torch::kUInt8).clone());
  save_archive_atomically(a, path);
}

bool load_checkpoint(const std::string& path, Problem& p, const std::function<void(torch::serialize::InputArchive&)>& load_optimizer,
                     LoopState& s) {
  if (!fs::exists(path)) return false;
  torch::serialize::InputArchive a;
  load_archive(a, path, "delete it to restart this stage from its first epoch");
  p.module->load(a);
  torch::serialize::InputArchive opt;
  a.read("optimizer", opt);
  load_optimizer(opt);
  torch::Tensor rng, loop, lines;
  a.read("rng", rng);
  at::Generator generator = at::detail::getDefaultCPUGenerator();
  generator.set_state(rng);
  a.read("loop", loop);
  auto l = loop.accessor<double, 1>();
  s.epoch = static_cast<int>(l[0]);
  s.best_validation = l[1];
  s.bad_checks = static_cast<int>(l[2]);
  s.seconds = l[3];
  a.read("best_weights", s.best_weights);
  if (s.best_weights.numel() == 0) s.best_weights = torch::Tensor();
  a.read("metric_lines", lines);
  const std::string text(reinterpret_cast<const char*>(lines.data_ptr<uint8_t>()), lines.numel());
  std::istringstream in(text);
  s.metric_lines.clear();
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) s.metric_lines.push_back(line);
  return true;
}

// ---- the run ------------------------------------------------------------------------------------
class Run {
 public:
  Run(const ExperimentConfig& c, const TrainOptions& o) : config_(c), options_(o), dir_(run_folder(c)) {}

  std::vector<StageResult> execute() {
    setup_folder();
    const int wanted = config_.threads > 0 ? config_.threads : usable_cores();
    threads_ = set_threads(wanted);
    if (threads_ < wanted)
      log("run.threads: " + std::to_string(wanted) + " capped at the " + std::to_string(threads_) + " cores this process may use");
    load_data();
    check_network_memory();
    // The folder and its config.yaml only once the data has loaded: a first start that fails on
    // its data leaves nothing that would refuse the corrected retry under the same name.
    fs::create_directories(dir_ + "/checkpoints");
    if (!fs::exists(dir_ + "/config.yaml")) write_or_throw(dir_ + "/config.yaml", config_.to_yaml());
    std::vector<std::string> stages = options_.stages.empty() ? stage_names() : options_.stages;
    std::vector<StageResult> results;
    for (const std::string& stage : stage_names()) {
      if (std::find(stages.begin(), stages.end(), stage) == stages.end()) {
        load_finished(stage);  // later stages may need it
        continue;
      }
      results.push_back(run_stage(stage));
    }
    write_summary();
    if (finished_text_.count("finetune")) {
      const std::string path = export_to(dir_ + "/model.dcm", false);
      log("exported " + path);
    }
    return results;
  }

  // Loads a finished run (no training) and writes its model file.
  std::string export_only(const std::string& output, bool float16) {
    set_threads(config_.threads > 0 ? config_.threads : 1);
    load_data();
    for (const std::string& stage : stage_names()) load_finished(stage);
    if (!stacked_) throw TrainError(dir_ + ": error: the run has no fine-tuned model (finetune.pt); train it first");
    return export_to(output.empty() ? dir_ + "/model.dcm" : output, float16);
  }

  std::string export_to(const std::string& path, bool float16) {
    if (!stacked_) load_finished("finetune");
    ExportInfo info{neutral_.skeleton_joints, neutral_.skeleton_parents, neutral_.joint_names, config_.features,
                    neutral_.feature_stats.mean, neutral_.feature_stats.stddev, "run " + dir_ + "; config " + config_.source};
    // References: a few frames spread over the set, raw.
    std::vector<int64_t> rows;
    for (int f = 0; f < neutral_.frames && rows.size() < 8; f += std::max(1, neutral_.frames / 8)) rows.push_back(f);
    const torch::Tensor all = to_tensor(neutral_.features, neutral_.frames, neutral_.feature_dim());
    const ModelData m = model_data(stacked_, info, all.index_select(0, torch::tensor(rows, torch::kInt64)));
    const std::string bytes = encode_model(m, float16 ? WeightStorage::kFloat16 : WeightStorage::kFloat32);
    Result<Decoupler> check = Decoupler::from_bytes(bytes, path);
    if (!check) throw TrainError(check.message());
    write_or_throw(path, bytes);
    log("model " + path + ": " + std::to_string(bytes.size()) + " bytes, reference error " + num(check.value().reference_error()));
    return path;
  }

 private:
  void log(const std::string& line) const {
    if (options_.log) options_.log(line);
  }

  void setup_folder() {
    if (fs::exists(dir_ + "/config.yaml") && !options_.resume && options_.stages.empty())
      throw TrainError(dir_ + ": error: the run folder exists; continue it with --resume " + dir_ +
                       " or choose another name with --set run.name=NAME");
    // Results of stages finished earlier (resume, or a later stage run alone).
    for (const std::string& stage : stage_names()) {
      const std::string lines = dir_ + "/checkpoints/" + stage + ".metrics";
      if (Result<std::string> text = read_file(lines)) {
        std::istringstream in(text.value());
        for (std::string l; std::getline(in, l);)
          if (!l.empty()) metric_lines_[stage].push_back(l);
      }
      if (Result<std::string> text = read_file(dir_ + "/checkpoints/" + stage + ".result")) finished_text_[stage] = text.value();
    }
  }

  void load_data() {
    const auto t0 = Clock::now();
    auto prepare = [&](const SetSpec& spec) {
      Result<PreparedSet> r = prepare_set(spec, config_.features, config_.data.split, config_.data.cache_dir);
      if (!r) throw TrainError(r.message());
      return std::move(r).value();
    };
    neutral_ = prepare(config_.data.neutral);
    unlabeled_ = prepare(config_.data.unlabeled);
    if (neutral_.pose_names != unlabeled_.pose_names)
      throw TrainError("data: error: the neutral and unlabeled sets have different pose layouts (skeletons)");
    log("data: neutral " + std::to_string(neutral_.frames) + " frames (" + std::to_string(neutral_.test_frames()) +
        " test), unlabeled " + std::to_string(unlabeled_.frames) + " frames (" + std::to_string(unlabeled_.test_frames()) +
        " test), " + num(std::chrono::duration<double>(Clock::now() - t0).count()) + " s");
  }

  // Refuses network sizes whose training would not fit in memory, before any stage allocates:
  // per float parameter its weight, gradient, two optimiser moments, the best-so-far copy and a
  // serialised checkpoint (7 x 4 bytes); per row of the largest batch or chunk, the activations
  // and their gradients of both networks.
  void check_network_memory() const {
    const double pose = unlabeled_.pose_dim(), feat = neutral_.feature_dim(), h = config_.hidden, c = config_.correlation_hidden;
    const double parameters = 2 * pose * h + h + pose + feat * c + c + c * h + h;
    double rows = 0;
    for (const auto& [name, stage] : config_.stages) rows = std::max(rows, static_cast<double>(std::max(stage.batch_size, stage.chunk)));
    const double bytes = 7 * 4 * parameters + rows * 4 * 3 * (pose + h + feat + c + h);
    const Status fits = check_memory_estimate("network", bytes,
                                              "hidden " + std::to_string(config_.hidden) + " and correlation_hidden " +
                                                  std::to_string(config_.correlation_hidden) + " make " + number_text(parameters, 3) +
                                                  " parameters; choose smaller network sizes");
    if (!fits.ok()) throw TrainError(fits.message());
  }

  // Models ------------------------------------------------------------------------------------
  DenoisingAutoencoder& autoencoder() {
    if (!autoencoder_) autoencoder_ = DenoisingAutoencoder(AutoencoderOptions{unlabeled_.pose_dim(), config_.hidden});
    return autoencoder_;
  }
  CorrelationNet& correlation() {
    if (!correlation_)
      correlation_ = CorrelationNet(CorrelationOptions{neutral_.feature_dim(), config_.correlation_hidden, config_.hidden});
    return correlation_;
  }

  std::string model_path(const std::string& stage) const { return dir_ + "/" + stage + ".pt"; }

  void load_finished(const std::string& stage) {
    if (!fs::exists(model_path(stage))) return;
    torch::serialize::InputArchive a;
    load_archive(a, model_path(stage), "delete it (and " + stage + "'s checkpoint and result files) to train the stage again");
    if (stage == "autoencoder") autoencoder()->load(a);
    if (stage == "correlation") correlation()->load(a);
    if (stage == "finetune") {
      stacked_ = StackedNet(correlation(), autoencoder());
      stacked_->load(a);
    }
  }

  void require(const std::string& stage, const std::string& needs) {
    if (!fs::exists(model_path(needs)))
      throw TrainError(dir_ + ": error: stage '" + stage + "' needs the trained " + needs + " (" + model_path(needs) +
                       " not found): run stage " + needs + " first");
  }

  // The neutral set's features, standardised with the training part's statistics.
  torch::Tensor normalized_features() {
    const torch::Tensor all = to_tensor(neutral_.features, neutral_.frames, neutral_.feature_dim());
    const torch::Tensor mean = torch::tensor(neutral_.feature_stats.mean).unsqueeze(0);
    const torch::Tensor stddev = torch::tensor(neutral_.feature_stats.stddev).unsqueeze(0);
    return (all - mean) / stddev;
  }

  // Inputs and targets of every part, by row.
  static void assign(Problem& p, const torch::Tensor& x, const torch::Tensor& y, const Parts& parts) {
    p.x_train = x.index_select(0, parts.train);
    p.x_val = x.index_select(0, parts.validation);
    p.x_test = x.index_select(0, parts.test);
    p.y_train = y.index_select(0, parts.train);
    p.y_val = y.index_select(0, parts.validation);
    p.y_test = y.index_select(0, parts.test);
  }

  // Each stage starts from its own seed, after its inputs are loaded, so that a stage trained in
  // a resumed run (where earlier models are loaded, not trained) starts exactly as in one run.
  void seed_stage(const std::string& stage) {
    const auto& names = stage_names();
    const auto index = std::find(names.begin(), names.end(), stage) - names.begin();
    torch::manual_seed(config_.seed * 7919 + static_cast<std::uint64_t>(index));
  }

  Problem make_problem(const std::string& stage, const StageSettings& s) {
    Problem p;
    p.stage = stage;
    if (stage == "autoencoder") {
      seed_stage(stage);
      const Parts parts = split_rows(unlabeled_, s.validation_fraction, config_.data.split.by, config_.seed);
      const torch::Tensor poses = to_tensor(unlabeled_.poses, unlabeled_.frames, unlabeled_.pose_dim());
      DenoisingAutoencoder ae = autoencoder();
      const Corruption corruption = config_.corruption;
      p.module = ae.ptr();
      p.forward = [ae, corruption](const torch::Tensor& x, bool training) mutable {
        return ae->forward(training ? corrupt(x, corruption) : x);
      };
      p.corrupted = corruption.kind != "none" && corruption.level > 0.0;
      assign(p, poses, poses, parts);
      return p;
    }
    const Parts parts = split_rows(neutral_, s.validation_fraction, config_.data.split.by, config_.seed + 1);
    const torch::Tensor poses = to_tensor(neutral_.poses, neutral_.frames, neutral_.pose_dim());
    if (stage == "correlation") {
      require(stage, "autoencoder");
      load_finished("autoencoder");
      torch::Tensor codes;
      {
        torch::NoGradGuard no_grad;
        autoencoder()->eval();
        codes = autoencoder()->encode(poses);
      }
      seed_stage(stage);
      CorrelationNet net = correlation();
      p.module = net.ptr();
      p.pose_targets = false;
      p.forward = [net](const torch::Tensor& x, bool) mutable { return net->forward(x); };
      assign(p, normalized_features(), codes, parts);
      return p;
    }
    require(stage, "autoencoder");
    require(stage, "correlation");
    load_finished("autoencoder");
    load_finished("correlation");
    seed_stage(stage);
    stacked_ = StackedNet(correlation(), autoencoder());
    StackedNet net = stacked_;
    p.module = net.ptr();
    p.forward = [net](const torch::Tensor& x, bool) mutable { return net->forward(x); };
    assign(p, normalized_features(), poses, parts);
    return p;
  }

  // One stage ---------------------------------------------------------------------------------
  StageResult run_stage(const std::string& stage) {
    const StageSettings& s = config_.stages.at(stage);
    if (finished_text_.count(stage) && options_.resume) {
      log(stage + ": finished earlier, kept");
      load_finished(stage);
      return parse_result(stage, finished_text_[stage]);
    }
    Problem p = make_problem(stage, s);
    const std::string ckpt = dir_ + "/checkpoints/" + stage + ".pt";
    StageResult result;
    result.stage = stage;
    result.optimizer = s.optimizer;
    metric_lines_[stage].clear();

    // The optimiser and how one epoch goes.
    std::unique_ptr<torch::optim::Optimizer> torch_opt;
    std::unique_ptr<ScaledConjugateGradient> scg;
    const int64_t chunk = s.chunk;
    // Full-batch optimisers need one objective, not a fresh random one per call: they see the
    // training inputs corrupted once (mini-batch ones draw new corruption every batch).
    torch::Tensor x_full = p.x_train;
    const bool full_batch = s.optimizer == "scg" || s.optimizer == "lbfgs";
    if (full_batch && p.corrupted) x_full = corrupt(p.x_train, config_.corruption);
    auto full_batch_objective = [&p, &x_full, chunk](const torch::Tensor& w, torch::Tensor* gradient) {
      set_flat_parameters(*p.module, w);
      p.module->zero_grad();
      const double loss = evaluate(p, x_full, p.y_train, chunk, false, gradient != nullptr);
      if (gradient) *gradient = flat_gradients(*p.module);
      return loss;
    };
    if (s.optimizer == "adam") {
      torch_opt = std::make_unique<torch::optim::Adam>(p.module->parameters(),
                                                       torch::optim::AdamOptions(s.learning_rate).weight_decay(s.weight_decay));
    } else if (s.optimizer == "sgd") {
      torch_opt = std::make_unique<torch::optim::SGD>(
          p.module->parameters(), torch::optim::SGDOptions(s.learning_rate).momentum(s.momentum).weight_decay(s.weight_decay));
    } else if (s.optimizer == "lbfgs") {
      torch_opt = std::make_unique<torch::optim::LBFGS>(
          p.module->parameters(), torch::optim::LBFGSOptions(s.learning_rate).max_iter(20).history_size(20).tolerance_grad(s.min_gradient)
                                      .line_search_fn("strong_wolfe"));
    }
    auto save_opt = [&](torch::serialize::OutputArchive& a) {
      if (torch_opt) torch_opt->save(a);
      if (scg) scg->save(a);
    };
    auto load_opt = [&](torch::serialize::InputArchive& a) {
      if (torch_opt) torch_opt->load(a);
      if (scg) scg->load(a);
    };

    LoopState state;
    if (s.optimizer == "scg") scg = std::make_unique<ScaledConjugateGradient>(full_batch_objective, flat_parameters(*p.module),
                                                                              s.scg_sigma, s.scg_lambda);
    if (options_.resume && load_checkpoint(ckpt, p, load_opt, state)) {
      log(stage + ": resuming after epoch " + std::to_string(state.epoch));
      if (scg) set_flat_parameters(*p.module, scg->weights());
    }
    metric_lines_[stage] = state.metric_lines;
    const int64_t n = p.x_train.size(0);
    const double seconds_before = state.seconds;
    long samples = 0;
    // A checkpoint taken when early stopping had already decided ends the stage here too.
    const bool already_stopped = state.bad_checks >= s.patience || (scg && state.epoch > 0 && scg->gradient_norm() < s.min_gradient);
    for (int epoch = state.epoch + 1; epoch <= s.epochs && !already_stopped; ++epoch) {
      const auto t0 = Clock::now();
      p.module->train();
      double train_loss = 0.0;
      if (s.optimizer == "adam" || s.optimizer == "sgd") {
        const torch::Tensor order = torch::randperm(n, torch::kInt64);
        double sum = 0.0;
        for (int64_t at = 0; at < n; at += s.batch_size) {
          const torch::Tensor idx = order.slice(0, at, std::min(n, at + s.batch_size));
          torch_opt->zero_grad();
          const torch::Tensor loss = torch::mse_loss(p.forward(p.x_train.index_select(0, idx), true), p.y_train.index_select(0, idx));
          loss.backward();
          torch_opt->step();
          sum += loss.item<double>() * idx.size(0);
        }
        train_loss = sum / n;
        samples += n;
      } else if (s.optimizer == "lbfgs") {
        auto closure = [&]() {
          torch_opt->zero_grad();
          const double loss = evaluate(p, x_full, p.y_train, chunk, false, true);
          return torch::tensor(loss);
        };
        train_loss = torch_opt->step(closure).item<double>();
        samples += n;
      } else {
        train_loss = scg->step();
        set_flat_parameters(*p.module, scg->weights());
        samples += 3 * n;  // gradients at w + sigma p and at the new w, and the trial loss
      }
      if (!std::isfinite(train_loss))
        throw TrainError(dir_ + ": error: stage " + stage + ", epoch " + std::to_string(epoch) +
                         ": the training loss is not finite; the last good checkpoint is kept in " + ckpt);
      p.module->eval();
      const double val = p.x_val.size(0) ? evaluate(p, p.x_val, p.y_val, chunk, false, false) : train_loss;
      const double test = evaluate(p, p.x_test, p.y_test, chunk, false, false);
      const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
      state.seconds += seconds;
      if (val < state.best_validation) {
        state.best_validation = val;
        state.bad_checks = 0;
        state.best_weights = flat_parameters(*p.module);
      } else {
        ++state.bad_checks;
      }
      state.epoch = epoch;
      const double lr = torch_opt && s.optimizer != "lbfgs" ? s.learning_rate : std::nan("");
      std::ostringstream line;
      line << "{\"stage\": \"" << stage << "\", \"epoch\": " << epoch << ", \"train_mse\": " << num(train_loss)
           << ", \"validation_mse\": " << num(val) << ", \"test_mse\": " << num(test) << ", \"learning_rate\": " << num(lr)
           << ", \"seconds\": " << num(seconds) << "}";
      state.metric_lines.push_back(line.str());
      metric_lines_[stage] = state.metric_lines;
      save_checkpoint(ckpt, p, save_opt, state);
      write_metrics();
      const double per_epoch = state.seconds / epoch;
      const std::string progress = "[" + stage + "] epoch " + std::to_string(epoch) + "/" + std::to_string(s.epochs) +
                                   " train " + num(train_loss) + " val " + num(val) + " test " + num(test) + " eta " +
                                   eta(per_epoch * (s.epochs - epoch));
      if (options_.progress) {
        std::fprintf(stderr, "\r%-110s", progress.c_str());
        std::fflush(stderr);
      } else {
        log(progress);
      }
      const bool stalled = state.bad_checks >= s.patience;
      const bool flat = scg && scg->gradient_norm() < s.min_gradient;
      if (stalled || flat) {
        log(stage + ": stopping after epoch " + std::to_string(epoch) +
            (stalled ? " (validation did not improve for " + std::to_string(s.patience) + " checks)" : " (gradient below min_gradient)"));
        break;
      }
    }
    if (options_.progress) std::fprintf(stderr, "\n");
    if (state.best_weights.defined()) set_flat_parameters(*p.module, state.best_weights);  // early stopping keeps the best
    p.module->eval();
    result.epochs = state.epoch;
    result.train_mse = evaluate(p, p.x_train, p.y_train, chunk, false, false);
    result.validation_mse = p.x_val.size(0) ? evaluate(p, p.x_val, p.y_val, chunk, false, false) : std::nan("");
    result.test_mse = evaluate(p, p.x_test, p.y_test, chunk, false, false);
    result.test_angle_deg = angle_error(p, p.x_test, p.y_test);
    result.seconds = state.seconds;
    // Poses per second of training time in this process (a resumed stage counts only what it ran).
    result.samples_per_second = state.seconds > seconds_before ? samples / (state.seconds - seconds_before) : 0.0;
    // The stage's model, then its result: a crash between the two reruns only this stage.
    torch::serialize::OutputArchive a;
    p.module->save(a);
    save_archive_atomically(a, model_path(stage));
    std::string lines;
    for (const std::string& l : state.metric_lines) lines += l + "\n";
    write_or_throw(dir_ + "/checkpoints/" + stage + ".metrics", lines);
    finished_text_[stage] = result_text(result);
    write_or_throw(dir_ + "/checkpoints/" + stage + ".result", finished_text_[stage]);
    fs::remove(ckpt);
    log(stage + ": test MSE " + num(result.test_mse) +
        (std::isfinite(result.test_angle_deg) ? ", mean joint angle error " + num(result.test_angle_deg) + " deg" : "") + ", " +
        num(result.seconds) + " s");
    return result;
  }

  static std::string result_text(const StageResult& r) {
    std::ostringstream s;
    s << "{\"stage\": \"" << r.stage << "\", \"optimizer\": \"" << r.optimizer << "\", \"epochs\": " << r.epochs
      << ", \"train_mse\": " << num(r.train_mse) << ", \"validation_mse\": " << num(r.validation_mse)
      << ", \"test_mse\": " << num(r.test_mse) << ", \"test_angle_error_deg\": " << num(r.test_angle_deg)
      << ", \"seconds\": " << num(r.seconds) << ", \"samples_per_second\": " << num(r.samples_per_second) << "}";
    return s.str();
  }

  // Reads back what result_text wrote (our own flat JSON).
  static StageResult parse_result(const std::string& stage, const std::string& text) {
    auto field = [&](const std::string& key) {
      const auto at = text.find("\"" + key + "\": ");
      if (at == std::string::npos) return std::nan("");
      const std::string rest = text.substr(at + key.size() + 4);
      return rest.rfind("null", 0) == 0 ? std::nan("") : std::stod(rest);
    };
    StageResult r;
    r.stage = stage;
    const auto opt = text.find("\"optimizer\": \"");
    if (opt != std::string::npos) r.optimizer = text.substr(opt + 14, text.find('"', opt + 14) - opt - 14);
    r.epochs = static_cast<int>(field("epochs"));
    r.train_mse = field("train_mse");
    r.validation_mse = field("validation_mse");
    r.test_mse = field("test_mse");
    r.test_angle_deg = field("test_angle_error_deg");
    r.seconds = field("seconds");
    r.samples_per_second = field("samples_per_second");
    return r;
  }

  void write_metrics() {
    std::string out;
    for (const std::string& stage : stage_names())
      for (const std::string& l : metric_lines_[stage]) out += l + "\n";
    write_or_throw(dir_ + "/metrics.jsonl", out);
  }

  void write_summary() {
    const RuntimeInfo info = runtime_info();
    std::ostringstream s;
    s << "{\n  \"config\": \"" << config_.source << "\",\n  \"seed\": " << config_.seed << ",\n  \"threads\": " << threads_
      << ",\n  \"runtime\": " << to_json(info) << ",\n  \"data\": {\"neutral_frames\": " << neutral_.frames
      << ", \"neutral_test_frames\": " << neutral_.test_frames() << ", \"unlabeled_frames\": " << unlabeled_.frames
      << ", \"unlabeled_test_frames\": " << unlabeled_.test_frames() << ", \"pose_dim\": " << neutral_.pose_dim()
      << ", \"feature_dim\": " << neutral_.feature_dim() << "},\n  \"stages\": [";
    bool first = true;
    for (const std::string& stage : stage_names()) {
      if (!finished_text_.count(stage)) continue;
      s << (first ? "\n    " : ",\n    ") << finished_text_[stage];
      first = false;
    }
    s << "\n  ]\n}\n";
    write_or_throw(dir_ + "/summary.json", s.str());
  }

  ExperimentConfig config_;
  TrainOptions options_;
  std::string dir_;
  int threads_ = 1;
  PreparedSet neutral_, unlabeled_;
  DenoisingAutoencoder autoencoder_{nullptr};
  CorrelationNet correlation_{nullptr};
  StackedNet stacked_{nullptr};
  std::map<std::string, std::vector<std::string>> metric_lines_;
  std::map<std::string, std::string> finished_text_;
};

}  // namespace

std::string run_folder(const ExperimentConfig& config) { return (fs::path(config.output) / config.name).string(); }

ModelData model_data(StackedNet& net, const ExportInfo& info, const torch::Tensor& reference_features) {
  net->eval();
  ModelData m;
  m.joint_names = info.joint_names;
  m.joint_parents = info.joint_parents;
  m.pose_joints = info.pose_joints;
  m.features = info.features;
  m.description = info.description;
  m.layers = {"input", "hidden", "decoder"};
  m.activations = {"tanh", "tanh", "linear"};
  auto tensor = [](const std::string& name, const torch::Tensor& t) {
    const torch::Tensor c = t.detach().to(torch::kFloat32).contiguous();
    NamedTensor out;
    out.name = name;
    for (int64_t d : c.sizes()) out.shape.push_back(static_cast<std::uint32_t>(d));
    out.data.assign(c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
    return out;
  };
  // Weights by their register_module names, so the loader checks them by name and shape.
  for (const auto& p : net->named_parameters()) m.tensors.push_back(tensor(p.key(), p.value()));
  const torch::Tensor mean = torch::tensor(info.feature_mean), stddev = torch::tensor(info.feature_std);
  m.tensors.push_back(tensor("features.mean", mean));
  m.tensors.push_back(tensor("features.std", stddev));
  torch::Tensor y;
  {
    torch::NoGradGuard no_grad;
    y = net->forward((reference_features - mean.unsqueeze(0)) / stddev.unsqueeze(0));
  }
  m.tensors.push_back(tensor("reference.features", reference_features));
  m.tensors.push_back(tensor("reference.poses", y));
  return m;
}

std::string export_model(const std::string& run_dir, const std::string& output, bool float16) {
  const std::string config_path = run_dir + "/config.yaml";
  if (!fs::exists(config_path)) throw TrainError(run_dir + ": error: not a run folder (no config.yaml)");
  Result<ExperimentConfig> c = load_experiment(config_path);
  if (!c) throw TrainError(c.message());
  ExperimentConfig config = c.value();
  const fs::path folder = fs::path(run_dir).lexically_normal();
  config.output = folder.parent_path().string();
  config.name = folder.filename().string();
  TrainOptions options;
  options.resume = true;
  try {
    return Run(config, options).export_only(output, float16);
  } catch (const c10::Error& e) {
    throw TrainError(run_dir + ": error: LibTorch: " + std::string(e.what_without_backtrace()));
  }
}

std::vector<StageResult> run_experiment(const ExperimentConfig& config, const TrainOptions& options) {
  try {
    return Run(config, options).execute();
  } catch (const c10::Error& e) {
    throw TrainError(run_folder(config) + ": error: LibTorch: " + std::string(e.what_without_backtrace()));
  } catch (const fs::filesystem_error& e) {
    throw TrainError(run_folder(config) + ": error: " + std::string(e.what()));
  }
}

}  // namespace decouple::train
