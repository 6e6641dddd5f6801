#include "cross_validation.h"

#include "study_runs.h"

#include "core/enum_names.h"
#include "core/file_io.h"
#include "core/text.h"
#include "data/dataset.h"
#include "motion/asf_amc.h"
#include "runtime/actor.h"
#include "runtime/adapt.h"
#include "runtime/clip_split.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <random>
#include <set>
#include <sstream>

namespace decouple::train {
namespace fs = std::filesystem;
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// Every person the config's clips hold (both sets), dealt into `folds` folds: sorted, shuffled by
// `seed` (Fisher-Yates on mt19937_64, the same on every platform) and dealt in turn, so folds
// differ in size by at most one person and none is empty.
std::vector<std::vector<std::string>> deal_subjects(const ExperimentConfig& c, int folds) {
  std::set<std::string> unique;
  for (const SetSpec* set : {&c.data.neutral, &c.data.unlabeled}) {
    if (set->synthetic)
      throw TrainError(
          error_at(c.source, "data." + set->name + ".synthetic: cv holds people out, and the synthetic corpus names none; give clip files")
              .message);
    for (const std::string& f : set->files) unique.insert(clip_subject(f));
  }
  std::vector<std::string> subjects(unique.begin(), unique.end());
  if (static_cast<int>(subjects.size()) < folds)
    throw TrainError(error_at("decouple-train cv", "--folds " + std::to_string(folds) + ": the config's clips hold only " +
                                                       std::to_string(subjects.size()) + " people")
                         .message);
  std::mt19937_64 rng(c.data.split.seed);
  for (std::size_t i = subjects.size() - 1; i > 0; --i) std::swap(subjects[i], subjects[rng() % (i + 1)]);
  std::vector<std::vector<std::string>> out(folds);
  for (std::size_t i = 0; i < subjects.size(); ++i) out[i % folds].push_back(subjects[i]);
  for (auto& f : out) std::sort(f.begin(), f.end());
  return out;
}

std::vector<std::string> string_list(const nlohmann::json& j, const char* key, const std::string& path) {
  if (!j.contains("data") || !j["data"].contains(key) || !j["data"][key].is_array())
    throw TrainError(error_at(path, std::string("no data.") + key + " list; delete the run to train it again").message);
  return j["data"][key].get<std::vector<std::string>>();
}

// The held-out clips of a finished fold run: its neutral test clips, then the unlabeled test clips
// that are not neutral ones (the held-out people's expressive clips).
std::vector<CvClip> held_out_clips(const std::string& run) {
  const std::string path = run + "/summary.json";
  const nlohmann::json j = nlohmann::json::parse(value_or_throw(read_file(path)), nullptr, false);
  if (j.is_discarded()) throw TrainError(error_at(path, "not a run summary").message);
  const std::vector<std::string> neutral = string_list(j, "neutral_test_clips", path);
  std::vector<CvClip> out;  // the clips as people captured them: not the mirror images of data.*.mirror
  for (const std::string& s : neutral)
    if (clip_file(s) == s) out.push_back({s, clip_subject(s), false});
  for (const std::string& s : string_list(j, "unlabeled_test_clips", path))
    if (clip_file(s) == s && std::find(neutral.begin(), neutral.end(), s) == neutral.end()) out.push_back({s, clip_subject(s), true});
  return out;
}

SplitSettings cv_settings(const ActorConstants& actor, bool finger_posture_from_take) {
  SplitSettings settings{ActivityFilter{}, false, actor};
  settings.finger_posture_from_take = finger_posture_from_take;
  return settings;
}

// The mean E* of `split` split again with `actor` and the fingers' posture from the take or the
// model (resplit: the mapping, features and B are the split's).
double e_again(const ClipSplit& split, const ActorConstants& actor, bool finger_posture_from_take, const std::string& source,
               std::vector<std::pair<std::string, double>>* joints = nullptr) {
  const ClipSplit s = value_or_throw(resplit(split, cv_settings(actor, finger_posture_from_take), source));
  if (joints) *joints = joint_expression_deg(s);
  return mean_expression_deg(s);
}

// Scores `clips` with the fold's model: each split as it is, then with a calibration of its person
// from another of their held-out neutral clips (the next one in order for a neutral clip, the first
// for an expressive one), never from the clip scored; from the one that moves most like it; and
// from every other one.
void score_clips(const ExperimentConfig& c, const std::string& run, std::vector<CvClip>& clips,
                 const std::function<void(const std::string&)>& log) {
  const Decoupler model = value_or_throw(Decoupler::load(run + "/model.dcm"));
  std::vector<ClipSplit> splits;
  for (CvClip& clip : clips) {
    const SetSpec& set = clip.expressive ? c.data.unlabeled : c.data.neutral;
    const Clip input = value_or_throw(read_clip(clip.source, ClipReadOptions{set.asf, set.amc_frame_rate}));
    splits.push_back(value_or_throw(split_whole_clip(model, input, MapRequest{}, cv_settings({}, true), clip.source)));
    clip.e_deg = mean_expression_deg(splits.back());
    clip.joints = joint_expression_deg(splits.back());
    clip.e_finger_model_deg = e_again(splits.back(), {}, false, clip.source);
  }
  std::vector<std::vector<double>> motion;
  for (std::size_t i = 0; i < splits.size(); ++i) {
    motion.push_back(take_motion(splits[i], model));
    clips[i].speed = motion_speed(motion.back());
  }
  std::map<std::string, std::vector<int>> neutral_of;  // a person's neutral clips, in order
  for (int i = 0; i < static_cast<int>(clips.size()); ++i)
    if (!clips[i].expressive) neutral_of[clips[i].subject].push_back(i);
  // Calibrations by the clips made from, so a person's expressive clips share theirs.
  std::map<std::vector<int>, ActorCalibration> calibrations;
  auto calibration = [&](const std::vector<int>& from) -> const ActorCalibration& {
    auto made = calibrations.find(from);
    if (made != calibrations.end()) return made->second;
    std::vector<const ClipSplit*> takes;
    std::vector<std::string> names;
    for (const int k : from) takes.push_back(&splits[k]), names.push_back(clips[k].source);
    return calibrations.emplace(from, value_or_throw(calibrate_actor(model, takes, names, ActivityFilter{}))).first->second;
  };
  // Adapted models by the clip adapted to (runtime/adapt.h), and a clip's E* split by one.
  std::map<int, Decoupler> adapted;
  auto e_adapted = [&](int take, int i) {
    auto made = adapted.find(take);
    if (made == adapted.end()) {
      const ModelData m = value_or_throw(
          adapt_model(model, {&splits[take]}, AdaptSettings{}, WeightStorage::kFloat32, model.model().description, clips[take].source));
      made = adapted.emplace(take, value_or_throw(Decoupler::from_bytes(encode_model(m), clips[take].source))).first;
    }
    return mean_expression_deg(
        value_or_throw(split_whole_clip(made->second, splits[i].input, MapRequest{}, cv_settings({}, true), clips[i].source)));
  };
  for (int i = 0; i < static_cast<int>(clips.size()); ++i) {
    const std::vector<int>& own = neutral_of[clips[i].subject];
    int other = -1;
    if (clips[i].expressive && !own.empty()) other = own.front();
    if (!clips[i].expressive && own.size() >= 2) other = own[(std::find(own.begin(), own.end(), i) - own.begin() + 1) % own.size()];
    if (other < 0) continue;
    const ActorConstants offset = actor_constants(calibration({other}), model);  // one take: one constant
    clips[i].e_calibrated_deg = e_again(splits[i], offset, true, clips[i].source, &clips[i].joints_calibrated);
    clips[i].e_finger_model_calibrated_deg = e_again(splits[i], offset, false, clips[i].source);
    clips[i].calibrated_on = clips[other].source;
    const int alike = most_alike(motion, own, i);
    clips[i].e_calibrated_alike_deg = e_again(splits[i], actor_constants(calibration({alike}), model), true, clips[i].source);
    clips[i].calibrated_on_alike = clips[alike].source;
    clips[i].e_adapted_deg = e_adapted(other, i);
    clips[i].e_adapted_alike_deg = e_adapted(alike, i);
    // Calibrated on every other neutral clip of the person (all of them for an expressive clip):
    // what a user who calibrates on several takes gets, following the motion when there are two
    // or more (runtime/actor_constants.h).
    std::vector<int> every;
    for (const int k : own)
      if (k != i) every.push_back(k);
    clips[i].e_calibrated_every_deg = e_again(splits[i], actor_constants(calibration(every), model), true, clips[i].source);
    clips[i].calibrated_on_every = static_cast<int>(every.size());
    if (log && (i + 1) % 10 == 0) log("cv: " + run + ": calibrated " + std::to_string(i + 1) + " of " + std::to_string(clips.size()));
  }
}

}  // namespace

