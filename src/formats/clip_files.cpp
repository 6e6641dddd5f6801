#include "formats/clip_files.h"

#include "formats/fbx.h"
#include "motion/bvh.h"
#include "motion/rest_pose.h"

#include <filesystem>

namespace decouple {

Result<Clip> read_clip_file(const std::string& path, const ClipFileOptions& options) {
  if (is_gltf_path(path)) {
    if (options.rest_frame >= 0)
      return error_at(path, "--rest-frame: a glTF file's rest pose is its nodes' (or its skin's bind pose); it is for FBX, BVH and AMC");
    return read_gltf(path, options.gltf);
  }
  bool bind_pose = true;
  Result<Clip> clip = is_fbx_path(path) ? read_fbx(path, options.gltf, &bind_pose) : read_clip(path, options.amc);
  if (!clip) return clip;
  if (options.rest_frame >= 0) return with_rest_at_frame(clip.value(), options.rest_frame, path);
  if (!bind_pose && options.warn)
    options.warn(path +
                 ": no skinned mesh, so no bind pose: the rest is the pose the file was saved in, which a split reads as the "
                 "actor's posture; give --rest-frame N for a frame in the rest pose, or export the mesh with it");
  return clip;
}

Status write_clip_file(const Clip& clip, const std::string& path, const std::string& character, const std::string& animation) {
  if (!is_gltf_path(path)) return write_bvh(clip, path);
  const std::string name = animation.empty() ? std::filesystem::path(path).stem().string() : animation;
  return write_gltf({{name, &clip}}, path, character);
}

std::string character_of(const std::string& path) { return is_gltf_path(path) ? path : ""; }

}  // namespace decouple
