#include "trainer.h"

#include "checkpoint.h"
#include "core/file_io.h"
#include "core/machine.h"
#include "core/text.h"
#include "data_parts.h"
#include "distributed.h"
#include "epoch_runner.h"
#include "export.h"
#include "modules.h"
#include "optimizers.h"
#include "run_lock.h"
#include "runtime_info.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>

namespace decouple::train {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;

torch::Tensor to_tensor(const std::vector<float>& data, int64_t rows, int64_t cols) {
  return torch::from_blob(const_cast<float*>(data.data()), {rows, cols}, torch::kFloat32).clone();
}

// Inputs and targets of every part, by row; with `set`, the training rows' weights that make every
// person weigh alike (data.balance_subjects).
void assign(Problem& p, const torch::Tensor& x, const torch::Tensor& y, const Parts& parts, const PreparedSet* balanced) {
  auto rows = [](const std::vector<std::int64_t>& v) { return torch::tensor(v, torch::kInt64); };
  const torch::Tensor train = rows(parts.train), validation = rows(parts.validation), test = rows(parts.test);
  p.x_train = x.index_select(0, train);
  p.x_val = x.index_select(0, validation);
  p.x_test = x.index_select(0, test);
  p.y_train = y.index_select(0, train);
  p.y_val = y.index_select(0, validation);
  p.y_test = y.index_select(0, test);
  if (balanced) {
    const std::vector<float> w = subject_weights(*balanced, parts.train);
    p.w_train = torch::tensor(w, torch::kFloat32).unsqueeze(1);
  }
}

// One run folder: its stages in order, each from its checkpoint when resumed.
class Run {
 public:
  Run(const ExperimentConfig& c, const TrainOptions& o) : config_(c), options_(o), dir_(run_folder(c)) {}

  std::vector<StageResult> execute() {
    setup_folder();
    // Ranks on one machine share its cores: run.threads (or the cores) split between them.
    const int local = options_.group ? std::max(1, options_.local_ranks) : 1;
    const int wanted = std::max(1, (config_.run.threads > 0 ? config_.run.threads : usable_cores()) / local);
    threads_ = set_threads(wanted);
    if (threads_ < wanted)
      log("run.threads: " + std::to_string(wanted) + " capped at the " + std::to_string(threads_) + " cores this process may use");
    // All cores is the fastest on an idle machine and the slowest on a busy one (two threads
    // waiting on each other's core cost 3.5x one thread's wall time): say which it is.
    if (config_.run.threads <= 0 && threads_ > 1)
      log("run.threads: 0 uses all " + std::to_string(threads_) +
          " cores; on a machine busy with other work, --set run.threads=1 is faster");
    load_data();
    check_network_memory();
    // The folder and its config.yaml only once the data has loaded: a first start that fails on
    // its data leaves nothing that would refuse the corrected retry under the same name.
    if (lead()) {
      fs::create_directories(dir_ + "/checkpoints");
      if (!fs::exists(dir_ + "/config.yaml")) write_or_throw(dir_ + "/config.yaml", config_.to_yaml());
    }
    std::vector<StageResult> results;
    for (const Stage stage : kStages) {
      if (!options_.stages.empty() && std::find(options_.stages.begin(), options_.stages.end(), stage) == options_.stages.end()) {
        load_finished(stage);  // later stages may need it
        continue;
      }
      results.push_back(run_stage(stage));
    }
    if (!lead()) return results;
    write_summary();
    if (finished_text_.count(Stage::kFinetune)) log("exported " + export_to(dir_ + "/model.dcm", false));
    return results;
  }

  static bool verify_every_epoch() {
    const char* v = std::getenv("DECOUPLE_DIST_VERIFY");
    return v && std::string(v) == "1";
  }

  // Rank 0 (or the only process) writes the run folder; the other ranks compute alongside.
  bool lead() const { return !options_.group || options_.group->rank() == 0; }