double auc(const std::vector<double>& positive, const std::vector<double>& negative) {
  if (positive.empty() || negative.empty()) return -1;
  double wins = 0.0;
  for (double p : positive)
    for (double n : negative) wins += p > n ? 1.0 : p == n ? 0.5 : 0.0;
  return wins / (static_cast<double>(positive.size()) * static_cast<double>(negative.size()));
}

CvScore cv_score(const std::vector<CvClip>& clips) {
  CvScore s;
  std::vector<double> neutral, expressive, neutral_cal, expressive_cal;
  for (const CvClip& c : clips) {
    (c.expressive ? expressive : neutral).push_back(c.e_deg);
    if (c.e_calibrated_deg >= 0) (c.expressive ? expressive_cal : neutral_cal).push_back(c.e_calibrated_deg);
  }
  auto mean = [](const std::vector<double>& v) {
    double sum = 0.0;
    for (double x : v) sum += x;
    return v.empty() ? -1.0 : sum / static_cast<double>(v.size());
  };
  s.neutral = static_cast<int>(neutral.size());
  s.expressive = static_cast<int>(expressive.size());
  s.calibrated = static_cast<int>(neutral_cal.size());
  s.neutral_e_deg = std::max(0.0, mean(neutral));
  s.neutral_e_calibrated_deg = mean(neutral_cal);
  s.auc = auc(expressive, neutral);
  s.auc_calibrated = auc(expressive_cal, neutral_cal);
  return s;
}

