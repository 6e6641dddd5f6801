#pragma once
// The editing operations on split clips, the one place each is assembled: the layers edited on the
// model's skeleton (decoupling/layers.h), the feet of the edit held to its source's
// (runtime/foot_fix.h), and the result taken back to the input's rig with every joint the edit
// leaves alone kept as the input has it. `decouple modulate`, `mix` and `blend` and the Python
// module call these. Eigen only.

#include "decoupling/body_parts.h"
#include "runtime/clip_split.h"

#include <string>
#include <vector>

namespace decouple {

/// Which joints an edit of `split` touches and by how much: `joints` (body parts and joint names,
/// "" for every joint) and `gains` ("1.5", or "arms=1.5,head=0.5,*=1"; "" for 1), read on the model's
/// skeleton with the input rig's joint names accepted too. Gains from 0 to 4.
Result<JointControl> edit_control(const ClipSplit& split, const std::string& joints, const std::string& gains);

/// E*^k * B' per joint (k from `control`), on the input's rig. Joints at gain 1 or outside the
/// control are the input's, bit for bit; with `foot_fix` the legs the edit changes keep the input's
/// planted feet. Errors name `source`.
Result<Clip> modulate_split(const ClipSplit& split, const JointControl& control, bool foot_fix, const std::string& source);

/// The weights of a mix's expression sources, checked and taken in proportion: each from 0 to 1,
/// together 1 within a thousandth (three weights written 0.3333). `names[i]` names source i in
/// messages ("--expression a.bvh"), `what` the sources together ("--expression").
Result<std::vector<double>> mix_weights(const std::vector<double>& weights, const std::vector<std::string>& names, const std::string& what);

/// The expression of `expression` (each with its weight; weights sum to 1; every split the same
/// frames and rate as `mechanics`, by a model on the same skeleton, each source's performer's own
/// if need be) on the body mechanics of `mechanics`, per `control`, on the mechanics clip's rig
/// (decoupling/layers.h mix). Errors name `source`.
Result<Clip> mix_splits(const ClipSplit& mechanics, const std::vector<std::pair<const ClipSplit*, double>>& expression,
                        const JointControl& control, bool foot_fix, const std::string& source);

/// A blend's two windows, seconds from the first frame: body mechanics over [mechanics_start,
/// mechanics_end], expressiveness over [expression_start, expression_end]; `naive` blends whole
/// poses over the mechanics window (the expression window unused).
struct BlendWindows {
  double mechanics_start = 0, mechanics_end = 0, expression_start = 0, expression_end = 0;
  bool naive = false;
};

/// Success when every window used is finite with 0 <= start <= end and opens by `last_frame_s`
/// (a window opening after the last frame would never reach clip B); the messages name the windows
/// `mechanics_name` and `expression_name` ("--mechanics-window").
Status check_blend_windows(const BlendWindows& w, double last_frame_s, const std::string& mechanics_name,
                           const std::string& expression_name);

/// The asynchronous blend from `a` to `b` (same frames and rate) over `windows` (decoupling/layers.h
/// blend), on a's rig. With `foot_fix` the feet follow a's before the mechanics window, b's after it
/// and both within it.
Result<Clip> blend_splits(const ClipSplit& a, const ClipSplit& b, const BlendWindows& windows, bool foot_fix, const std::string& source);

}  // namespace decouple