  // Stops every rank whose `value` (a decision taken from the run folder: a stage finished, the
  // epoch resumed from) differs from rank 0's: the ranks must take the same steps.
  void agree(double value, const std::string& what) {
    if (!options_.group) return;
    torch::Tensor t = torch::tensor({value}, torch::kFloat64);
    options_.group->broadcast(t);
    if (t.item<double>() != value)
      throw TrainError(error_at(dir_, "rank " + std::to_string(options_.group->rank()) + " sees another " + what +
                                          " than rank 0 (resuming needs the run folder on a file system every rank sees)")
                           .message);
  }

  // Rank 0's weights on every rank, for the modules a stage starts from.
  void share_weights(torch::nn::Module& module) {
    if (options_.group) broadcast_parameters(*options_.group, module);
  }

  // Loads a finished run (no training) and writes its model file.
  std::string export_only(const std::string& output, bool float16) {
    lock_ = RunLock::acquire(dir_);  // a run still training would change its files under the export
    set_threads(config_.run.threads > 0 ? config_.run.threads : 1);
    load_data();
    for (const Stage stage : kStages) load_finished(stage);
    if (!stacked_) throw TrainError(error_at(dir_, "the run has no fine-tuned model (finetune.pt); train it first").message);
    return export_to(output.empty() ? dir_ + "/model.dcm" : output, float16);
  }

 private:
  std::string export_to(const std::string& path, bool float16) {
    if (!stacked_) load_finished(Stage::kFinetune);
    return write_model_file(stacked_, neutral_, config_.features, "run " + dir_ + "; config " + config_.source, path, float16,
                            options_.log);
  }

  void log(const std::string& line) const {
    if (options_.log) options_.log(line);
  }

  std::string stage_file(Stage stage, const std::string& suffix) const { return dir_ + "/checkpoints/" + enum_name(stage) + suffix; }

  void setup_folder() {
    // The lock comes before every look at the folder, so of two runs started together one sees
    // the other's config.yaml, or waits for none: it is refused.
    if (lead()) lock_ = RunLock::acquire(dir_);
    if (lead() && fs::exists(dir_ + "/config.yaml") && !options_.resume && options_.stages.empty())
      throw TrainError(
          error_at(dir_, "the run folder exists; continue it with --resume " + dir_ + " or choose another name with --set run.name=NAME")
              .message);
    // Results of stages finished earlier (resume, or a later stage run alone).
    for (const Stage stage : kStages) {
      if (Result<std::string> text = read_file(stage_file(stage, ".metrics"))) {
        std::istringstream in(text.value());
        for (std::string l; std::getline(in, l);)
          if (!l.empty()) metric_lines_[stage].push_back(l);
      }
      if (Result<std::string> text = read_file(stage_file(stage, ".result"))) finished_text_[stage] = text.value();
    }
  }

  void load_data() {
    const auto t0 = Clock::now();
    auto prepare = [&](const SetSpec& spec) {
      return value_or_throw(prepare_set(spec, config_.features, config_.data.split, config_.data.cache_dir));
    };
    neutral_ = prepare(config_.data.neutral);
    unlabeled_ = prepare(config_.data.unlabeled);
    if (neutral_.pose_names != unlabeled_.pose_names)
      throw TrainError(error_at("data", "the neutral and unlabeled sets have different pose layouts (skeletons)").message);
    log("data: neutral " + std::to_string(neutral_.frames) + " frames (" + std::to_string(neutral_.test_frames()) + " test), unlabeled " +
        std::to_string(unlabeled_.frames) + " frames (" + std::to_string(unlabeled_.test_frames()) + " test), " +
        json_number(std::chrono::duration<double>(Clock::now() - t0).count()) + " s");
  }