std::vector<CvClip> with_calibration(std::vector<CvClip> clips, double CvClip::*other) {
  for (CvClip& c : clips) c.e_calibrated_deg = c.*other;
  return clips;
}

int most_alike(const std::vector<std::vector<double>>& motion, const std::vector<int>& candidates, int self) {
  int best = -1;
  double best_d2 = 0.0;
  for (const int k : candidates) {
    if (k == self) continue;
    double d2 = 0.0;
    for (std::size_t i = 0; i < motion[self].size() && i < motion[k].size(); ++i) d2 += std::pow(motion[self][i] - motion[k][i], 2);
    if (best < 0 || d2 < best_d2) best = k, best_d2 = d2;
  }
  return best;
}

std::vector<CvClip> with_finger_posture_from_model(std::vector<CvClip> clips) {
  for (CvClip& c : clips) {
    c.e_deg = c.e_finger_model_deg;
    c.e_calibrated_deg = c.e_finger_model_calibrated_deg;
  }
  return clips;
}

std::vector<CvJoint> cv_joints(const std::vector<CvClip>& clips) {
  std::map<std::string, std::array<double, 4>> sums;  // sum and count as they are, then calibrated
  std::vector<std::string> order;
  for (const CvClip& c : clips) {
    if (c.expressive) continue;
    for (const auto& [joint, e] : c.joints) {
      if (!sums.count(joint)) order.push_back(joint);
      sums[joint][0] += e, sums[joint][1] += 1;
    }
    for (const auto& [joint, e] : c.joints_calibrated) sums[joint][2] += e, sums[joint][3] += 1;
  }
  std::vector<CvJoint> out;
  for (const std::string& j : order) {
    const std::array<double, 4>& s = sums[j];
    out.push_back({j, s[0] / s[1], s[3] > 0 ? s[2] / s[3] : -1.0});
  }
  std::stable_sort(out.begin(), out.end(), [](const CvJoint& a, const CvJoint& b) { return a.e_deg > b.e_deg; });
  return out;
}

