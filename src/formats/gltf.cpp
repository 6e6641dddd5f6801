#include "formats/gltf.h"

#include "core/file_io.h"
#include "core/text.h"
#include "motion/rest_pose.h"

#include <tiny_gltf.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <sstream>

namespace decouple {
namespace {

namespace fs = std::filesystem;

// Caps on what a file may ask for, checked before allocating: far above any real character
// (Mixamo's have 65 joints, a face rig a few hundred) or take (an hour at 120 Hz is 432 000 keys).
constexpr std::size_t kMaxNodes = 1 << 16;
constexpr std::size_t kMaxJoints = 4096;
constexpr std::size_t kMaxKeys = std::size_t{1} << 24;

// The extras this module writes and reads back: the clip's units, frame time and BVH channels.
const char* const kExtras = "decouple";

// tinygltf's messages may span lines; the project's are one line.
std::string one_line(std::string text) {
  while (!text.empty() && (text.back() == '\n' || text.back() == '\r' || text.back() == ' ')) text.pop_back();
  const std::size_t nl = text.find('\n');
  if (nl != std::string::npos) text = text.substr(0, nl);
  return text.empty() ? "not a glTF file" : text;
}

// Where in a file an error is: "walk.glb: error: animation 'run' channel 3, accessor 7: ...",
// the file first as in every message of the project, then the element.
struct At {
  std::string path, element;
  At sub(const std::string& part) const { return {path, element.empty() ? part : element + ", " + part}; }
  Error operator()(const std::string& what) const { return error_at(path, element.empty() ? what : element + ": " + what); }
};

// Images are kept as their encoded bytes: nothing is decoded, and a character written back keeps
// its textures byte for byte.
bool keep_image_bytes(tinygltf::Image* image, const int, std::string*, std::string*, int, int, const unsigned char* bytes, int size,
                      void*) {
  image->image.assign(bytes, bytes + size);
  image->as_is = true;
  return true;
}

// External buffers and images through the project's capped reader.
bool read_whole_file(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  if (user != nullptr) {  // parsed from memory: nothing beside it to read
    // An external texture is not needed for a clip (FBX scenes handed over from memory name
    // theirs): it reads as empty. A missing buffer is refused.
    const std::string ext = lowercase_extension(path);
    if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".webp" || ext == ".ktx2" || ext == ".tga" || ext == ".bmp") {
      out->clear();
      return true;
    }
    if (err) *err = "refers to the external file " + quoted(path) + ", and a glTF read from memory has none";
    return false;
  }
  Result<std::string> bytes = read_file(path);
  if (!bytes) {
    if (err) *err = bytes.status().message();
    return false;
  }
  out->assign(bytes.value().begin(), bytes.value().end());
  return true;
}

// The document in `data` (a .glb or .gltf file's bytes) named `path` in messages; external
// buffers and images are read relative to `base` ("" : none may be external).
Result<tinygltf::Model> parse_model(const std::string& data, const std::string& path, const std::string& base) {
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(keep_image_bytes, nullptr);
  static int in_memory = 0;
  tinygltf::FsCallbacks callbacks{&tinygltf::FileExists, &tinygltf::ExpandFilePath, &read_whole_file, &tinygltf::WriteWholeFile,
                                  base.empty() ? static_cast<void*>(&in_memory) : nullptr};
  loader.SetFsCallbacks(callbacks);
  tinygltf::Model model;
  std::string err, warn;
  const bool binary = data.size() >= 4 && std::memcmp(data.data(), "glTF", 4) == 0;
  if (data.size() > static_cast<std::size_t>(std::numeric_limits<unsigned int>::max()))
    return error_at(path, "too large for a glTF file (" + std::to_string(data.size()) + " bytes)");
  const bool ok = binary ? loader.LoadBinaryFromMemory(&model, &err, &warn, reinterpret_cast<const unsigned char*>(data.data()),
                                                       static_cast<unsigned int>(data.size()), base)
                         : loader.LoadASCIIFromString(&model, &err, &warn, data.data(), static_cast<unsigned int>(data.size()), base);
  if (!ok) return error_at(path, one_line(err));
  if (model.nodes.size() > kMaxNodes)
    return error_at(path, std::to_string(model.nodes.size()) + " nodes, more than the " + std::to_string(kMaxNodes) + " read");
  return model;
}

Result<tinygltf::Model> load_model(const std::string& path) {
  Result<std::string> bytes = read_file(path);
  if (!bytes) return bytes.status().error();
  return parse_model(bytes.value(), path, fs::path(path).parent_path().string());
}

// A node's local transform with uniform scale (all this module represents).
struct Trs {
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Quat r = Quat::Identity();
  double s = 1.0;
  Trs then(const Trs& child) const { return {t + s * (r * child.t), (r * child.r).normalized(), s * child.s}; }
  Trs inverse() const {
    const Quat ri = r.conjugate();
    return {-(ri * t) / s, ri, 1.0 / s};
  }
};

Quat quat_of(const std::vector<double>& xyzw) { return Quat(xyzw[3], xyzw[0], xyzw[1], xyzw[2]); }

bool uniform(const Eigen::Vector3d& s) {
  return std::abs(s.x() - s.y()) <= 1e-5 * std::abs(s.x()) && std::abs(s.x() - s.z()) <= 1e-5 * std::abs(s.x());
}

Result<Trs> node_trs(const tinygltf::Node& node, const At& where) {
  Trs trs;
  if (node.matrix.size() == 16) {
    Eigen::Matrix4d m;
    for (int i = 0; i < 16; ++i) m(i % 4, i / 4) = node.matrix[i];
    if (!m.allFinite()) return where("its matrix holds a non-finite value");
    const Eigen::Matrix3d a = m.topLeftCorner<3, 3>();
    const Eigen::Vector3d s(a.col(0).norm(), a.col(1).norm(), a.col(2).norm());
    if (!uniform(s) || a.determinant() <= 0.0) return where("its matrix scales unevenly or mirrors, which a skeleton cannot hold");
    const Eigen::Matrix3d r = a / s.x();
    if (!(r.transpose() * r).isApprox(Eigen::Matrix3d::Identity(), 1e-5)) return where("its matrix shears, which a skeleton cannot hold");
    trs.t = m.topRightCorner<3, 1>();
    trs.r = Quat(r).normalized();
    trs.s = s.x();
    return trs;
  }
  if (node.translation.size() == 3) trs.t = Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]);
  if (node.rotation.size() == 4) trs.r = quat_of(node.rotation);
  if (node.scale.size() == 3) {
    const Eigen::Vector3d s(node.scale[0], node.scale[1], node.scale[2]);
    if (!s.allFinite() || !uniform(s) || s.x() <= 0.0) return where("its scale is uneven, zero or negative, which a skeleton cannot hold");
    trs.s = s.x();
  }
  if (!trs.t.allFinite() || !trs.r.coeffs().allFinite() || trs.r.norm() < 1e-6) return where("its translation or rotation is not finite");
  trs.r.normalize();
  return trs;
}

