#include "formats/fbx.h"

#include "core/file_io.h"

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>

namespace decouple {
namespace {

// A number in the scene's metadata (FBX's GlobalSettings), whatever type assimp stored it as.
double metadata_number(const aiScene& scene, const char* key, double fallback) {
  if (scene.mMetaData == nullptr) return fallback;
  int i = 0;
  float f = 0.0f;
  double d = 0.0;
  if (scene.mMetaData->Get(key, i)) return i;
  if (scene.mMetaData->Get(key, f)) return f;
  if (scene.mMetaData->Get(key, d)) return d;
  return fallback;
}

// FBX states its axes and unit in GlobalSettings and keeps the data as authored (Blender's export
// is Z up in centimetres, Mixamo's Y up in centimetres); assimp leaves both to its user. The root
// gets the turn that makes the file's up axis Y and its front axis Z (glTF's frame) and the scale
// from its unit to metres.
void to_gltf_frame(aiScene& scene) {
  const int up = static_cast<int>(metadata_number(scene, "UpAxis", 1)), front = static_cast<int>(metadata_number(scene, "FrontAxis", 2)),
            coord = static_cast<int>(metadata_number(scene, "CoordAxis", 0));
  const double up_sign = metadata_number(scene, "UpAxisSign", 1), front_sign = metadata_number(scene, "FrontAxisSign", 1),
               coord_sign = metadata_number(scene, "CoordAxisSign", 1);
  const double cm_per_unit = metadata_number(scene, "UnitScaleFactor", 1);
  auto axis = [](int a, double sign) {
    aiVector3D v(0, 0, 0);
    v[a >= 0 && a < 3 ? a : 0] = sign < 0 ? -1.0f : 1.0f;
    return v;
  };
  const aiVector3D x = axis(coord, coord_sign), y = axis(up, up_sign), z = axis(front, front_sign);
  const auto s = static_cast<float>(std::isfinite(cm_per_unit) && cm_per_unit > 0 ? cm_per_unit / 100.0 : 0.01);
  // Rows: the file's right, up and front directions become X, Y and Z.
  const aiMatrix4x4 turn(s * x.x, s * x.y, s * x.z, 0, s * y.x, s * y.y, s * y.z, 0, s * z.x, s * z.y, s * z.z, 0, 0, 0, 0, 1);
  scene.mRootNode->mTransformation = turn * scene.mRootNode->mTransformation;
}

}  // namespace

bool is_fbx_path(const std::string& path) { return lowercase_extension(path) == ".fbx"; }

Result<Clip> read_fbx(const std::string& path, const GltfReadOptions& options, bool* bind_pose) {
  Result<std::string> bytes = read_file(path);
  if (!bytes) return bytes.status().error();
  Assimp::Importer importer;
  // Pivots (Maya's and 3ds Max's pre- and post-rotations, offsets) baked into each node's
  // transform, so a bone is one node as in glTF, not a chain of $AssimpFbx$ helpers.
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_PRESERVE_PIVOTS, false);
  importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_ANIMATIONS, true);
  const aiScene* read = importer.ReadFileFromMemory(bytes.value().data(), bytes.value().size(), aiProcess_ValidateDataStructure, "fbx");
  const std::unique_ptr<aiScene> scene(read == nullptr ? nullptr : importer.GetOrphanedScene());
  if (scene == nullptr || scene->mRootNode == nullptr) {
    std::string why = importer.GetErrorString();
    why = why.substr(0, why.find('\n'));
    return error_at(path, "not a readable FBX file" + (why.empty() ? std::string() : " (" + why + ")"));
  }
  if (bind_pose != nullptr) {
    *bind_pose = false;
    for (unsigned m = 0; m < scene->mNumMeshes; ++m) *bind_pose = *bind_pose || scene->mMeshes[m]->mNumBones > 0;
  }
  to_gltf_frame(*scene);
  Assimp::Exporter exporter;
  const aiExportDataBlob* blob = exporter.ExportToBlob(scene.get(), "glb2");
  if (blob == nullptr || blob->data == nullptr) {
    std::string why = exporter.GetErrorString();
    why = why.substr(0, why.find('\n'));
    return error_at(path, "its scene could not be handed over as glTF (" + why + ")");
  }
  return parse_gltf(std::string(static_cast<const char*>(blob->data), blob->size), path, options);
}

}  // namespace decouple