  // Refuses network sizes whose training would not fit in memory, before any stage allocates:
  // per float parameter its weight, gradient, two optimiser moments, the best-so-far copy and a
  // serialised checkpoint (7 x 4 bytes); per row of the largest batch or chunk, the activations
  // and their gradients of both networks.
  void check_network_memory() const {
    const NetworkSettings& n = config_.network;
    const double pose = unlabeled_.pose_dim(), feat = neutral_.feature_dim(), h = n.hidden, c = n.correlation_hidden;
    const double parameters = 2 * pose * h + h + pose + feat * c + c + c * h + h;
    double rows = 0;
    for (const StageSettings& stage : config_.stages) rows = std::max(rows, static_cast<double>(std::max(stage.batch_size, stage.chunk)));
    const double bytes = 7 * 4 * parameters + rows * 4 * 3 * (pose + h + feat + c + h);
    const Status fits =
        check_memory_estimate("network", bytes,
                              "hidden " + std::to_string(n.hidden) + " and correlation_hidden " + std::to_string(n.correlation_hidden) +
                                  " make " + number_text(parameters, 3) + " parameters; choose smaller network sizes");
    throw_if_error(fits);
  }

  // Models ------------------------------------------------------------------------------------
  DenoisingAutoencoder& autoencoder() {
    if (!autoencoder_) autoencoder_ = DenoisingAutoencoder(AutoencoderOptions{unlabeled_.pose_dim(), config_.network.hidden});
    return autoencoder_;
  }
  CorrelationNet& correlation() {
    if (!correlation_)
      correlation_ = CorrelationNet(CorrelationOptions{neutral_.feature_dim(), config_.network.correlation_hidden, config_.network.hidden});
    return correlation_;
  }

  std::string model_path(Stage stage) const { return dir_ + "/" + enum_name(stage) + ".pt"; }

  void load_finished(Stage stage) {
    if (!fs::exists(model_path(stage))) return;
    torch::serialize::InputArchive a;
    load_archive(a, model_path(stage),
                 std::string("delete it (and ") + enum_name(stage) + "'s checkpoint and result files) to train the stage again");
    switch (stage) {
      case Stage::kAutoencoder:
        autoencoder()->load(a);
        break;
      case Stage::kCorrelation:
        correlation()->load(a);
        break;
      case Stage::kFinetune:
        stacked_ = StackedNet(correlation(), autoencoder());
        stacked_->load(a);
        break;
    }
  }

  void require(Stage stage, Stage needs) {
    // The other ranks may not see rank 0's folder; they get its weights (share_weights).
    if (lead() && !fs::exists(model_path(needs)))
      throw TrainError(error_at(dir_, std::string("stage '") + enum_name(stage) + "' needs the trained " + enum_name(needs) + " (" +
                                          model_path(needs) + " not found): run stage " + enum_name(needs) + " first")
                           .message);
  }

  // The neutral set's features, standardised with the training part's statistics.
  torch::Tensor normalized_features() {
    const torch::Tensor all = to_tensor(neutral_.features, neutral_.frames, neutral_.feature_dim());
    const torch::Tensor mean = torch::tensor(neutral_.feature_stats.mean).unsqueeze(0);
    const torch::Tensor stddev = torch::tensor(neutral_.feature_stats.stddev).unsqueeze(0);
    return (all - mean) / stddev;
  }

  // Each stage starts from its own seed, after its inputs are loaded, so that a stage trained in
  // a resumed run (where earlier models are loaded, not trained) starts exactly as in one run.
  void seed_stage(Stage stage) { torch::manual_seed(config_.run.seed * 7919 + static_cast<std::uint64_t>(stage)); }

  // The stages' problems. The order of what draws from LibTorch's generator (module
  // initialisation, the seed) is part of the results: keep it.
  Problem autoencoder_problem(const StageSettings& s) {
    Problem p;
    p.stage = Stage::kAutoencoder;
    seed_stage(p.stage);
    const Parts parts = split_rows(unlabeled_, s.validation_fraction, config_.data.split.validation(), config_.run.seed);
    const torch::Tensor poses = to_tensor(unlabeled_.poses, unlabeled_.frames, unlabeled_.pose_dim());
    DenoisingAutoencoder ae = autoencoder();
    share_weights(*ae);
    const Corruption corruption = config_.network.corruption;
    p.module = ae.ptr();
    p.group = options_.group;
    p.forward = [ae, corruption](const torch::Tensor& x, bool training) mutable {
      return ae->forward(training ? corrupt(x, corruption) : x);
    };
    p.corrupted = corruption.kind != CorruptionKind::kNone && corruption.level > 0.0;
    assign(p, poses, poses, parts, config_.data.balance_subjects ? &unlabeled_ : nullptr);
    return p;
  }

