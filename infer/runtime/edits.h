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

/// The expression of `expression` (each with its weight; weights sum to 1; every split the same
/// frames and rate as `mechanics`) on the body mechanics of `mechanics`, per `control`, on the
/// mechanics clip's rig (decoupling/layers.h mix). Errors name `source`.
Result<Clip> mix_splits(const ClipSplit& mechanics, const std::vector<std::pair<const ClipSplit*, double>>& expression,
                        const JointControl& control, bool foot_fix, const std::string& source);

/// The asynchronous blend from `a` to `b` (same frames and rate): body mechanics over
/// [mechanics_start, mechanics_end] seconds, expressiveness over [expression_start, expression_end]
/// (decoupling/layers.h blend; `naive` blends whole poses over the mechanics window), on a's rig.
/// With `foot_fix` the feet follow a's before the mechanics window, b's after it and both within it.
Result<Clip> blend_splits(const ClipSplit& a, const ClipSplit& b, double mechanics_start, double mechanics_end, double expression_start,
                          double expression_end, bool naive, bool foot_fix, const std::string& source);

}  // namespace decouple
