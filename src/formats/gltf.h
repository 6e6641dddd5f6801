#pragma once
// glTF 2.0 clips in and out (`.gltf` with its buffers, `.glb`), through Debian's tinygltf.
//
// Reading. The skeleton is the joints of the file's largest skin, or, without a skin, the node
// tree under the animated nodes' common ancestor (an object node holding still above a single
// child, as FBX's armature, is the transform above it). The clip is in BVH's convention, where
// the zero pose is the rest pose: with P the rest world rotation of a joint's parent frame and R
// its own, its OFFSET is P t_rest and its rotation per frame L = P r R^-1 (r the node's local
// rotation sampled from the chosen animation at a fixed rate), so a rig whose bones carry rest
// rotations (Blender's, Mixamo's) stands in its zero pose. LINEAR (slerp for rotations), STEP
// and CUBICSPLINE samplers are read; scale and morph-weight channels are not (a clip has no place
// for them). glTF is in metres with Y up: the clip is in metres, Y up, with the transform of the
// nodes above the skeleton (an "Armature" node's scale of 0.01, a Z-up turn) folded into the
// root, so joint positions are where the file puts them in the world. Files this module wrote
// carry their clip's own units, frame time and BVH channel layout in extras and read back as the
// clip they came from.
//
// Writing. Every joint is a node with its OFFSET as translation and no rest rotation (a BVH
// clip's zero pose), under a skin with that pose's inverse bind matrices; each clip becomes one
// named animation: a LINEAR rotation channel per joint, a translation channel per joint with
// position channels. Lengths are written in metres (the clip's units guessed from its actor's
// size). With a `character` (a .gltf or .glb the clip's skeleton came from), the output is that
// file with its meshes, skin, materials and textures kept byte for byte (its buffers merged into
// one, its external images moved into it), the animations added (replacing any of the same name)
// and set in the character's own node frames and units (r = P^-1 L R).

#include "core/result.h"
#include "motion/clip.h"

#include <string>
#include <vector>

namespace decouple {

/// How read_gltf picks and samples the animation.
struct GltfReadOptions {
  /// The animation: its name, or its index ("0" is the first). "" = the first.
  std::string animation;
  /// Frames per second of the clip; 0 = the keys' own rate (the most common interval between
  /// the keys of the channel with the most keys).
  double fps = 0.0;
};

/// True when `path` ends in .gltf or .glb (any case).
bool is_gltf_path(const std::string& path);

/// The clip in the glTF file at `path` (see the header comment). A file without animations reads
/// as one frame of its rest pose. Errors name the file and the element (animation, channel,
/// accessor, node) that is wrong; counts are checked against the buffers before anything is
/// allocated.
Result<Clip> read_gltf(const std::string& path, const GltfReadOptions& options = {});

/// read_gltf on a file's bytes (`source_name` in messages); a document that refers to external
/// buffers or images is refused, since there is nothing beside it to read.
Result<Clip> parse_gltf(const std::string& bytes, const std::string& source_name, const GltfReadOptions& options = {});

/// The names of the animations in the glTF file at `path`, in file order.
Result<std::vector<std::string>> gltf_animation_names(const std::string& path);

/// One animation to write: its name in the file, and the clip (every clip of one write must have
/// the first one's skeleton hierarchy).
struct GltfAnimation {
  std::string name;
  const Clip* clip = nullptr;
};

/// Writes `animations` to `path` (.glb binary, .gltf text with its buffer embedded), through a
/// temporary file renamed into place. With `character` non-empty, that glTF file is the base:
/// its content is kept and the animations target its nodes by joint name (every joint of the
/// clips must be a node of it; the first error names the joint).
Status write_gltf(const std::vector<GltfAnimation>& animations, const std::string& path, const std::string& character = "");

}  // namespace decouple