At node_where(const std::string& path, int node, const tinygltf::Model& model) {
  const std::string& name = model.nodes[node].name;
  return {path, "node " + std::to_string(node) + (name.empty() ? "" : " " + quoted(name))};
}

// Each node's parent (-1 for a root); refuses children out of range, two parents and cycles.
Result<std::vector<int>> node_parents(const tinygltf::Model& model, const std::string& path) {
  const int n = static_cast<int>(model.nodes.size());
  std::vector<int> parent(n, -1);
  for (int i = 0; i < n; ++i)
    for (const int c : model.nodes[i].children) {
      if (c < 0 || c >= n) return node_where(path, i, model)("lists child " + std::to_string(c) + ", which does not exist");
      if (parent[c] != -1 || c == i) return node_where(path, c, model)("has two parents, or is its own");
      parent[c] = i;
    }
  for (int i = 0; i < n; ++i) {
    int steps = 0;
    for (int p = parent[i]; p != -1; p = parent[p])
      if (++steps > n) return node_where(path, i, model)("is in a cycle of parents");
  }
  return parent;
}

// Reads accessor `index` as doubles, `components` per element (normalized integers scaled as
// glTF says); bounds checked against its buffer view and buffer before anything is copied.
Result<std::vector<double>> read_accessor(const tinygltf::Model& model, int index, int components, const At& where) {
  const At at = where.sub("accessor " + std::to_string(index));
  if (index < 0 || index >= static_cast<int>(model.accessors.size())) return where("accessor " + std::to_string(index) + " does not exist");
  const tinygltf::Accessor& a = model.accessors[index];
  if (a.sparse.isSparse) return at("is sparse, which is not read");
  const int type_components = a.type == TINYGLTF_TYPE_SCALAR ? 1
                              : a.type == TINYGLTF_TYPE_VEC3 ? 3
                              : a.type == TINYGLTF_TYPE_VEC4 ? 4
                              : a.type == TINYGLTF_TYPE_MAT4 ? 16
                                                             : 0;
  if (type_components != components)
    return at("has " + std::to_string(type_components) + " components per element, expected " + std::to_string(components));
  if (a.count < 1 || a.count > kMaxKeys)
    return at("has " + std::to_string(a.count) + " elements (1 to " + std::to_string(kMaxKeys) + " are read)");
  const int size = a.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT                                                                  ? 4
                   : (a.componentType == TINYGLTF_COMPONENT_TYPE_SHORT || a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) ? 2
                   : (a.componentType == TINYGLTF_COMPONENT_TYPE_BYTE || a.componentType == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE)   ? 1
                                                                                                                                     : 0;
  if (size == 0 || (size < 4 && !a.normalized)) return at("is neither float nor normalized integers");
  std::vector<double> out(a.count * components, 0.0);
  if (a.bufferView < 0) return out;  // glTF: an accessor without a buffer view is all zeros
  if (a.bufferView >= static_cast<int>(model.bufferViews.size()))
    return at("names buffer view " + std::to_string(a.bufferView) + ", which does not exist");
  const tinygltf::BufferView& view = model.bufferViews[a.bufferView];
  if (view.buffer < 0 || view.buffer >= static_cast<int>(model.buffers.size()))
    return at("its buffer view names a buffer that does not exist");
  const std::uint64_t element = static_cast<std::uint64_t>(components) * size;
  const std::uint64_t stride = view.byteStride == 0 ? element : view.byteStride;
  if (stride < element || stride > 256) return at("its buffer view's stride " + std::to_string(stride) + " does not fit its elements");
  const std::uint64_t need = static_cast<std::uint64_t>(a.byteOffset) + stride * (a.count - 1) + element;
  const std::uint64_t buffer_size = model.buffers[view.buffer].data.size();
  if (static_cast<std::uint64_t>(view.byteOffset) + view.byteLength > buffer_size)
    return at("its buffer view " + std::to_string(a.bufferView) + " (" + std::to_string(view.byteLength) + " bytes from " +
              std::to_string(view.byteOffset) + ") runs past the end of buffer " + std::to_string(view.buffer) + " (" +
              std::to_string(buffer_size) + " bytes)");
  if (need > view.byteLength)
    return at("needs " + std::to_string(need) + " bytes of its buffer view " + std::to_string(a.bufferView) + ", which has " +
              std::to_string(view.byteLength));
  const unsigned char* base = model.buffers[view.buffer].data.data() + view.byteOffset + a.byteOffset;
  for (std::size_t e = 0; e < a.count; ++e)
    for (int c = 0; c < components; ++c) {
      const unsigned char* p = base + e * stride + static_cast<std::size_t>(c) * size;
      double v = 0.0;
      switch (a.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: {
          float f;
          std::memcpy(&f, p, 4);
          v = f;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_SHORT: {
          std::int16_t i;
          std::memcpy(&i, p, 2);
          v = std::max(i / 32767.0, -1.0);
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
          std::uint16_t i;
          std::memcpy(&i, p, 2);
          v = i / 65535.0;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_BYTE:
          v = std::max(static_cast<std::int8_t>(*p) / 127.0, -1.0);
          break;
        default:
          v = *p / 255.0;
          break;
      }
      if (!std::isfinite(v)) return at("holds a non-finite value at element " + std::to_string(e));
      out[e * components + c] = v;
    }
  return out;
}

// The skeleton's nodes: `nodes` in depth-first order (parents first), each one's parent among
// them, and the transform of the non-joint nodes above the root.
struct SkeletonNodes {
  std::vector<int> nodes;
  std::vector<int> parent;         ///< index into `nodes`, -1 for the root
  std::vector<std::string> names;  ///< unique joint names
  std::vector<Trs> rest;           ///< each node's local transform
  std::vector<double> scale;       ///< world scale of each node's frame (its own scale included)
  std::vector<int> end_site;       ///< node of each joint's End Site, or -1
  Trs above;                       ///< world transform of the root's parent
  /// Each node's world rotation at rest (its own rest rotation and those above it included).
  std::vector<Quat> rest_world;
  /// The rest world rotation of joint j's parent frame (the transform above, for the root).
  Quat parent_rest(std::size_t j) const { return j == 0 ? above.r : rest_world[parent[j]]; }
};

// The animation `options` names: its index, -1 when the file has none.
Result<int> pick_animation(const tinygltf::Model& model, const std::string& name, const std::string& path) {
  if (model.animations.empty()) {
    if (!name.empty()) return error_at(path, "has no animation, so none called " + quoted(name));
    return -1;
  }
  if (name.empty()) return 0;
  for (std::size_t i = 0; i < model.animations.size(); ++i)
    if (model.animations[i].name == name) return static_cast<int>(i);
  char* end = nullptr;
  const long index = std::strtol(name.c_str(), &end, 10);
  if (end != name.c_str() && *end == '\0' && index >= 0 && index < static_cast<long>(model.animations.size()))
    return static_cast<int>(index);
  std::string names;
  for (std::size_t i = 0; i < model.animations.size() && i < 8; ++i) names += (i ? ", " : "") + quoted(model.animations[i].name);
  return error_at(path, "has no animation " + quoted(name) + " (it has " + std::to_string(model.animations.size()) + ": " + names + ")");
}

// Whether `node` keeps one pose through `anim`: every key of every channel on it equal (a
// channel that cannot be read counts as moving; its error comes when the clip is read).
bool holds_still(const tinygltf::Model& model, const tinygltf::Animation& anim, int node) {
  for (std::size_t c = 0; c < anim.channels.size(); ++c) {
    const tinygltf::AnimationChannel& ch = anim.channels[c];
    if (ch.target_node != node) continue;
    if (ch.sampler < 0 || ch.sampler >= static_cast<int>(anim.samplers.size())) return false;
    const int width = ch.target_path == "rotation" ? 4 : ch.target_path == "weights" ? 0 : 3;
    if (width == 0) continue;
    Result<std::vector<double>> v = read_accessor(model, anim.samplers[ch.sampler].output, width, At{"", ""});
    if (!v) return false;
    for (std::size_t k = width; k < v.value().size(); ++k)
      if (std::abs(v.value()[k] - v.value()[k % width]) > 1e-6 * (1.0 + std::abs(v.value()[k % width]))) return false;
  }
  return true;
}

// The pose a node above the skeleton holds in `anim` (holds_still: its keys are all alike), in
// place of its rest transform.
void held_pose(const tinygltf::Model& model, const tinygltf::Animation& anim, int node, Trs& trs) {
  for (const auto& ch : anim.channels) {
    if (ch.target_node != node || ch.sampler < 0 || ch.sampler >= static_cast<int>(anim.samplers.size())) continue;
    const bool rotation = ch.target_path == "rotation", translation = ch.target_path == "translation", scale = ch.target_path == "scale";
    if (!rotation && !translation && !scale) continue;
    Result<std::vector<double>> v = read_accessor(model, anim.samplers[ch.sampler].output, rotation ? 4 : 3, At{"", ""});
    if (!v) continue;
    const std::vector<double>& k = v.value();
    const std::size_t first = anim.samplers[ch.sampler].interpolation == "CUBICSPLINE" ? (rotation ? 4 : 3) : 0;  // skip the in-tangent
    if (rotation && Eigen::Vector4d(k[first], k[first + 1], k[first + 2], k[first + 3]).norm() > 1e-6)
      trs.r = Quat(k[first + 3], k[first], k[first + 1], k[first + 2]).normalized();
    if (translation) trs.t = Eigen::Vector3d(k[first], k[first + 1], k[first + 2]);
    if (scale && k[first] > 0.0 && std::abs(k[first] - k[first + 1]) <= 1e-5 * k[first] &&
        std::abs(k[first] - k[first + 2]) <= 1e-5 * k[first])
      trs.s = k[first];
  }
}

// The skin with the most joints, which the skeleton is read from; null without skins.
const tinygltf::Skin* largest_skin(const tinygltf::Model& model) {
  const tinygltf::Skin* skin = nullptr;
  for (const auto& k : model.skins)
    if (!skin || k.joints.size() > skin->joints.size()) skin = &k;
  return skin;
}

// The nodes the skeleton is made of: the largest skin's joints, else the animation's targets;
// with every node on the way from their common ancestor to each.
Result<std::vector<int>> skeleton_members(const tinygltf::Model& model, int animation, const std::vector<int>& parent,
                                          const std::string& path) {
  std::vector<int> seeds;
  // glTF requires at least one joint: a skin without is a damaged file, not a skeleton to guess.
  for (std::size_t k = 0; k < model.skins.size(); ++k)
    if (model.skins[k].joints.empty()) return error_at(path, "skin " + std::to_string(k) + " has no joints");
  const tinygltf::Skin* skin = largest_skin(model);
  if (skin) {
    seeds = skin->joints;
  } else if (animation >= 0) {
    for (const auto& c : model.animations[animation].channels) seeds.push_back(c.target_node);
  } else if (!model.nodes.empty()) {
    seeds.push_back(0);
  }
  const int n = static_cast<int>(model.nodes.size());
  for (const int s : seeds)
    if (s < 0 || s >= n)
      return error_at(path, std::string(skin ? "a skin's joint" : "an animation channel") + " names node " + std::to_string(s) +
                                ", which does not exist");
  if (seeds.empty()) return error_at(path, "has no skin, animation or node to read a skeleton from");
  if (seeds.size() > kMaxJoints)
    return error_at(path, "a skin of " + std::to_string(seeds.size()) + " joints, more than the " + std::to_string(kMaxJoints) + " read");
  auto chain = [&parent](int node) {
    std::vector<int> up;
    for (int p = node; p != -1; p = parent[p]) up.push_back(p);
    return std::vector<int>(up.rbegin(), up.rend());  // root first
  };
  std::vector<int> common = chain(seeds[0]);
  for (const int s : seeds) {
    const std::vector<int> c = chain(s);
    std::size_t k = 0;
    while (k < common.size() && k < c.size() && common[k] == c[k]) ++k;
    if (k == 0)
      return error_at(path, "the skeleton's joints " + quoted(model.nodes[seeds[0]].name) + " and " + quoted(model.nodes[s].name) +
                                " are in different trees");
    common.resize(k);
  }
  int root = common.back();
  std::vector<char> member(n, 0);
  member[root] = 1;
  for (const int s : seeds)
    for (int p = s; p != root; p = parent[p]) member[p] = 1;
  // Without a skin, an object node over the bones (FBX's and Blender's armature) is keyed as
  // they are; while the top node holds still above a single child, it is the transform above
  // the skeleton, not a joint.
  while (!skin && animation >= 0 && holds_still(model, model.animations[animation], root)) {
    int only = -1, count = 0;
    for (const int c : model.nodes[root].children)
      if (member[c]) only = c, ++count;
    if (count != 1) break;
    member[root] = 0;
    root = only;
  }
  // Depth-first from the root, parents before children, in the file's order of children.
  std::vector<int> order, stack{root};
  while (!stack.empty()) {
    const int node = stack.back();
    stack.pop_back();
    order.push_back(node);
    const auto& children = model.nodes[node].children;
    for (auto it = children.rbegin(); it != children.rend(); ++it)
      if (member[*it]) stack.push_back(*it);
  }
  if (order.size() > kMaxJoints)
    return error_at(path, std::to_string(order.size()) + " skeleton nodes, more than the " + std::to_string(kMaxJoints) + " read");
  return order;
}

// A skin's bind pose, where it has one for every joint: the rest rotations become the joints'
// world rotations at bind (inverse bind matrices, in the frame above the skeleton), so the zero
// pose is the pose the mesh was bound in even when the nodes' own transforms are another (an FBX
// character's nodes hold the pose it was saved in). Bones keep their nodes' translations. A bind
// that is not a rotation and a uniform scale (sheared, mirrored) leaves the nodes' rest; matrices
// that cannot be read, or not as many as the joints, are a damaged file.
Status bind_rest(const tinygltf::Model& model, const std::map<int, int>& index, SkeletonNodes& s, const std::string& path) {
  const tinygltf::Skin* skin = largest_skin(model);
  if (!skin || skin->inverseBindMatrices < 0) return Status::success();
  const At where{path, "skin " + std::to_string(skin - model.skins.data()) + ", inverse bind matrices"};
  Result<std::vector<double>> m = read_accessor(model, skin->inverseBindMatrices, 16, where);
  if (!m) return m.status().error();
  if (m.value().size() != 16 * skin->joints.size())
    return where(std::to_string(m.value().size() / 16) + " matrices for " + std::to_string(skin->joints.size()) + " joints");
  if (skin->joints.size() != s.nodes.size()) return Status::success();
  std::vector<Quat> bind(s.nodes.size());
  for (std::size_t k = 0; k < skin->joints.size(); ++k) {
    const auto at = index.find(skin->joints[k]);
    if (at == index.end()) return Status::success();
    Eigen::Matrix4d inverse_bind;
    for (int i = 0; i < 16; ++i) inverse_bind(i % 4, i / 4) = m.value()[16 * k + i];
    const Eigen::Matrix3d a = inverse_bind.inverse().topLeftCorner<3, 3>();
    if (!a.allFinite()) return where("the matrix of joint " + std::to_string(k) + " cannot be inverted");
    const double scale = std::cbrt(a.determinant());
    if (!(scale > 0.0) || !((a / scale).transpose() * (a / scale)).isApprox(Eigen::Matrix3d::Identity(), 1e-4)) return Status::success();
    bind[at->second] = (s.above.r * Quat(Eigen::Matrix3d(a / scale))).normalized();
  }
  s.rest_world = bind;
  return Status::success();
}

Result<SkeletonNodes> find_skeleton(const tinygltf::Model& model, int animation, const std::string& path) {
  Result<std::vector<int>> parents = node_parents(model, path);
  if (!parents) return parents.status().error();
  const std::vector<int>& parent = parents.value();
  Result<std::vector<int>> members = skeleton_members(model, animation, parent, path);
  if (!members) return members.status().error();
  SkeletonNodes s;
  s.nodes = members.value();
  std::map<int, int> index;
  for (std::size_t j = 0; j < s.nodes.size(); ++j) index[s.nodes[j]] = static_cast<int>(j);
  for (int p = parent[s.nodes[0]]; p != -1; p = parent[p]) {
    Result<Trs> t = node_trs(model.nodes[p], node_where(path, p, model));
    if (!t) return t.status().error();
    if (animation >= 0) {
      if (!holds_still(model, model.animations[animation], p))
        return node_where(path, p, model)("moves in the animation, above the skeleton's root; key its motion on the root joint");
      held_pose(model, model.animations[animation], p, t.value());
    }
    s.above = t.value().then(s.above);
  }
  std::map<std::string, int> used;
  for (std::size_t j = 0; j < s.nodes.size(); ++j) {
    const int node = s.nodes[j];
    Result<Trs> t = node_trs(model.nodes[node], node_where(path, node, model));
    if (!t) return t.status().error();
    s.rest.push_back(t.value());
    s.parent.push_back(j == 0 ? -1 : index.at(parent[node]));
    s.scale.push_back((j == 0 ? s.above.s : s.scale[s.parent[j]]) * t.value().s);
    s.rest_world.push_back((s.parent_rest(j) * t.value().r).normalized());
    std::string name = model.nodes[node].name.empty() ? "node" + std::to_string(node) : model.nodes[node].name;
    if (used.count(name)) name += "_" + std::to_string(node);
    used[name] = node;
    s.names.push_back(name);
    // A leaf child that is neither joint nor mesh is where the chain ends (BVH's End Site).
    s.end_site.push_back(-1);
    for (const int c : model.nodes[node].children)
      if (!index.count(c) && model.nodes[c].children.empty() && model.nodes[c].mesh < 0 && s.end_site.back() < 0) s.end_site.back() = c;
  }
  DECOUPLE_RETURN_IF_ERROR(bind_rest(model, index, s, path));
  return s;
}

// One sampled channel: key times, values (width per key; three per key for CUBICSPLINE: in
// tangent, value, out tangent) and how to interpolate.
struct Track {
  std::vector<double> times, values;
  int width = 0;
  enum Kind { kLinear, kStep, kCubic } kind = kLinear;
  bool rotation = false;

  // The value at time `t` (held before the first key and after the last).
  Eigen::Vector4d at(double t) const;
  // Key k's value (`width` numbers; a CUBICSPLINE key's middle part, not its tangents).
  const double* key(std::size_t k) const { return &values[(kind == kCubic ? 3 * k + 1 : k) * width]; }
};

Eigen::Vector4d Track::at(double t) const {
  const std::size_t n = times.size();
  const int per_key = kind == kCubic ? 3 : 1;
  auto value = [&](std::size_t key, int part) {
    Eigen::Vector4d v = Eigen::Vector4d::Zero();
    for (int c = 0; c < width; ++c) v[c] = values[(key * per_key + part) * width + c];
    return v;
  };
  const int mid = kind == kCubic ? 1 : 0;
  if (t <= times[0] || n == 1) return value(0, mid);
  if (t >= times[n - 1]) return value(n - 1, mid);
  const std::size_t k = static_cast<std::size_t>(std::upper_bound(times.begin(), times.end(), t) - times.begin()) - 1;
  const double dt = times[k + 1] - times[k];
  double s = dt > 0.0 ? (t - times[k]) / dt : 0.0;
  // Key times are float32: at a minute in, 4 us off the frame grid. A sample that close to a key
  // is the key, so keys at the clip's own rate read back as they were written.
  if (s < 1e-3) s = 0.0;
  if (s > 1.0 - 1e-3) return value(k + 1, mid);
  if (kind == kStep) return value(k, 0);
  if (kind == kCubic) {
    const double s2 = s * s, s3 = s2 * s;
    Eigen::Vector4d v = (2 * s3 - 3 * s2 + 1) * value(k, 1) + (s3 - 2 * s2 + s) * dt * value(k, 2) + (-2 * s3 + 3 * s2) * value(k + 1, 1) +
                        (s3 - s2) * dt * value(k + 1, 0);
    if (rotation) {
      // Tangents that cancel the keys leave no rotation to normalise: hold the nearer key.
      if (v.norm() < 1e-9) return value(s < 0.5 ? k : k + 1, 1).normalized();
      v.normalize();
    }
    return v;
  }
  if (!rotation) return (1 - s) * value(k, 0) + s * value(k + 1, 0);
  const Eigen::Vector4d a = value(k, 0), b = value(k + 1, 0);
  const Quat q = quat_slerp(Quat(a[3], a[0], a[1], a[2]).normalized(), Quat(b[3], b[0], b[1], b[2]).normalized(), s);
  return Eigen::Vector4d(q.x(), q.y(), q.z(), q.w());
}

// The rotation and translation tracks of the skeleton's joints in `animation`.
struct JointTracks {
  std::vector<const Track*> rotation, translation;
  std::vector<Track> storage;
};

Result<Track> read_track(const tinygltf::Model& model, const tinygltf::Animation& anim, const tinygltf::AnimationChannel& ch,
                         const At& where, bool rotation) {
  if (ch.sampler < 0 || ch.sampler >= static_cast<int>(anim.samplers.size()))
    return where("names sampler " + std::to_string(ch.sampler) + ", which does not exist");
  const tinygltf::AnimationSampler& sampler = anim.samplers[ch.sampler];
  Track track;
  track.rotation = rotation;
  track.width = rotation ? 4 : 3;
  if (sampler.interpolation == "STEP")
    track.kind = Track::kStep;
  else if (sampler.interpolation == "CUBICSPLINE")
    track.kind = Track::kCubic;
  else if (!sampler.interpolation.empty() && sampler.interpolation != "LINEAR")
    return where("interpolation " + quoted(sampler.interpolation) + " is not LINEAR, STEP or CUBICSPLINE");
  Result<std::vector<double>> times = read_accessor(model, sampler.input, 1, where.sub("key times"));
  if (!times) return times.status().error();
  Result<std::vector<double>> values = read_accessor(model, sampler.output, track.width, where.sub("values"));
  if (!values) return values.status().error();
  track.times = std::move(times.value());
  track.values = std::move(values.value());
  for (std::size_t k = 1; k < track.times.size(); ++k)
    if (track.times[k] < track.times[k - 1]) return where("key times go back at key " + std::to_string(k));
  const std::size_t expected = track.times.size() * (track.kind == Track::kCubic ? 3 : 1) * track.width;
  if (track.values.size() != expected)
    return where(std::to_string(track.values.size() / track.width) + " values for " + std::to_string(track.times.size()) + " key times");
  if (rotation) {
    // A key of length zero is no rotation (normalising it would make NaNs of every joint below).
    for (std::size_t k = 0; k < track.times.size(); ++k) {
      const double* q = track.key(k);
      if (std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) < 1e-6)
        return where("key " + std::to_string(k) + " is no rotation (length 0)");
    }
  }
  return track;
}

Result<JointTracks> joint_tracks(const tinygltf::Model& model, int animation, const SkeletonNodes& s, const std::string& path) {
  JointTracks jt;
  const std::size_t joints = s.nodes.size();
  jt.rotation.assign(joints, nullptr);
  jt.translation.assign(joints, nullptr);
  if (animation < 0) return jt;
  const tinygltf::Animation& anim = model.animations[animation];
  std::map<int, int> joint_of;
  for (std::size_t j = 0; j < joints; ++j) joint_of[s.nodes[j]] = static_cast<int>(j);
  std::vector<std::pair<int, bool>> targets;
  jt.storage.reserve(anim.channels.size());
  for (std::size_t c = 0; c < anim.channels.size(); ++c) {
    const tinygltf::AnimationChannel& ch = anim.channels[c];
    const At where{path, "animation " + quoted(anim.name) + " channel " + std::to_string(c)};
    if (ch.target_node < 0 || ch.target_node >= static_cast<int>(model.nodes.size()))
      return where("animates node " + std::to_string(ch.target_node) + ", which does not exist");
    const bool rotation = ch.target_path == "rotation";
    if ((!rotation && ch.target_path != "translation") || !joint_of.count(ch.target_node)) continue;  // scale, weights, meshes
    const int j = joint_of[ch.target_node];
    if ((rotation ? jt.rotation[j] : jt.translation[j]) != nullptr)
      return where("animates the " + ch.target_path + " of " + quoted(s.names[j]) + " a second time");
    Result<Track> t = read_track(model, anim, ch, where, rotation);
    if (!t) return t.status().error();
    jt.storage.push_back(std::move(t.value()));
    (rotation ? jt.rotation[j] : jt.translation[j]) = &jt.storage.back();
  }
  return jt;
}

// A number in a node's or animation's "decouple" extras, or `fallback`.
double extra_number(const tinygltf::Value& extras, const char* key, double fallback) {
  if (!extras.IsObject() || !extras.Has(kExtras)) return fallback;
  const tinygltf::Value& ours = extras.Get(kExtras);
  if (!ours.IsObject() || !ours.Has(key) || !ours.Get(key).IsNumber()) return fallback;
  const double v = ours.Get(key).GetNumberAsDouble();
  return std::isfinite(v) && v > 0.0 ? v : fallback;
}

std::string extra_text(const tinygltf::Value& extras, const char* key) {
  if (!extras.IsObject() || !extras.Has(kExtras)) return "";
  const tinygltf::Value& ours = extras.Get(kExtras);
  return ours.IsObject() && ours.Has(key) && ours.Get(key).IsString() ? ours.Get(key).Get<std::string>() : "";
}

// The frame time: the option's, the file's own (written by this module), or the commonest key
// interval of the longest track, rounded to a whole rate when it is one to within 0.1 %.
Result<double> frame_time_of(const JointTracks& jt, double fps, const tinygltf::Value& extras, const std::string& path) {
  if (fps > 0.0) {
    if (!(1.0 / fps >= kMinFrameTime && 1.0 / fps <= kMaxFrameTime))
      return error_at(path, "--fps " + number_text(fps) + " is outside 1/60 to 100000");
    return 1.0 / fps;
  }
  const double own = extra_number(extras, "frame_time", 0.0);
  if (own >= kMinFrameTime && own <= kMaxFrameTime) return own;
  const Track* longest = nullptr;
  for (const Track& t : jt.storage)
    if (!longest || t.times.size() > longest->times.size()) longest = &t;
  std::vector<double> steps;
  if (longest)
    for (std::size_t k = 1; k < longest->times.size(); ++k)
      if (longest->times[k] - longest->times[k - 1] > 1e-6) steps.push_back(longest->times[k] - longest->times[k - 1]);
  if (steps.empty()) return 1.0 / 30.0;
  std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
  double step = steps[steps.size() / 2];
  // Evenly keyed (the median step spans the track to within 1 %): the span over the count is
  // exact to float32's rounding of one time, where single steps are off by one rounding each.
  const double span = longest->times.back() - longest->times.front();
  const double keys = static_cast<double>(longest->times.size() - 1);
  if (std::abs(step * keys - span) <= 0.01 * span) step = span / keys;
  // A whole rate only when the keys are that rate: 120.00048 Hz (a BVH's 0.0083333 s) stays,
  // or the last frames would drift off their keys.
  const double rate = 1.0 / step;
  const double whole = std::round(rate);
  const double frame_time = std::abs(rate - whole) <= 1e-6 * rate && whole >= 1.0 ? 1.0 / whole : step;
  if (!(frame_time >= kMinFrameTime && frame_time <= kMaxFrameTime))
    return error_at(path, "key interval " + number_text(1.0 / rate) + " s is not a frame time (1e-5 to 60 s)");
  return frame_time;
}

// Whether a translation track leaves `rest` by more than `size` * 1e-5 (exporters key every
// bone's translation, most of them constant up to their float noise, which grows with the
// skeleton's size: those joints keep their OFFSET and get no position channels).
bool moves_from(const Track& track, const Eigen::Vector3d& rest, double size) {
  const double tolerance = 1e-5 * size;
  for (std::size_t k = 0; k < track.times.size(); ++k) {
    const double* v = track.key(k);
    if ((Eigen::Vector3d(v[0], v[1], v[2]) - rest).norm() > tolerance) return true;
  }
  return false;
}

// The BVH channels a joint gets: those this module wrote, else positions where the file
// animates them (always on the root) and Z, Y, X rotations.
std::vector<Channel> channels_of(const tinygltf::Node& node, bool root, bool translated) {
  std::vector<Channel> channels;
  std::istringstream words(extra_text(node.extras, "channels"));
  for (std::string w; words >> w;)
    if (auto c = parse_channel(w)) channels.push_back(*c);
  if (!channels.empty()) return channels;
  if (root || translated) channels = {Channel::Xposition, Channel::Yposition, Channel::Zposition};
  channels.insert(channels.end(), {Channel::Zrotation, Channel::Yrotation, Channel::Xrotation});
  return channels;
}

}  // namespace