namespace {

// A number for the tables: `digits` decimals, "-" for the -1 of "none".
std::string shown(double v, int digits) { return v < 0 ? std::string("-") : fixed_text(v, digits); }
nlohmann::ordered_json optional_number(double v) { return v < 0 ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(v); }

double stage_mse(const CvFold& f, Stage stage) {
  for (const StageResult& r : f.stages)
    if (r.stage == stage) return r.test_mse;
  return -1;
}

nlohmann::ordered_json score_json(const CvScore& s) {
  return {{"neutral_clips", s.neutral},
          {"expressive_clips", s.expressive},
          {"calibrated_neutral_clips", s.calibrated},
          {"neutral_e_deg", s.neutral_e_deg},
          {"neutral_e_calibrated_deg", optional_number(s.neutral_e_calibrated_deg)},
          {"auc", optional_number(s.auc)},
          {"auc_calibrated", optional_number(s.auc_calibrated)}};
}

// The mean over the folds that have both kinds of clips of each fold's own AUC (each from one
// model), -1 when none has: pooling clips scored by different models mixes their scales.
std::pair<double, double> within_fold_auc(const std::vector<CvFold>& folds) {
  double sum = 0.0, sum_calibrated = 0.0;
  int n = 0, n_calibrated = 0;
  for (const CvFold& f : folds) {
    const CvScore s = cv_score(f.clips);
    if (s.auc >= 0) sum += s.auc, ++n;
    if (s.auc_calibrated >= 0) sum_calibrated += s.auc_calibrated, ++n_calibrated;
  }
  return {n ? sum / n : -1.0, n_calibrated ? sum_calibrated / n_calibrated : -1.0};
}

// The folds with each clip's scores changed by `change` (with_finger_posture_from_model, ...).
std::vector<CvFold> with_clips(std::vector<CvFold> folds, std::vector<CvClip> (*change)(std::vector<CvClip>)) {
  for (CvFold& f : folds) f.clips = change(std::move(f.clips));
  return folds;
}

// The folds with each clip's e_calibrated_deg its `other` (with_calibration).
std::vector<CvFold> calibrated_by(std::vector<CvFold> folds, double CvClip::*other) {
  for (CvFold& f : folds) f.clips = with_calibration(std::move(f.clips), other);
  return folds;
}

std::vector<CvClip> pooled(const std::vector<CvFold>& folds) {
  std::vector<CvClip> all;
  for (const CvFold& f : folds) all.insert(all.end(), f.clips.begin(), f.clips.end());
  return all;
}

// What `folds` show calibrated, for another way of calibrating (with_calibration_on_...).
nlohmann::ordered_json calibrated_json(const std::vector<CvFold>& folds) {
  const CvScore s = cv_score(pooled(folds));
  return {{"calibrated_neutral_clips", s.calibrated},
          {"neutral_e_calibrated_deg", optional_number(s.neutral_e_calibrated_deg)},
          {"auc_calibrated", optional_number(s.auc_calibrated)},
          {"auc_within_folds_calibrated", optional_number(within_fold_auc(folds).second)}};
}

// cv.md's line for another way of calibrating: `how`, then what `folds` show calibrated.
std::string calibrated_sentence(const std::vector<CvFold>& folds, const std::string& how) {
  const CvScore s = cv_score(pooled(folds));
  return "\n" + how + ": mean E* " + shown(s.neutral_e_calibrated_deg, 2) + " (" + std::to_string(s.calibrated) +
         " clips); AUC within folds " + shown(within_fold_auc(folds).second, 3) + ", pooled " + shown(s.auc_calibrated, 3) + ".\n";
}

// Per fold, the mean E* of held-out neutral clips without calibration, calibrated on the next clip
// and on the most alike one, adapted to the most alike one, and of the expressive ones, against
// the fold.
Status plot_cv(const std::vector<CvFold>& folds, const std::string& png, const std::string& gnuplot) {
  std::ostringstream script;
  script << "set title 'Held-out people: mean E* per fold'\nset xlabel 'fold'\nset ylabel 'mean E* (degrees)'\n"
         << "set grid\nset key below\nset xtics 1\nset yrange [0:*]\nset datafile missing 'NaN'\n$data << EOD\n";
  for (const CvFold& f : folds) {
    const CvScore s = cv_score(f.clips);
    std::vector<double> expressive;
    for (const CvClip& c : f.clips)
      if (c.expressive) expressive.push_back(c.e_deg);
    double mean = 0.0;
    for (double e : expressive) mean += e / static_cast<double>(expressive.size());
    auto cell = [](double v) { return v < 0 ? std::string("NaN") : number_text(v, 6); };
    const CvScore alike = cv_score(with_calibration(f.clips, &CvClip::e_calibrated_alike_deg));
    const CvScore adapted = cv_score(with_calibration(f.clips, &CvClip::e_adapted_alike_deg));
    script << f.fold << ' ' << cell(s.neutral_e_deg) << ' ' << cell(s.neutral_e_calibrated_deg) << ' '
           << (expressive.empty() ? std::string("NaN") : number_text(mean, 6)) << ' ' << cell(alike.neutral_e_calibrated_deg) << ' '
           << cell(adapted.neutral_e_calibrated_deg) << '\n';
  }
  script << "EOD\nplot $data using 1:2 with linespoints lw 2 pt 7 title 'neutral', "
         << "$data using 1:3 with linespoints lw 2 pt 5 title 'neutral, calibrated on the next clip', "
         << "$data using 1:5 with linespoints lw 2 pt 13 title 'neutral, calibrated on the most alike clip', "
         << "$data using 1:6 with linespoints lw 2 pt 11 title 'neutral, adapted to the most alike clip', "
         << "$data using 1:4 with linespoints lw 2 pt 9 title 'expressive'\n";
  return draw_plot(script.str(), png, gnuplot);
}

}  // namespace