  Problem neutral_problem(Stage stage, const StageSettings& s) {
    Problem p;
    p.stage = stage;
    const Parts parts = split_rows(neutral_, s.validation_fraction, config_.data.split.validation(), config_.run.seed + 1);
    const torch::Tensor poses = to_tensor(neutral_.poses, neutral_.frames, neutral_.pose_dim());
    require(stage, Stage::kAutoencoder);
    load_finished(Stage::kAutoencoder);
    share_weights(*autoencoder());
    p.group = options_.group;
    if (stage == Stage::kCorrelation) {
      torch::Tensor codes;
      {
        torch::NoGradGuard no_grad;
        autoencoder()->eval();
        codes = autoencoder()->encode(poses);
      }
      seed_stage(stage);
      CorrelationNet net = correlation();
      share_weights(*net);
      p.module = net.ptr();
      p.pose_targets = false;
      p.forward = [net, dropout = config_.network.dropout](const torch::Tensor& x, bool training) mutable {
        return training && dropout > 0.0 ? net->forward_dropping(x, dropout) : net->forward(x);
      };
      assign(p, normalized_features(), codes, parts, config_.data.balance_subjects ? &neutral_ : nullptr);
      return p;
    }
    require(stage, Stage::kCorrelation);
    load_finished(Stage::kCorrelation);
    share_weights(*correlation());
    seed_stage(stage);
    stacked_ = StackedNet(correlation(), autoencoder());
    StackedNet net = stacked_;
    p.module = net.ptr();
    p.forward = [net, dropout = config_.network.dropout](const torch::Tensor& x, bool training) mutable {
      return training && dropout > 0.0 ? net->forward_dropping(x, dropout) : net->forward(x);
    };
    assign(p, normalized_features(), poses, parts, config_.data.balance_subjects ? &neutral_ : nullptr);
    return p;
  }

  // One stage ---------------------------------------------------------------------------------
  StageResult run_stage(Stage stage) {
    const StageSettings& s = config_.stage(stage);
    agree(finished_text_.count(stage) && options_.resume ? 1.0 : 0.0, "state of stage " + std::string(enum_name(stage)));
    if (finished_text_.count(stage) && options_.resume) {
      log(std::string(enum_name(stage)) + ": finished earlier, kept");
      load_finished(stage);
      return value_or_throw(parse_result(finished_text_[stage], stage_file(stage, ".result")));
    }
    Problem p = stage == Stage::kAutoencoder ? autoencoder_problem(s) : neutral_problem(stage, s);
    const std::string ckpt = stage_file(stage, ".pt");
    metric_lines_[stage].clear();
    const std::unique_ptr<EpochRunner> runner = make_epoch_runner(p, s, config_.network.corruption);
    LoopState state;
    if (options_.resume && load_checkpoint(ckpt, *p.module, *runner, state))
      log(std::string(enum_name(stage)) + ": resuming after epoch " + std::to_string(state.epoch));
    agree(state.epoch, "checkpoint of stage " + std::string(enum_name(stage)));
    metric_lines_[stage] = state.metric_lines;
    const double seconds_before = state.seconds;
    const long samples = run_epochs(p, s, *runner, state, ckpt);
    if (state.best_weights.defined()) set_flat_parameters(*p.module, state.best_weights);  // early stopping keeps the best
    p.module->eval();
    StageResult result;
    result.stage = stage;
    result.optimizer = s.optimizer;
    result.epochs = state.epoch;
    result.train_mse = evaluate(p, p.x_train, p.y_train, s.chunk, false, false);
    result.validation_mse = p.x_val.size(0) ? evaluate(p, p.x_val, p.y_val, s.chunk, false, false) : std::nan("");
    result.test_mse = evaluate(p, p.x_test, p.y_test, s.chunk, false, false);
    result.test_angle_deg = angle_error(p, p.x_test, p.y_test);
    result.seconds = state.seconds;
    // Poses per second of training time in this process (a resumed stage counts only what it ran).
    result.samples_per_second = state.seconds > seconds_before ? samples / (state.seconds - seconds_before) : 0.0;
    finish_stage(p, result, state, ckpt);
    return result;
  }

