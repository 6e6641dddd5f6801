#include "formats/clip_files.h"

#include "formats/fbx.h"
#include "motion/bvh.h"

#include <filesystem>

namespace decouple {

Result<Clip> read_clip_file(const std::string& path, const ClipFileOptions& options) {
  if (is_gltf_path(path)) return read_gltf(path, options.gltf);
  if (is_fbx_path(path)) return read_fbx(path, options.gltf);
  return read_clip(path, options.amc);
}

Status write_clip_file(const Clip& clip, const std::string& path, const std::string& character, const std::string& animation) {
  if (!is_gltf_path(path)) return write_bvh(clip, path);
  const std::string name = animation.empty() ? std::filesystem::path(path).stem().string() : animation;
  return write_gltf({{name, &clip}}, path, character);
}

std::string character_of(const std::string& path) { return is_gltf_path(path) ? path : ""; }

}  // namespace decouple
