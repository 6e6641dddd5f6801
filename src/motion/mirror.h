#pragma once
// Left/right mirroring of a clip, for training data that does not favour one side: the motion's
// mirror image through the body's sagittal plane, on the clip's own skeleton.

#include "core/result.h"
#include "motion/clip.h"

#include <string>
#include <vector>

namespace decouple {

/// Per joint, its mirror partner: the joint whose name is its name with the side swapped (Left /
/// Right, a leading L / R before a capital as in LHipJoint, _L / _R, .L / .R, l_ / r_; after any
/// "mixamorig:"-style prefix), itself for joints without a side. Error naming `source` when a
/// joint names a side whose partner the skeleton lacks, or two joints claim one partner.
Result<std::vector<int>> mirror_partners(const Skeleton& skeleton, const std::string& source);

/// The mirror image of `clip`: reflected through the plane through the origin normal to the rest
/// pose's left-right axis (from each right joint to its left partner, at rest), joints swapped with
/// their partners. A local rotation q = (w, v) of a joint's partner becomes (w, -M v), M the
/// reflection (M R M is a rotation again), a translation t becomes M t. The skeleton (offsets,
/// names) stays the clip's: its bones are taken as symmetric. Mirroring twice gives the clip back
/// exactly. Error when the skeleton has no left/right pair to find the axis from.
Result<Clip> mirrored(const Clip& clip, const std::string& source);

}  // namespace decouple