  // The epochs from `state` on, until the schedule ends or early stopping; a checkpoint and the
  // metrics after each. Returns the samples evaluated.
  long run_epochs(Problem& p, const StageSettings& s, EpochRunner& runner, LoopState& state, const std::string& ckpt) {
    const std::string stage = enum_name(p.stage);
    long samples = 0;
    // A checkpoint taken when early stopping had already decided ends the stage here too.
    const bool already_stopped = state.bad_checks >= s.patience || (state.epoch > 0 && runner.converged());
    for (int epoch = state.epoch + 1; epoch <= s.epochs && !already_stopped; ++epoch) {
      const auto t0 = Clock::now();
      p.module->train();
      const double train_loss = runner.run_epoch(samples);
      if (!std::isfinite(train_loss))
        throw TrainError(error_at(dir_, "stage " + stage + ", epoch " + std::to_string(epoch) +
                                            ": the training loss is not finite; the last good checkpoint is kept in " + ckpt)
                             .message);
      p.module->eval();
      const double val = p.x_val.size(0) ? evaluate(p, p.x_val, p.y_val, s.chunk, false, false) : train_loss;
      const double test = evaluate(p, p.x_test, p.y_test, s.chunk, false, false);
      const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
      state.seconds += seconds;
      // A check below the best is kept; it resets patience only when it beats the best by
      // min_improvement (0: any decrease), so a validation loss that creeps down still stops.
      const bool improved = val < state.best_validation * (1.0 - s.min_improvement);
      if (val < state.best_validation) {
        state.best_validation = val;
        state.best_weights = flat_parameters(*p.module);
      }
      state.bad_checks = improved ? 0 : state.bad_checks + 1;
      state.epoch = epoch;
      state.metric_lines.push_back(metrics_line({p.stage, epoch, train_loss, val, test, runner.shown_learning_rate(), seconds}));
      metric_lines_[p.stage] = state.metric_lines;
      if (lead()) {
        save_checkpoint(ckpt, *p.module, runner, state);
        write_metrics();
      }
      show_progress("[" + stage + "] epoch " + std::to_string(epoch) + "/" + std::to_string(s.epochs) + " train " +
                    json_number(train_loss) + " val " + json_number(val) + " test " + json_number(test) + " eta " +
                    eta_text(state.seconds / epoch * (s.epochs - epoch)));
      // The ranks must hold the same weights: checked at every epoch with DECOUPLE_DIST_VERIFY=1
      // (the tests), else when the stage ends.
      const bool stalled = state.bad_checks >= s.patience, flat = runner.converged();
      if (options_.group && (verify_every_epoch() || stalled || flat || epoch == s.epochs) && !same_weights(*options_.group, *p.module))
        throw TrainError(
            error_at(dir_, "stage " + stage + ", epoch " + std::to_string(epoch) + ": the ranks hold different weights").message);
      if (stalled || flat) {
        log(stage + ": stopping after epoch " + std::to_string(epoch) +
            (stalled ? " (validation did not improve" + std::string(s.min_improvement > 0 ? " by min_improvement" : "") + " for " +
                           std::to_string(s.patience) + " checks)"
                     : " (gradient below min_gradient)"));
        break;
      }
    }
    if (options_.progress) std::fprintf(stderr, "\n");
    return samples;
  }

  void show_progress(const std::string& line) const {
    if (!options_.progress) return log(line);
    std::fprintf(stderr, "\r%-110s", line.c_str());
    std::fflush(stderr);
  }

