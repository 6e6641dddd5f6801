#pragma once
// Every clip file the command line reads and writes, chosen by the file name's extension (any
// case): BVH, CMU's ASF/AMC (in), glTF 2.0 (.gltf, .glb), FBX (in). Training data sets read BVH
// and AMC only (motion/asf_amc.h).

#include "core/result.h"
#include "formats/fbx.h"
#include "formats/gltf.h"
#include "motion/asf_amc.h"
#include "motion/clip.h"

#include <functional>
#include <string>

namespace decouple {

/// How clip files are read: AMC's skeleton and rate, glTF's animation and rate, and which frame
/// stands in the rest pose.
struct ClipFileOptions {
  ClipReadOptions amc;
  GltfReadOptions gltf;
  /// A frame of the clip that stands in the rig's rest pose (with_rest_at_frame), for files whose
  /// zero pose is not one; -1 = the file's own. Refused for glTF, whose rest is its nodes' by
  /// definition (or its skin's bind pose) and whose character outputs are written against it.
  int rest_frame = -1;
  /// Told, one line each, what a reader had to assume (an FBX without a bind pose); may be empty.
  std::function<void(const std::string&)> warn;
};

/// The clip in `path`: BVH, AMC (with its ASF), glTF or FBX, by extension.
Result<Clip> read_clip_file(const std::string& path, const ClipFileOptions& options = {});

/// Writes `clip` to `path` as the extension says: .bvh (or any name that is not another format's)
/// as BVH, .glb and .gltf as glTF (one animation named `animation`, or after the file when
/// empty). `character`: the glTF file the clip's skeleton came from, whose meshes, skin and
/// materials a glTF output keeps ("" for none; ignored for BVH). Through a temporary file renamed
/// into place.
Status write_clip_file(const Clip& clip, const std::string& path, const std::string& character = "", const std::string& animation = "");

/// `path` when it names a glTF file (a character whose meshes glTF outputs keep), else "".
std::string character_of(const std::string& path);

}  // namespace decouple
