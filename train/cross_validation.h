#pragma once
// `decouple-train cv`: subject-wise cross-validation of an experiment config. Each of N folds holds
// a set of people out of both data sets (data.split.by: subject, every subject held out exactly
// once), trains on the rest, and scores the held-out people's clips with its model: the mean E* of
// their neutral clips without and with an actor calibration (made from another neutral clip of the
// same person, never the clip scored), and how well that score tells their expressive clips from
// their neutral ones (AUC). No LibTorch in this header.

#include "trainer.h"

#include <functional>
#include <string>
#include <vector>

namespace decouple::train {

struct CvOptions {
  std::string config;                           ///< experiment config (YAML)
  std::vector<std::string> sets;                ///< key=value overrides, applied to every fold
  int folds = 4;                                ///< 2 to 64
  std::string gnuplot = "gnuplot";              ///< the plotting program; "" skips the plot
  std::function<void(const std::string&)> log;  ///< progress lines; null = silent
  bool progress = false;                        ///< live progress lines within each run (terminals)
};

/// One held-out clip, scored by its fold's model.
struct CvClip {
  std::string source;   ///< its file
  std::string subject;  ///< clip_subject(source)
  bool expressive = false;
  double speed = 0.0;              ///< how fast it moves: motion_speed of its take_motion (runtime/actor.h), actor heights a second
  double e_deg = 0.0;              ///< mean_expression_deg of its split (runtime/clip_split.h)
  double e_calibrated_deg = -1;    ///< the same with the calibration, or -1 when its person has no other neutral clip
  std::string calibrated_on = {};  ///< the neutral clip the calibration was made from ("" without one)
  /// e_calibrated_deg with a calibration from every other held-out neutral clip of the person
  /// (all of them for an expressive clip; following the motion from two or more), and how many
  /// that was; -1 and 0 without one.
  double e_calibrated_every_deg = -1;
  int calibrated_on_every = 0;
  /// e_calibrated_deg with a calibration from the other held-out neutral clip of the person that
  /// moves most like this one (nearest take_motion: what a user told to calibrate on takes like the
  /// ones they split does with one take), and that clip; -1 and "" without one.
  double e_calibrated_alike_deg = -1;
  std::string calibrated_on_alike = {};
  /// e_calibrated_deg and e_calibrated_alike_deg with the fold's model adapted to that clip
  /// instead (runtime/adapt.h, the default AdaptSettings: the output layer refitted to the take) and
  /// no constant; -1 without one.
  double e_adapted_deg = -1, e_adapted_alike_deg = -1;
  /// Per joint (joint_expression_deg): E* in degrees as it is and calibrated (empty without one).
  std::vector<std::pair<std::string, double>> joints = {}, joints_calibrated = {};
  /// e_deg and e_calibrated_deg with the fingers' posture the model's prediction (`--finger-posture
  /// model`); the others take it from the clip, as split does by default (SplitSettings).
  double e_finger_model_deg = 0.0, e_finger_model_calibrated_deg = -1;
};

/// `clips` with e_calibrated_deg their `other` (another way of calibrating, e.g.
/// &CvClip::e_calibrated_every_deg), so cv_score and the AUCs read it.
std::vector<CvClip> with_calibration(std::vector<CvClip> clips, double CvClip::*other);

/// The entry of `candidates` (indices into `motion`, `self` skipped) whose motion is nearest
/// `motion[self]`: Euclidean distance between the clips' mean motion features (take_motion,
/// actor heights a second), the first of equals; -1 when no candidate is left. How cv picks the
/// take a clip is calibrated on for e_calibrated_alike_deg.
int most_alike(const std::vector<std::vector<double>>& motion, const std::vector<int>& candidates, int self);

/// `clips` scored as with `--finger-posture model`: each clip's e_deg and e_calibrated_deg are its
/// e_finger_model_deg and e_finger_model_calibrated_deg, so cv_score and the AUCs read them.
std::vector<CvClip> with_finger_posture_from_model(std::vector<CvClip> clips);

/// One fold: its run and its held-out clips.
struct CvFold {
  int fold = 0;
  std::string run;                    ///< its run folder
  std::vector<std::string> subjects;  ///< the people it holds out (clip_subject)
  std::vector<StageResult> stages;    ///< from its summary.json, in stage order
  std::vector<CvClip> clips;          ///< held-out neutral clips, then held-out expressive ones
  double train_seconds = 0.0;         ///< the stages' own times (summary.json)
  double score_seconds = 0.0;         ///< splitting and calibrating its held-out clips
};

/// What a set of held-out clips shows.
struct CvScore {
  int neutral = 0, expressive = 0, calibrated = 0;  ///< clips (calibrated: neutral clips with a calibration)
  double neutral_e_deg = 0.0;                       ///< mean over the neutral clips
  double neutral_e_calibrated_deg = -1;             ///< mean over the calibrated ones; -1 with none
  double auc = -1, auc_calibrated = -1;             ///< expressive against neutral; -1 without both kinds
};

/// The score of `clips` (one fold's, or every fold's pooled).
CvScore cv_score(const std::vector<CvClip>& clips);

/// Where the neutral clips' E* is: per joint, its mean over `clips`' neutral ones as they are and
/// over the calibrated ones (-1 without any), largest first.
struct CvJoint {
  std::string joint;
  double e_deg = 0.0, e_calibrated_deg = -1;
};
std::vector<CvJoint> cv_joints(const std::vector<CvClip>& clips);

/// The probability that a random `positive` value exceeds a random `negative` one (ties count
/// half): the area under the ROC curve of telling them apart by the value. -1 when either is empty.
double auc(const std::vector<double>& positive, const std::vector<double>& negative);

/// cv.json and cv.md of the folds (per fold and pooled), for `config`. cv.json's "folds" counts
/// the folds scored and "folds_planned" those asked for (`planned`; --folds): both files are
/// written after every fold, so a reader tells a study still running by "folds" < "folds_planned".
std::string cv_json(const std::vector<CvFold>& folds, int planned, const std::string& config, const std::vector<std::string>& sets);
std::string cv_markdown(const std::vector<CvFold>& folds, const std::string& config);

/// Runs the cross-validation into `<run.output>/<run.name>-cv/`: a run folder `foldK` per fold (a
/// finished one is kept, an interrupted one resumed, either only if it was made with the same
/// config), each fold scored as it finishes, then cv.json, cv.md and cv.png (per fold, the mean E*
/// of held-out neutral clips with and without calibration and their AUC). Returns the folder.
/// Throws TrainError with one line naming the config key, run folder or clip at fault.
std::string run_cv(const CvOptions& options);

}  // namespace decouple::train