bool is_gltf_path(const std::string& path) {
  const std::string ext = lowercase_extension(path);
  return ext == ".gltf" || ext == ".glb";
}

Result<std::vector<std::string>> gltf_animation_names(const std::string& path) {
  Result<tinygltf::Model> model = load_model(path);
  if (!model) return model.status().error();
  std::vector<std::string> names;
  for (const auto& a : model.value().animations) names.push_back(a.name);
  return names;
}

namespace {

// The clip's skeleton from the nodes: offsets in the world's scale (the root's with the
// transform above it), channels, End Sites; lengths multiplied by `unit`.
Result<Skeleton> skeleton_of(const tinygltf::Model& model, const SkeletonNodes& s, const JointTracks& jt, double unit,
                             const std::string& path) {
  double size = 0.0;  // the longest bone, the scale of the skeleton's own rounding
  for (const Trs& rest : s.rest) size = std::max(size, rest.t.norm());
  Skeleton sk;
  for (std::size_t j = 0; j < s.nodes.size(); ++j) {
    const tinygltf::Node& node = model.nodes[s.nodes[j]];
    Joint joint;
    joint.name = s.names[j];
    joint.parent = s.parent[j];
    const double above = j == 0 ? 1.0 : s.scale[s.parent[j]];
    // In the world's directions at rest, as BVH has them (see read_gltf's comment).
    joint.offset = unit * (j == 0 ? s.above.then(s.rest[0]).t : Eigen::Vector3d(above * (s.parent_rest(j) * s.rest[j].t)));
    joint.channels = channels_of(node, j == 0, jt.translation[j] != nullptr && moves_from(*jt.translation[j], s.rest[j].t, size));
    if (s.end_site[j] >= 0) {
      Result<Trs> e = node_trs(model.nodes[s.end_site[j]], node_where(path, s.end_site[j], model));
      if (!e) return e.status().error();
      joint.end_site = unit * s.scale[j] * (s.rest_world[j] * e.value().t);
    }
    sk.joints.push_back(std::move(joint));
  }
  if (Status v = sk.validate(); !v.ok()) return error_at(path, v.message());
  return sk;
}

}  // namespace

