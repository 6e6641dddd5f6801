#pragma once
// FBX clips in (binary and ASCII), through Debian's assimp: the scene is imported with its pivots
// baked into the nodes, handed over as glTF 2.0 in memory, and read by the glTF reader
// (formats/gltf.h), so an FBX character's skeleton, rest pose and animation are read exactly as a
// glTF one's: the largest skin's joints, the transform above them folded into the root, one
// animation sampled at a fixed rate. Lengths are the file's own (Mixamo's centimetres stay
// centimetres; the skeleton mapping finds the units from the actor's size), axes as assimp gives
// them (Y up for Mixamo and Blender's default export).

#include "core/result.h"
#include "formats/gltf.h"
#include "motion/clip.h"

#include <string>

namespace decouple {

/// True when `path` ends in .fbx (any case).
bool is_fbx_path(const std::string& path);

/// The clip in the FBX file at `path`: `options` pick and sample the animation as for glTF.
/// Errors name the file; assimp's own reason is kept to one line. `bind_pose`, when given, is
/// set to whether a skinned mesh gave the skeleton its rest (its bind pose); without one the
/// rest is what the nodes hold, the pose the file was saved in (Blender: the current frame's).
Result<Clip> read_fbx(const std::string& path, const GltfReadOptions& options = {}, bool* bind_pose = nullptr);

}  // namespace decouple