std::string cv_json(const std::vector<CvFold>& folds, int planned, const std::string& config, const std::vector<std::string>& sets) {
  nlohmann::ordered_json out = {{"config", config}, {"sets", sets}, {"folds", folds.size()}, {"folds_planned", planned}};
  nlohmann::ordered_json per_fold = nlohmann::ordered_json::array();
  for (const CvFold& f : folds) {
    nlohmann::ordered_json stages = nlohmann::ordered_json::array();
    for (const StageResult& r : f.stages)
      stages.push_back({{"stage", enum_name(r.stage)}, {"test_mse", r.test_mse}, {"epochs", r.epochs}, {"seconds", r.seconds}});
    nlohmann::ordered_json clips = nlohmann::ordered_json::array();
    for (const CvClip& c : f.clips)
      clips.push_back({{"clip", c.source},
                       {"subject", c.subject},
                       {"expressive", c.expressive},
                       {"speed", c.speed},
                       {"e_deg", c.e_deg},
                       {"e_calibrated_deg", optional_number(c.e_calibrated_deg)},
                       {"calibrated_on", c.calibrated_on},
                       {"e_calibrated_alike_deg", optional_number(c.e_calibrated_alike_deg)},
                       {"calibrated_on_alike", c.calibrated_on_alike},
                       {"e_calibrated_every_deg", optional_number(c.e_calibrated_every_deg)},
                       {"calibrated_on_every", c.calibrated_on_every},
                       {"e_adapted_deg", optional_number(c.e_adapted_deg)},
                       {"e_adapted_alike_deg", optional_number(c.e_adapted_alike_deg)},
                       {"e_finger_model_deg", c.e_finger_model_deg},
                       {"e_finger_model_calibrated_deg", optional_number(c.e_finger_model_calibrated_deg)}});
    per_fold.push_back({{"fold", f.fold},
                        {"run", f.run},
                        {"subjects", f.subjects},
                        {"stages", stages},
                        {"score", score_json(cv_score(f.clips))},
                        {"score_finger_posture_model", score_json(cv_score(with_finger_posture_from_model(f.clips)))},
                        {"train_seconds", f.train_seconds},
                        {"score_seconds", f.score_seconds},
                        {"clips", clips}});
  }
  out["per_fold"] = per_fold;
  out["pooled"] = score_json(cv_score(pooled(folds)));
  const auto [within, within_calibrated] = within_fold_auc(folds);
  out["pooled"]["auc_within_folds"] = optional_number(within);
  out["pooled"]["auc_within_folds_calibrated"] = optional_number(within_calibrated);
  nlohmann::ordered_json joints = nlohmann::ordered_json::array();
  for (const CvJoint& j : cv_joints(pooled(folds)))
    joints.push_back({{"joint", j.joint}, {"e_deg", j.e_deg}, {"e_calibrated_deg", optional_number(j.e_calibrated_deg)}});
  out["pooled"]["neutral_joints"] = joints;
  const std::vector<CvFold> model = with_clips(folds, with_finger_posture_from_model);
  out["finger_posture_model"] = score_json(cv_score(pooled(model)));
  const auto [model_within, model_within_calibrated] = within_fold_auc(model);
  out["finger_posture_model"]["auc_within_folds"] = optional_number(model_within);
  out["finger_posture_model"]["auc_within_folds_calibrated"] = optional_number(model_within_calibrated);
  out["calibrated_on_the_most_alike_take"] = calibrated_json(calibrated_by(folds, &CvClip::e_calibrated_alike_deg));
  out["calibrated_on_every_other_take"] = calibrated_json(calibrated_by(folds, &CvClip::e_calibrated_every_deg));
  out["adapted_to_the_next_take"] = calibrated_json(calibrated_by(folds, &CvClip::e_adapted_deg));
  out["adapted_to_the_most_alike_take"] = calibrated_json(calibrated_by(folds, &CvClip::e_adapted_alike_deg));
  return out.dump(2) + "\n";
}