namespace {

Result<Clip> clip_of(const tinygltf::Model& model, const std::string& path, const GltfReadOptions& options) {
  Result<int> animation = pick_animation(model, options.animation, path);
  if (!animation) return animation.status().error();
  Result<SkeletonNodes> found = find_skeleton(model, animation.value(), path);
  if (!found) return found.status().error();
  const SkeletonNodes& s = found.value();
  Result<JointTracks> tracks = joint_tracks(model, animation.value(), s, path);
  if (!tracks) return tracks.status().error();
  const JointTracks& jt = tracks.value();
  const tinygltf::Value none;
  const tinygltf::Value& anim_extras = animation.value() >= 0 ? model.animations[animation.value()].extras : none;
  Result<double> frame_time = frame_time_of(jt, options.fps, anim_extras, path);
  if (!frame_time) return frame_time.status().error();
  // Files this module wrote are in metres with the clip's own units per metre in the root's extras.
  const double unit = extra_number(model.nodes[s.nodes[0]].extras, "units_per_metre", 1.0);
  Result<Skeleton> skeleton = skeleton_of(model, s, jt, unit, path);
  if (!skeleton) return skeleton.status().error();

  double start = std::numeric_limits<double>::infinity(), end = -start;
  for (const Track& t : jt.storage) {
    start = std::min(start, t.times.front());
    end = std::max(end, t.times.back());
  }
  if (jt.storage.empty()) start = end = 0.0;
  const double frames_d = std::floor((end - start) / frame_time.value() + 1e-3) + 1.0;  // float32 key times
  if (frames_d * static_cast<double>(s.nodes.size()) > kMaxJointFrames)
    return error_at(path, "the animation would be " + number_text(frames_d) + " frames of " + std::to_string(s.nodes.size()) +
                              " joints, more than a clip holds");
  const int frames = static_cast<int>(frames_d);
  Clip clip = Clip::make(std::move(skeleton.value()), frames, frame_time.value());
  for (int f = 0; f < frames; ++f) {
    const double t = start + f * frame_time.value();
    for (int j = 0; j < clip.num_joints(); ++j) {
      Trs local = s.rest[j];
      if (jt.rotation[j]) {
        const Eigen::Vector4d q = jt.rotation[j]->at(t);
        local.r = Quat(q[3], q[0], q[1], q[2]).normalized();
      }
      if (jt.translation[j]) local.t = jt.translation[j]->at(t).head<3>();
      // The rotation from the rest pose, in the parent's rest frame: L = P r R^-1 with P the
      // parent's rest world rotation and R this joint's, so all-zero rotations are the rest pose.
      const Quat parent = s.parent_rest(j);
      clip.rotation(f, j) = (parent * local.r * s.rest_world[j].conjugate()).normalized();
      if (j == 0) {
        if (clip.translation_slot[0] >= 0) clip.set_local_translation(f, 0, unit * s.above.then(local).t);
      } else if (clip.translation_slot[j] >= 0) {
        clip.set_local_translation(f, j, unit * s.scale[s.parent[j]] * (parent * local.t));
      }
    }
  }
  // Scales multiply down the tree: lengths past float32 (what glTF stores) are no body's.
  constexpr double kMaxLength = 1e30;
  for (const Eigen::Vector3d& t : clip.translations)
    if (!(t.cwiseAbs().maxCoeff() <= kMaxLength))
      return error_at(path, "the node scales make a joint translation of " + number_text(t.norm()) + ", past any body");
  for (const Joint& joint : clip.skeleton.joints)
    if (!(joint.offset.cwiseAbs().maxCoeff() <= kMaxLength) || (joint.end_site && !(joint.end_site->cwiseAbs().maxCoeff() <= kMaxLength)))
      return error_at(
          path, "the node scales make the offset of " + quoted(joint.name) + " " + number_text(joint.offset.norm()) + ", past any body");
  return clip;
}

}  // namespace

