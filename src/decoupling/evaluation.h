#pragma once
// Scoring recovered expressiveness against a ground truth (the synthetic corpus's E_true), per
// body part: what `decouple evaluate` prints.

#include "decoupling/layers.h"

#include <map>
#include <string>
#include <vector>

namespace decouple {

/// The body part a joint belongs to, by its CMU name: "legs", "spine", "neck and head", "left arm",
/// "right arm" or "other".
std::string joint_group(const std::string& joint);

/// Angle sums over joint-frames of one group (radians).
struct ExpressionErrorSum {
  double truth = 0;     ///< angle of E_true
  double raw = 0;       ///< angle between the raw E = O B^-1 (no activity filter) and E_true
  double filtered = 0;  ///< angle between E* and E_true
  long joint_frames = 0;
};

/// Sums per joint group over clips; add() one clip at a time.
class ExpressionErrors {
 public:
  /// Adds every joint-frame of `original` but the global joints (root and hips, O in every layer):
  /// `layers` are its split, `truth` E_true on the same skeleton and frames.
  void add(const Clip& original, const ClipLayers& layers, const Clip& truth);
  /// The groups alphabetically, then "all joints".
  std::vector<std::pair<std::string, ExpressionErrorSum>> rows() const;

 private:
  std::map<std::string, ExpressionErrorSum> groups_;
};

}  // namespace decouple