std::string cv_markdown(const std::vector<CvFold>& folds, const std::string& config) {
  std::string md = "# Subject-wise cross-validation of " + config +
                   "\n\nEach fold holds its people out of both data sets and is scored on their clips: mean E* (degrees, over "
                   "the joints the model splits and the frames, then over clips) of their neutral clips as they are and "
                   "calibrated (an actor calibration from another neutral clip of the same person, never the clip scored), "
                   "and the AUC of their expressive clips against their neutral ones by that score (0.5 is chance). Test MSE "
                   "over the held-out people's frames; seconds of training and of scoring.\n\n"
                   "| fold | people | neutral clips | expressive clips | autoencoder test MSE | fine-tuned test MSE | mean E* | "
                   "calibrated | AUC | AUC calibrated | train s | score s |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  double train = 0.0, score = 0.0;
  for (const CvFold& f : folds) {
    const CvScore s = cv_score(f.clips);
    std::string people;
    for (const std::string& p : f.subjects) people += (people.empty() ? "" : " ") + p;
    md += "| " + std::to_string(f.fold) + " | " + people + " | " + std::to_string(s.neutral) + " | " + std::to_string(s.expressive) +
          " | " + shown(stage_mse(f, Stage::kAutoencoder), 4) + " | " + shown(stage_mse(f, Stage::kFinetune), 4) + " | " +
          shown(s.neutral_e_deg, 2) + " | " + shown(s.neutral_e_calibrated_deg, 2) + " (" + std::to_string(s.calibrated) + ") | " +
          shown(s.auc, 3) + " | " + shown(s.auc_calibrated, 3) + " | " + fixed_text(f.train_seconds, 0) + " | " +
          fixed_text(f.score_seconds, 1) + " |\n";
    train += f.train_seconds;
    score += f.score_seconds;
  }
  const CvScore p = cv_score(pooled(folds));
  const std::pair<double, double> within = within_fold_auc(folds);
  md += "| all | | " + std::to_string(p.neutral) + " | " + std::to_string(p.expressive) + " | | | " + shown(p.neutral_e_deg, 2) + " | " +
        shown(p.neutral_e_calibrated_deg, 2) + " (" + std::to_string(p.calibrated) + ") | " + shown(p.auc, 3) + " | " +
        shown(p.auc_calibrated, 3) + " | " + fixed_text(train, 0) + " | " + fixed_text(score, 1) + " |\n\n" +
        "The last row pools every fold's clips (AUCs over the pooled scores); calibrated means count the clips in brackets, "
        "those whose person has another neutral clip held out. Within folds (each fold's own model, the mean over the folds "
        "that hold both kinds of clips) the AUC is " +
        shown(within.first, 3) + ", calibrated " + shown(within.second, 3) + ".\n";
  const std::vector<CvFold> model = with_clips(folds, with_finger_posture_from_model);
  const CvScore t = cv_score(pooled(model));
  const std::pair<double, double> model_within = within_fold_auc(model);
  md +=
      "\nThe splits above take the fingers' and thumbs' posture from each clip (the default, `--finger-posture take`). "
      "With the model's prediction for them (`--finger-posture model`): mean E* " +
      shown(t.neutral_e_deg, 2) + ", calibrated " + shown(t.neutral_e_calibrated_deg, 2) + "; AUC within folds " +
      shown(model_within.first, 3) + ", calibrated " + shown(model_within.second, 3) + "; pooled " + shown(t.auc, 3) + ", calibrated " +
      shown(t.auc_calibrated, 3) + ".\n";
  md += calibrated_sentence(calibrated_by(folds, &CvClip::e_calibrated_alike_deg),
                            "Calibrated on the other neutral clip of the person that moves most like the clip scored (the nearest "
                            "mean of the hips' velocity features) instead of the next one in order");
  md += calibrated_sentence(calibrated_by(folds, &CvClip::e_calibrated_every_deg),
                            "Calibrated on every other neutral clip of the person instead of one (all of them for an expressive "
                            "clip; from two or more, each frame takes the constants of the takes it moves like, as `decouple "
                            "calibrate` on several takes does)");
  md += calibrated_sentence(calibrated_by(folds, &CvClip::e_adapted_deg),
                            "Adapted instead of calibrated (`decouple adapt`: the model's output layer refitted to the take, no "
                            "constant), to the next neutral clip in order");
  md += calibrated_sentence(calibrated_by(folds, &CvClip::e_adapted_alike_deg), "Adapted to the most alike neutral clip");
  const std::vector<CvJoint> joints = cv_joints(pooled(folds));
  md += "\nWhere the held-out neutral clips' E* is (every fold pooled; the " + std::to_string(std::min<std::size_t>(10, joints.size())) +
        " joints of largest mean E*, degrees; the mean above is over all " + std::to_string(joints.size()) +
        "):\n\n| joint | mean E* | calibrated |\n|---|---|---|\n";
  for (std::size_t j = 0; j < std::min<std::size_t>(10, joints.size()); ++j)
    md += "| " + joints[j].joint + " | " + shown(joints[j].e_deg, 2) + " | " + shown(joints[j].e_calibrated_deg, 2) + " |\n";
  return md;
}