Result<Clip> read_gltf(const std::string& path, const GltfReadOptions& options) {
  Result<tinygltf::Model> model = load_model(path);
  if (!model) return model.status().error();
  return clip_of(model.value(), path, options);
}

Result<Clip> parse_gltf(const std::string& bytes, const std::string& source_name, const GltfReadOptions& options) {
  Result<tinygltf::Model> model = parse_model(bytes, source_name, "");
  if (!model) return model.status().error();
  return clip_of(model.value(), source_name, options);
}

namespace {

// Appends float data to the model's one buffer, each array in its own view and accessor.
class BufferWriter {
 public:
  explicit BufferWriter(tinygltf::Model& model) : model_(model) {
    if (model_.buffers.empty()) model_.buffers.emplace_back();
  }

  /// An accessor over `data` (`components` floats per element, glTF `type`), with its bounds
  /// when `bounds` (glTF requires them on animation key times).
  int floats(const std::vector<float>& data, int type, int components, bool bounds) {
    std::vector<unsigned char>& bytes = model_.buffers[0].data;
    while (bytes.size() % 4 != 0) bytes.push_back(0);
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = bytes.size();
    view.byteLength = data.size() * sizeof(float);
    const auto* raw = reinterpret_cast<const unsigned char*>(data.data());
    bytes.insert(bytes.end(), raw, raw + view.byteLength);
    model_.bufferViews.push_back(view);
    tinygltf::Accessor a;
    a.bufferView = static_cast<int>(model_.bufferViews.size()) - 1;
    a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
    a.count = data.size() / components;
    a.type = type;
    if (bounds) {
      a.minValues.assign(components, std::numeric_limits<double>::infinity());
      a.maxValues.assign(components, -std::numeric_limits<double>::infinity());
      for (std::size_t k = 0; k < data.size(); ++k) {
        a.minValues[k % components] = std::min<double>(a.minValues[k % components], data[k]);
        a.maxValues[k % components] = std::max<double>(a.maxValues[k % components], data[k]);
      }
    }
    model_.accessors.push_back(a);
    return static_cast<int>(model_.accessors.size()) - 1;
  }