  // The stage's model, then its result: a crash between the two reruns only this stage.
  void finish_stage(Problem& p, const StageResult& result, const LoopState& state, const std::string& ckpt) {
    finished_text_[p.stage] = result_text(result);
    if (!lead()) return;
    torch::serialize::OutputArchive a;
    p.module->save(a);
    save_archive_atomically(a, model_path(p.stage));
    std::string lines;
    for (const std::string& l : state.metric_lines) lines += l + "\n";
    write_or_throw(stage_file(p.stage, ".metrics"), lines);
    write_or_throw(stage_file(p.stage, ".result"), finished_text_[p.stage]);
    fs::remove(ckpt);
    log(std::string(enum_name(p.stage)) + ": test MSE " + json_number(result.test_mse) +
        (std::isfinite(result.test_angle_deg) ? ", mean joint angle error " + json_number(result.test_angle_deg) + " deg" : "") + ", " +
        json_number(result.seconds) + " s");
  }

  void write_metrics() {
    std::string out;
    for (const Stage stage : kStages)
      for (const std::string& l : metric_lines_[stage]) out += l + "\n";
    write_or_throw(dir_ + "/metrics.jsonl", out);
  }

  // The clips of `set` in its test part (a clip split by frames is listed when any frame is).
  static std::vector<std::string> test_clips(const PreparedSet& set) {
    std::vector<std::string> out;
    for (const auto& c : set.clips)
      if (std::any_of(set.is_test.begin() + c.first_frame, set.is_test.begin() + c.first_frame + c.frames,
                      [](std::uint8_t t) { return t; }))
        out.push_back(c.source);
    return out;
  }

  void write_summary() {
    RunFacts f{config_.source,          config_.run.seed,         threads_,
               to_json(runtime_info()), neutral_.frames,          neutral_.test_frames(),
               unlabeled_.frames,       unlabeled_.test_frames(), neutral_.pose_dim(),
               neutral_.feature_dim(),  test_clips(neutral_),     test_clips(unlabeled_)};
    f.ranks = options_.group ? options_.group->world() : 1;
    std::vector<std::string> results;
    for (const Stage stage : kStages)
      if (finished_text_.count(stage)) results.push_back(finished_text_[stage]);
    write_or_throw(dir_ + "/summary.json", summary_text(f, results));
  }

  ExperimentConfig config_;
  TrainOptions options_;
  std::string dir_;
  std::optional<RunLock> lock_;  // held by the lead process from setup_folder on
  int threads_ = 1;
  PreparedSet neutral_, unlabeled_;
  DenoisingAutoencoder autoencoder_{nullptr};
  CorrelationNet correlation_{nullptr};
  StackedNet stacked_{nullptr};
  std::map<Stage, std::vector<std::string>> metric_lines_;
  std::map<Stage, std::string> finished_text_;
};

}  // namespace

std::string run_folder(const ExperimentConfig& config) { return (fs::path(config.run.output) / config.run.name).string(); }

std::string export_model(const std::string& run_dir, const std::string& output, bool float16) {
  const std::string config_path = run_dir + "/config.yaml";
  if (!fs::exists(config_path)) throw TrainError(error_at(run_dir, "not a run folder (no config.yaml)").message);
  ExperimentConfig config = value_or_throw(load_experiment(config_path));
  const fs::path folder = fs::path(run_dir).lexically_normal();
  config.run.output = folder.parent_path().string();
  config.run.name = folder.filename().string();
  TrainOptions options;
  options.resume = true;
  try {
    return Run(config, options).export_only(output, float16);
  } catch (const c10::Error& e) {
    throw TrainError(error_at(run_dir, "LibTorch: " + std::string(e.what_without_backtrace())).message);
  }
}

std::vector<StageResult> run_experiment(const ExperimentConfig& config, const TrainOptions& options) {
  // The ranks of a distributed batch would each need the one process's dropout mask.
  if (options.group && options.group->world() > 1 && config.network.dropout > 0.0)
    throw TrainError(error_at(config.source, "network.dropout: trains on one process only (not with --nproc or WORLD_SIZE)").message);
  try {
    return Run(config, options).execute();
  } catch (const c10::Error& e) {
    throw TrainError(error_at(run_folder(config), "LibTorch: " + std::string(e.what_without_backtrace())).message);
  } catch (const fs::filesystem_error& e) {
    throw TrainError(error_at(run_folder(config), std::string(e.what())).message);
  }
}

}  // namespace decouple::train