std::string run_cv(const CvOptions& o) {
  if (o.folds < 2 || o.folds > 64) throw TrainError(error_at("decouple-train cv", "--folds must be from 2 to 64").message);
  const ExperimentConfig base = value_or_throw(load_experiment(o.config, o.sets));
  const std::string folder = (fs::path(base.run.output) / (base.run.name + "-cv")).lexically_normal().string();
  const std::vector<std::vector<std::string>> dealt = deal_subjects(base, o.folds);
  std::vector<CvFold> folds;
  for (int k = 0; k < o.folds; ++k) {
    ExperimentConfig c = base;
    c.data.split.by = SplitBy::kSubject;
    c.data.split.test_subjects = dealt[k];
    c.data.split.folds = 0;
    c.run.output = folder;
    c.run.name = "fold" + std::to_string(k);
    TrainOptions t;
    t.progress = o.progress;
    t.log = o.log;
    train_or_keep(c, t, "fold " + std::to_string(k + 1) + " of " + std::to_string(o.folds));
    CvFold f;
    f.fold = k;
    f.run = run_folder(c);
    f.subjects = dealt[k];
    f.stages = recorded_stages(f.run);
    for (const StageResult& r : f.stages) f.train_seconds += r.seconds;
    f.clips = held_out_clips(f.run);
    const Clock::time_point start = Clock::now();
    score_clips(c, f.run, f.clips, o.log);
    f.score_seconds = seconds_since(start);
    if (o.log) {
      const CvScore s = cv_score(f.clips);
      o.log("cv: fold " + std::to_string(k) + ": mean E* " + shown(s.neutral_e_deg, 2) + " degrees on " + std::to_string(s.neutral) +
            " neutral clips, " + shown(s.neutral_e_calibrated_deg, 2) + " calibrated; AUC " + shown(s.auc, 3));
    }
    folds.push_back(std::move(f));
    // Written after every fold, so an interrupted study shows what it measured.
    throw_if_error(write_file_atomically(folder + "/cv.json", cv_json(folds, o.folds, o.config, o.sets)));
    throw_if_error(write_file_atomically(folder + "/cv.md", cv_markdown(folds, o.config)));
  }
  const std::string png = folder + "/cv.png";
  plot_or_note(
      o.gnuplot, png, [&] { return plot_cv(folds, png, o.gnuplot); }, o.log);
  return folder;
}

}  // namespace decouple::train