 private:
  tinygltf::Model& model_;
};

tinygltf::Value extras_with(std::map<std::string, tinygltf::Value> fields) {
  tinygltf::Value::Object outer;
  outer[kExtras] = tinygltf::Value(tinygltf::Value::Object(fields.begin(), fields.end()));
  return tinygltf::Value(outer);
}

// Where each clip joint's values go: its node, the transform above the root, the scale of its
// parent's frame, and the file's units per metre of the clip.
struct Targets {
  std::vector<int> node;
  Trs above;
  std::vector<double> parent_scale;
  /// Per joint, the rest world rotations of its parent's frame and its own (identity for a
  /// skeleton written from a clip): a clip's rotations are from the rest pose.
  std::vector<Quat> parent_rest, rest_world;
  double unit = 1.0;
};

// One animation of `clip` into `model`: a LINEAR rotation channel per joint, a translation
// channel per joint with position channels, values in the target nodes' own frames.
Status add_animation(tinygltf::Model& model, BufferWriter& writer, const std::string& name, const Clip& clip, const Targets& to) {
  tinygltf::Animation anim;
  anim.name = name;
  anim.extras = extras_with({{"frame_time", tinygltf::Value(clip.frame_time)}});
  std::vector<float> times(clip.num_frames);
  for (int f = 0; f < clip.num_frames; ++f) times[f] = static_cast<float>(f * clip.frame_time);
  const int input = writer.floats(times, TINYGLTF_TYPE_SCALAR, 1, true);
  const Trs below = to.above.inverse();
  auto channel = [&](int joint, const char* path, const std::vector<float>& values, int type, int components) {
    tinygltf::AnimationSampler sampler;
    sampler.input = input;
    sampler.output = writer.floats(values, type, components, false);
    sampler.interpolation = "LINEAR";
    anim.samplers.push_back(sampler);
    tinygltf::AnimationChannel ch;
    ch.sampler = static_cast<int>(anim.samplers.size()) - 1;
    ch.target_node = to.node[joint];
    ch.target_path = path;
    anim.channels.push_back(ch);
  };
  for (int j = 0; j < clip.num_joints(); ++j) {
    std::vector<float> q;
    q.reserve(static_cast<std::size_t>(clip.num_frames) * 4);
    Quat previous = Quat::Identity();
    for (int f = 0; f < clip.num_frames; ++f) {
      // Back into the node's own frame: r = P^-1 L R (read_gltf's L = P r R^-1).
      Quat r = (to.parent_rest[j].conjugate() * clip.rotation(f, j) * to.rest_world[j]).normalized();
      if (r.dot(previous) < 0.0) r.coeffs() = -r.coeffs();  // the same rotation, so slerp takes the short way
      previous = r;
      q.insert(q.end(), {static_cast<float>(r.x()), static_cast<float>(r.y()), static_cast<float>(r.z()), static_cast<float>(r.w())});
    }
    channel(j, "rotation", q, TINYGLTF_TYPE_VEC4, 4);
    if (clip.translation_slot[j] < 0) continue;
    std::vector<float> t;
    t.reserve(static_cast<std::size_t>(clip.num_frames) * 3);
    for (int f = 0; f < clip.num_frames; ++f) {
      const Eigen::Vector3d world = clip.local_translation(f, j) / to.unit;
      const Eigen::Vector3d local = j == 0 ? Eigen::Vector3d(below.t + below.s * (below.r * world))
                                           : Eigen::Vector3d(to.parent_rest[j].conjugate() * world / to.parent_scale[j]);
      t.insert(t.end(), {static_cast<float>(local.x()), static_cast<float>(local.y()), static_cast<float>(local.z())});
      if (!std::isfinite(t.back()) || !std::isfinite(t[t.size() - 2]) || !std::isfinite(t[t.size() - 3]))
        return Error{"the translation of " + quoted(clip.skeleton.joints[j].name) + " at frame " + std::to_string(f) +
                     " does not fit glTF's 32-bit floats"};
    }
    channel(j, "translation", t, TINYGLTF_TYPE_VEC3, 3);
  }
  model.animations.push_back(std::move(anim));
  return Status::success();
}

std::string channels_text(const Joint& joint) {
  std::string text;
  for (const Channel c : joint.channels) text += (text.empty() ? "" : " ") + std::string(channel_name(c));
  return text;
}

// A model of the skeleton alone: joints as nodes in their zero pose, in metres, under a skin.
Targets skeleton_model(tinygltf::Model& model, BufferWriter& writer, const Skeleton& sk) {
  const std::vector<Eigen::Vector3d> rest = rest_positions(sk);
  Eigen::Vector3d lo = rest[0], hi = rest[0];
  for (const auto& p : rest) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double extent = (hi - lo).maxCoeff();
  Targets to;
  to.unit = extent > 0.0 ? units_per_metre_of(extent) : 1.0;
  const int joints = sk.size();
  model.nodes.resize(joints);
  std::vector<float> inverse_bind;
  for (int j = 0; j < joints; ++j) {
    const Joint& joint = sk.joints[j];
    tinygltf::Node& node = model.nodes[j];
    node.name = joint.name;
    const Eigen::Vector3d t = joint.offset / to.unit;
    node.translation = {t.x(), t.y(), t.z()};
    std::map<std::string, tinygltf::Value> fields{{"channels", tinygltf::Value(channels_text(joint))}};
    if (j == 0) fields["units_per_metre"] = tinygltf::Value(to.unit);
    node.extras = extras_with(fields);
    if (joint.parent >= 0) model.nodes[joint.parent].children.push_back(j);
    const Eigen::Vector3d p = rest[j] / to.unit;
    const float m[16] = {
        1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, static_cast<float>(-p.x()), static_cast<float>(-p.y()), static_cast<float>(-p.z()), 1};
    inverse_bind.insert(inverse_bind.end(), m, m + 16);
    to.node.push_back(j);
    to.parent_scale.push_back(1.0);
    to.parent_rest.push_back(Quat::Identity());
    to.rest_world.push_back(Quat::Identity());
  }
  for (int j = 0; j < joints; ++j) {
    if (!sk.joints[j].end_site) continue;
    tinygltf::Node end;
    end.name = sk.joints[j].name + "_end";
    const Eigen::Vector3d e = *sk.joints[j].end_site / to.unit;
    end.translation = {e.x(), e.y(), e.z()};
    model.nodes[j].children.push_back(static_cast<int>(model.nodes.size()));
    model.nodes.push_back(std::move(end));
  }
  tinygltf::Skin skin;
  skin.name = "skeleton";
  skin.skeleton = 0;
  for (int j = 0; j < joints; ++j) skin.joints.push_back(j);
  skin.inverseBindMatrices = writer.floats(inverse_bind, TINYGLTF_TYPE_MAT4, 16, false);
  model.skins.push_back(skin);
  tinygltf::Scene scene;
  scene.nodes = {0};
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  return to;
}

// The character's buffers as one (the .glb's binary chunk), its images moved into it, so the
// output holds everything the input pointed to.
void merge_buffers(tinygltf::Model& model) {
  std::vector<unsigned char> merged;
  std::vector<std::size_t> start;
  for (const auto& b : model.buffers) {
    while (merged.size() % 8 != 0) merged.push_back(0);
    start.push_back(merged.size());
    merged.insert(merged.end(), b.data.begin(), b.data.end());
  }
  for (auto& v : model.bufferViews) {
    v.byteOffset += start[v.buffer];
    v.buffer = 0;
  }
  for (auto& image : model.images) {
    if (image.bufferView < 0 && image.as_is && !image.image.empty()) {
      const std::string ext = lowercase_extension(image.uri);
      if (image.mimeType.empty()) image.mimeType = ext == ".png" || image.uri.rfind("data:image/png", 0) == 0 ? "image/png" : "image/jpeg";
      while (merged.size() % 8 != 0) merged.push_back(0);
      tinygltf::BufferView view;
      view.buffer = 0;
      view.byteOffset = merged.size();
      view.byteLength = image.image.size();
      merged.insert(merged.end(), image.image.begin(), image.image.end());
      model.bufferViews.push_back(view);
      image.bufferView = static_cast<int>(model.bufferViews.size()) - 1;
      image.uri.clear();
    }
    image.image.clear();
    image.as_is = false;
  }
  model.buffers.assign(1, tinygltf::Buffer{});
  model.buffers[0].data = std::move(merged);
}

// The targets of `clip` in the character: its joints by name, in the character's frames.
Result<Targets> character_targets(const tinygltf::Model& model, const Clip& clip, const std::string& character) {
  Result<int> animation = pick_animation(model, "", character);
  if (!animation) return animation.status().error();
  Result<SkeletonNodes> found = find_skeleton(model, animation.value(), character);
  if (!found) return found.status().error();
  const SkeletonNodes& s = found.value();
  Targets to;
  to.unit = extra_number(model.nodes[s.nodes[0]].extras, "units_per_metre", 1.0);
  to.above = s.above;
  for (int j = 0; j < clip.num_joints(); ++j) {
    const auto it = std::find(s.names.begin(), s.names.end(), clip.skeleton.joints[j].name);
    if (it == s.names.end())
      return error_at(character, "has no joint " + quoted(clip.skeleton.joints[j].name) + " for the clip's animation");
    const int k = static_cast<int>(it - s.names.begin());
    if ((j == 0) != (k == 0))
      return error_at(character,
                      "the clip's root " + quoted(clip.skeleton.joints[0].name) + " is not the character's root " + quoted(s.names[0]));
    to.node.push_back(s.nodes[k]);
    to.parent_scale.push_back(k == 0 ? 1.0 : s.scale[s.parent[k]]);
    to.parent_rest.push_back(s.parent_rest(k));
    to.rest_world.push_back(s.rest_world[k]);
  }
  return to;
}

}  // namespace

Status write_gltf(const std::vector<GltfAnimation>& animations, const std::string& path, const std::string& character) {
  const std::string ext = lowercase_extension(path);
  if (ext != ".glb" && ext != ".gltf") return error_at(path, "a glTF file's name ends in .glb or .gltf");
  if (animations.empty()) return error_at(path, "nothing to write");
  const Clip& first = *animations[0].clip;
  for (const GltfAnimation& a : animations)
    if (!a.clip->skeleton.same_hierarchy(first.skeleton))
      return error_at(path, "animation " + quoted(a.name) + " is on another skeleton than " + quoted(animations[0].name));
  tinygltf::Model model;
  Targets to;
  if (!character.empty()) {
    Result<tinygltf::Model> base = load_model(character);
    if (!base) return base.status().error();
    model = std::move(base.value());
    Result<Targets> t = character_targets(model, first, character);
    if (!t) return t.status().error();
    to = t.value();
    std::vector<tinygltf::Animation> kept;
    for (auto& a : model.animations) {
      const bool replaced = std::any_of(animations.begin(), animations.end(), [&a](const GltfAnimation& g) { return g.name == a.name; });
      if (!replaced) kept.push_back(std::move(a));
    }
    model.animations = std::move(kept);
    merge_buffers(model);
  }
  BufferWriter writer(model);
  if (character.empty()) {
    model.asset.version = "2.0";
    to = skeleton_model(model, writer, first.skeleton);
  }
  model.asset.generator = "Decouple";
  for (const GltfAnimation& a : animations)
    if (Status s = add_animation(model, writer, a.name, *a.clip, to); !s.ok()) return located(path, s.error());
  model.buffers[0].uri.clear();
  std::ostringstream out;
  tinygltf::TinyGLTF gltf;
  const bool binary = ext == ".glb";
  if (!gltf.WriteGltfSceneToStream(&model, out, !binary, binary)) return error_at(path, "tinygltf could not serialise the file");
  return write_file_atomically(path, out.str());
}
}  // namespace decouple
