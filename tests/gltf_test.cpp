// glTF 2.0 clips (formats/gltf.h): every real BVH clip through .glb and back, the samplers and
// the transform above a skeleton on hand-made files, and one-line errors for damaged files.

#include "formats/gltf.h"
#include "formats/clip_files.h"
#include "motion/bvh.h"
#include "motion/compare.h"
#include "motion/kinematics.h"
#include "test_support.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>

namespace decouple {
namespace {

void write_text(const std::string& path, const std::string& text) { std::ofstream(path, std::ios::binary) << text; }

// Base64 of `bytes`, for the data URI of a hand-made file's buffer.
std::string base64(const std::string& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    const unsigned b0 = static_cast<unsigned char>(bytes[i]);
    const unsigned b1 = i + 1 < bytes.size() ? static_cast<unsigned char>(bytes[i + 1]) : 0;
    const unsigned b2 = i + 2 < bytes.size() ? static_cast<unsigned char>(bytes[i + 2]) : 0;
    const unsigned v = (b0 << 16) | (b1 << 8) | b2;
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? k[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? k[v & 63] : '=';
  }
  return out;
}

std::string floats(const std::vector<float>& v) { return std::string(reinterpret_cast<const char*>(v.data()), v.size() * 4); }

// A hand-made file: an "Armature" node (scale 0.01, turned -90 degrees about X: a Z-up
// centimetre rig) over Hips -> Head -> HeadTop (a leaf, the End Site), skinned by Hips and Head;
// one animation with a CUBICSPLINE translation of Hips, a LINEAR rotation of Hips and a STEP
// rotation of Head, keys at 0 and 1 s. `edit` changes the JSON before it is written.
std::string hand_made(const std::string& name, const std::function<void(nlohmann::json&)>& edit = {}) {
  const float s = static_cast<float>(std::sqrt(0.5));
  std::string data;
  data += floats({0.0f, 1.0f});                                                // 0: times, 8 bytes
  data += floats({0, 0, 0, 0, 0, 0, 200, 0, 0, 0, 0, 0, 100, 0, 0, 0, 0, 0});  // 8: cubic (in, value, out) x2, 72 bytes
  data += floats({0, 0, 0, 1, 0, 0, s, s});                                    // 80: hips rotation, 32 bytes
  data += floats({0, 0, 0, 1, s, 0, 0, s});                                    // 112: head rotation, 32 bytes
  nlohmann::json j = {{"asset", {{"version", "2.0"}}},
                      {"scene", 0},
                      {"scenes", {{{"nodes", {0}}}}},
                      {"nodes",
                       {{{"name", "Armature"}, {"children", {1}}, {"scale", {0.01, 0.01, 0.01}}, {"rotation", {-s, 0, 0, s}}},
                        {{"name", "Hips"}, {"children", {2}}, {"translation", {0, 0, 90}}},
                        {{"name", "Head"}, {"children", {3}}, {"translation", {0, 0, 60}}},
                        {{"name", "HeadTop"}, {"translation", {0, 0, 20}}}}},
                      {"skins", {{{"joints", {1, 2}}}}},
                      {"buffers", {{{"byteLength", data.size()}, {"uri", "data:application/octet-stream;base64," + base64(data)}}}},
                      {"bufferViews",
                       {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 8}},
                        {{"buffer", 0}, {"byteOffset", 8}, {"byteLength", 72}},
                        {{"buffer", 0}, {"byteOffset", 80}, {"byteLength", 32}},
                        {{"buffer", 0}, {"byteOffset", 112}, {"byteLength", 32}}}},
                      {"accessors",
                       {{{"bufferView", 0}, {"componentType", 5126}, {"count", 2}, {"type", "SCALAR"}, {"min", {0.0}}, {"max", {1.0}}},
                        {{"bufferView", 1}, {"componentType", 5126}, {"count", 6}, {"type", "VEC3"}},
                        {{"bufferView", 2}, {"componentType", 5126}, {"count", 2}, {"type", "VEC4"}},
                        {{"bufferView", 3}, {"componentType", 5126}, {"count", 2}, {"type", "VEC4"}}}},
                      {"animations",
                       {{{"name", "wave"},
                         {"samplers",
                          {{{"input", 0}, {"output", 1}, {"interpolation", "CUBICSPLINE"}},
                           {{"input", 0}, {"output", 2}, {"interpolation", "LINEAR"}},
                           {{"input", 0}, {"output", 3}, {"interpolation", "STEP"}}}},
                         {"channels",
                          {{{"sampler", 0}, {"target", {{"node", 1}, {"path", "translation"}}}},
                           {{"sampler", 1}, {"target", {{"node", 1}, {"path", "rotation"}}}},
                           {{"sampler", 2}, {"target", {{"node", 2}, {"path", "rotation"}}}}}}}}}};
  if (edit) edit(j);
  const std::string path = testing::temp_path(name + ".gltf");
  write_text(path, j.dump());
  return path;
}

TEST(Gltf, EveryRealClipComesBackFromAGlbAsItWas) {
  std::vector<std::string> clips = testing::real_clips("neutral");
  for (const std::string& c : testing::real_clips("expressive")) clips.push_back(c);
  const std::vector<std::string> bandai = testing::real_clips("bandai");
  DECOUPLE_REQUIRE_REAL_CLIPS(bandai);
  clips.insert(clips.end(), bandai.begin(), bandai.begin() + std::min<std::size_t>(3, bandai.size()));
  double worst_angle = 0.0, worst_distance = 0.0;
  for (const std::string& path : clips) {
    const Clip in = read_bvh(path).value();
    const std::string glb = testing::temp_path("round.glb");
    ASSERT_TRUE(write_clip_file(in, glb).ok()) << path;
    Result<Clip> back = read_clip_file(glb);
    ASSERT_TRUE(back.ok()) << back.status().message();
    EXPECT_EQ(back.value().frame_time, in.frame_time) << path;
    ASSERT_TRUE(back.value().skeleton.same_hierarchy(in.skeleton))
        << path << ": " << back.value().skeleton.hierarchy_differences(in.skeleton);
    for (int j = 0; j < in.num_joints(); ++j) {
      EXPECT_LT((back.value().skeleton.joints[j].offset - in.skeleton.joints[j].offset).norm(), 1e-4) << path;
      EXPECT_EQ(back.value().skeleton.joints[j].end_site.has_value(), in.skeleton.joints[j].end_site.has_value()) << path;
    }
    Result<std::vector<JointDifference>> d = compare_clips(in, back.value(), glb);
    ASSERT_TRUE(d.ok()) << path << ": " << d.status().message();
    worst_angle = std::max(worst_angle, d.value().back().max_angle_deg);
    worst_distance = std::max(worst_distance, d.value().back().max_distance);
    for (int f = 0; f < in.num_frames; f += 37) EXPECT_LT((back.value().root_position(f) - in.root_position(f)).norm(), 1e-4) << path;
  }
  EXPECT_LT(worst_angle, 1e-4) << "degrees, any joint of any frame of " << clips.size() << " clips";
  EXPECT_LT(worst_distance, 1e-4) << "file units";
  RecordProperty("worst_angle_deg", std::to_string(worst_angle));
}

TEST(Gltf, FilesAreInMetresWithTheClipsUnitsAndChannelsInExtras) {
  const std::vector<std::string> clips = testing::real_clips("neutral");
  DECOUPLE_REQUIRE_REAL_CLIPS(clips);
  const Clip in = read_bvh(clips[0]).value();
  const std::string path = testing::temp_path("text.gltf");
  ASSERT_TRUE(write_clip_file(in, path, "", "walk").ok());
  std::ifstream file(path);
  const nlohmann::json j = nlohmann::json::parse(file);
  const double unit = j["nodes"][0]["extras"]["decouple"]["units_per_metre"].get<double>();
  EXPECT_GT(unit, 0.0);
  const int head = in.skeleton.find("Head");
  ASSERT_GE(head, 0);
  EXPECT_NEAR(j["nodes"][head]["translation"][1].get<double>(), in.skeleton.joints[head].offset.y() / unit, 1e-6);
  EXPECT_EQ(j["animations"][0]["name"], "walk");
  EXPECT_EQ(j["skins"][0]["joints"].size(), static_cast<std::size_t>(in.num_joints()));
  // The text form reads back like the binary one.
  Result<Clip> back = read_clip_file(path);
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_LT(compare_clips(in, back.value(), path).value().back().max_angle_deg, 1e-4);
}

TEST(Gltf, SamplersAndTheTransformAboveTheSkeletonAreRead) {
  GltfReadOptions options;
  options.fps = 2.0;  // frames at 0, 0.5 and 1 s
  Result<Clip> r = read_gltf(hand_made("samplers"), options);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const Clip& c = r.value();
  ASSERT_EQ(c.num_frames, 3);
  ASSERT_EQ(c.num_joints(), 2);
  EXPECT_EQ(c.skeleton.joints[1].name, "Head");
  ASSERT_TRUE(c.skeleton.joints[1].end_site.has_value());
  // Armature: centimetres to metres and Z up to Y up, folded into the root; offsets are in the
  // world's directions at rest (the zero pose is the rest pose, as in BVH): the head above the
  // hips, its end above it.
  EXPECT_NEAR((c.skeleton.joints[1].offset - Eigen::Vector3d(0, 0.6, 0)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((*c.skeleton.joints[1].end_site - Eigen::Vector3d(0, 0.2, 0)).norm(), 0.0, 1e-9);
  // CUBICSPLINE: from 0 (out tangent 200 cm/s) to 100 cm; at s = 0.5 the Hermite basis gives
  // 0.125 * 200 + 0.5 * 100 = 75 cm along the rig's X, which the Armature leaves on X.
  EXPECT_NEAR(c.root_position(1).x(), 0.75, 1e-6);
  EXPECT_NEAR(c.root_position(2).x(), 1.0, 1e-6);
  EXPECT_NEAR(c.root_position(0).norm(), 0.0, 1e-6);
  // LINEAR rotation of Hips: identity to 90 degrees about the rig's Z, halfway 45 degrees, as a
  // turn from the rest pose in the world: about the world's Y (the Armature's -90 degrees about X
  // takes the rig's Z there).
  const Quat armature(Eigen::AngleAxisd(-kPi / 2, Eigen::Vector3d::UnitX()));
  const Quat half(Eigen::AngleAxisd(kPi / 4, Eigen::Vector3d::UnitZ()));
  EXPECT_LT(angle_between(c.rotation(1, 0), armature * half * armature.conjugate()) * kDegreesPerRadian, 1e-4);
  EXPECT_LT(angle_between(c.rotation(1, 0), Quat(Eigen::AngleAxisd(kPi / 4, Eigen::Vector3d::UnitY()))) * kDegreesPerRadian, 1e-4);
  // STEP rotation of Head: the first key until the second.
  EXPECT_LT(angle_between(c.rotation(1, 1), Quat::Identity()) * kDegreesPerRadian, 1e-6);
  EXPECT_LT(angle_between(c.rotation(2, 1), Quat(Eigen::AngleAxisd(kPi / 2, Eigen::Vector3d::UnitX()))) * kDegreesPerRadian, 1e-4);
  // World positions are where the file puts them: the animated hips at the origin at frame 0
  // (the translation channel replaces the rest translation), the head 0.6 m above them.
  const GlobalPoses g = forward_kinematics(c);
  EXPECT_NEAR((g.position(0, 1) - Eigen::Vector3d(0, 0.6, 0)).norm(), 0.0, 1e-6);
  // Without --fps, the keys' own rate: 1 Hz here.
  EXPECT_EQ(read_gltf(hand_made("own_rate")).value().num_frames, 2);
}

TEST(Gltf, AnimationsArePickedByNameOrIndex) {
  const std::string path = hand_made("named");
  EXPECT_TRUE(read_gltf(path, {"wave", 0.0}).ok());
  EXPECT_TRUE(read_gltf(path, {"0", 0.0}).ok());
  Result<Clip> missing = read_gltf(path, {"run", 0.0});
  EXPECT_EQ(missing.status().message(), path + ": error: has no animation 'run' (it has 1: 'wave')");
}

TEST(Gltf, DamagedFilesGetOneLineNamingTheElement) {
  struct Case {
    const char* name;
    std::function<void(nlohmann::json&)> edit;
    std::string message;
  };
  const std::vector<Case> cases = {
      {"truncated", [](nlohmann::json& j) { j["bufferViews"][3]["byteLength"] = 64; },
       "error: animation 'wave' channel 2, values, accessor 3: its buffer view 3 (64 bytes from 112) runs past the end of buffer 0 (144 "
       "bytes)"},
      {"accessor_range", [](nlohmann::json& j) { j["animations"][0]["samplers"][1]["output"] = 9; }, ""},
      {"missing_node", [](nlohmann::json& j) { j["animations"][0]["channels"][2]["target"]["node"] = 7; },
       "animates node 7, which does not exist"},
      {"huge_count", [](nlohmann::json& j) { j["accessors"][0]["count"] = 2000000000; }, "has 2000000000 elements"},
      {"bad_interpolation", [](nlohmann::json& j) { j["animations"][0]["samplers"][1]["interpolation"] = "SMOOTH"; }, ""},
      {"cycle", [](nlohmann::json& j) { j["nodes"][3]["children"] = {1}; }, ""},
      // An accessor without a buffer view is all zeros: rotations of length 0.
      {"zero_rotation", [](nlohmann::json& j) { j["accessors"][2].erase("bufferView"); }, "channel 1: key 0 is no rotation (length 0)"},
      // A bind pose that cannot be read is a damaged file, not a skin without one.
      {"inverse_bind_missing", [](nlohmann::json& j) { j["skins"][0]["inverseBindMatrices"] = 9; },
       "error: skin 0, inverse bind matrices: accessor 9 does not exist"},
      {"uneven_scale",
       [](nlohmann::json& j) {
         j["nodes"][0]["scale"] = {0.01, 0.02, 0.01};
       },
       "error: node 0 'Armature': its scale is uneven"},
  };
  for (const Case& c : cases) {
    const std::string path = hand_made(c.name, c.edit);
    Result<Clip> r = read_gltf(path);
    ASSERT_FALSE(r.ok()) << c.name;
    const std::string m = r.status().message();
    EXPECT_EQ(m.rfind(path + ":", 0), 0u) << c.name << ": " << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << c.name << ": " << m;
    EXPECT_NE(m.find("error: "), std::string::npos) << c.name << ": " << m;
    if (!c.message.empty()) {
      EXPECT_NE(m.find(c.message), std::string::npos) << c.name << ": " << m;
    }
  }
  // A NaN key time, in the buffer itself.
  {
    const std::string path = hand_made("nan");
    std::ifstream file(path);
    nlohmann::json j = nlohmann::json::parse(file);
    std::string data = floats({0.0f, std::nanf("")});
    data += std::string(136, '\0');
    j["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64(data);
    write_text(path, j.dump());
    Result<Clip> r = read_gltf(path);
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.status().message().find("error: animation 'wave' channel 0, key times, accessor 0: holds a non-finite value at element 1"),
              std::string::npos)
        << r.status().message();
  }
  // A skin without joints (glTF asks for at least one).
  const std::string empty_skin = hand_made("empty_skin", [](nlohmann::json& j) { j["skins"][0]["joints"] = nlohmann::json::array(); });
  EXPECT_EQ(read_gltf(empty_skin).status().message(), empty_skin + ": error: skin 0 has no joints");
  // Not glTF at all, and a .glb cut short.
  const std::string text = testing::temp_path("text.glb");
  write_text(text, "HIERARCHY\nROOT Hips\n");
  EXPECT_EQ(read_clip_file(text).status().message().find(text + ": error: "), 0u);
  const std::vector<std::string> clips = testing::real_clips("neutral");
  if (!clips.empty()) {
    const std::string glb = testing::temp_path("cut.glb");
    ASSERT_TRUE(write_clip_file(read_bvh(clips[0]).value(), glb).ok());
    std::ifstream in(glb, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    write_text(glb, bytes.substr(0, bytes.size() / 2));
    Result<Clip> cut = read_clip_file(glb);
    ASSERT_FALSE(cut.ok());
    EXPECT_EQ(cut.status().message().find(glb + ": error: "), 0u) << cut.status().message();
  }
}

// The hand-made rig with a skinned triangle (positions, joints, weights), a material and a
// PNG texture in a buffer view of its own: a character.
std::string character(const std::string& name) {
  return hand_made(name, [](nlohmann::json& j) {
    std::string data;
    // The buffer of hand_made, then at 144: 3 positions (36 bytes), 3 joint quads (12 bytes),
    // 3 weights (48 bytes), and an image's bytes (8: enough for the test, not decoded).
    const std::string base = j["buffers"][0]["uri"].get<std::string>();
    data += floats({0, 0, 0, 0.1f, 0, 0, 0, 0, 1.5f});
    const unsigned char joints[12] = {0, 0, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0};
    data += std::string(reinterpret_cast<const char*>(joints), 12);
    data += floats({1, 0, 0, 0, 0.5f, 0.5f, 0, 0, 1, 0, 0, 0});
    data += "\x89PNG\r\n\x1a\n";
    j["buffers"].push_back({{"byteLength", data.size()}, {"uri", "data:application/octet-stream;base64," + base64(data)}});
    j["bufferViews"].push_back({{"buffer", 1}, {"byteOffset", 0}, {"byteLength", 36}});
    j["bufferViews"].push_back({{"buffer", 1}, {"byteOffset", 36}, {"byteLength", 12}});
    j["bufferViews"].push_back({{"buffer", 1}, {"byteOffset", 48}, {"byteLength", 48}});
    j["bufferViews"].push_back({{"buffer", 1}, {"byteOffset", 96}, {"byteLength", 8}});
    j["accessors"].push_back(
        {{"bufferView", 4}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"}, {"min", {0, 0, 0}}, {"max", {0.1, 0, 1.5}}});
    j["accessors"].push_back({{"bufferView", 5}, {"componentType", 5121}, {"count", 3}, {"type", "VEC4"}});
    j["accessors"].push_back({{"bufferView", 6}, {"componentType", 5126}, {"count", 3}, {"type", "VEC4"}});
    j["images"] = {{{"bufferView", 7}, {"mimeType", "image/png"}}};
    j["textures"] = {{{"source", 0}}};
    j["materials"] = {{{"name", "skin"}, {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}};
    nlohmann::json primitive = {{"attributes", {{"POSITION", 4}, {"JOINTS_0", 5}, {"WEIGHTS_0", 6}}}, {"material", 0}};
    nlohmann::json mesh = {{"name", "body"}, {"primitives", nlohmann::json::array({primitive})}};
    j["meshes"] = nlohmann::json::array({mesh});
    j["nodes"].push_back({{"name", "Body"}, {"mesh", 0}, {"skin", 0}});
    j["scenes"][0]["nodes"].push_back(4);
  });
}

TEST(Gltf, ACharacterKeepsItsMeshSkinAndTexturesAndGetsTheNewAnimation) {
  const std::string in = character("character");
  GltfReadOptions options;
  options.fps = 10.0;
  Clip clip = read_gltf(in, options).value();
  // An edit: the head turned 30 degrees more in every frame.
  for (int f = 0; f < clip.num_frames; ++f)
    clip.rotation(f, 1) = clip.rotation(f, 1) * Quat(Eigen::AngleAxisd(kPi / 6, Eigen::Vector3d::UnitY()));
  for (const char* ext : {".glb", ".gltf"}) {
    const std::string out = testing::temp_path(std::string("edited") + ext);
    ASSERT_TRUE(write_clip_file(clip, out, character_of(in), "edited").ok());
    Result<std::vector<std::string>> names = gltf_animation_names(out);
    ASSERT_TRUE(names.ok()) << names.status().message();
    EXPECT_EQ(names.value(), (std::vector<std::string>{"wave", "edited"})) << "the character's own animation is kept";
    // The edited animation reads back as the clip, in the character's frames (the Armature's
    // scale and turn undone on the way out, done again on the way in).
    GltfReadOptions edited;
    edited.animation = "edited";
    Result<Clip> back = read_gltf(out, edited);
    ASSERT_TRUE(back.ok()) << back.status().message();
    EXPECT_LT(compare_clips(clip, back.value(), out).value().back().max_angle_deg, 1e-4) << ext;
    EXPECT_LT((back.value().root_position(5) - clip.root_position(5)).norm(), 1e-6) << ext;
    // Mesh, skin, material and texture are all there, the image's bytes as they were.
    tinygltf::Model m;
    tinygltf::TinyGLTF loader;
    std::string err, warn;
    loader.SetImageLoader(
        [](tinygltf::Image* image, const int, std::string*, std::string*, int, int, const unsigned char* bytes, int size, void*) {
          image->image.assign(bytes, bytes + size);
          return true;
        },
        nullptr);
    const bool ok =
        std::string(ext) == ".glb" ? loader.LoadBinaryFromFile(&m, &err, &warn, out) : loader.LoadASCIIFromFile(&m, &err, &warn, out);
    ASSERT_TRUE(ok) << err;
    ASSERT_EQ(m.meshes.size(), 1u);
    EXPECT_EQ(m.accessors[m.meshes[0].primitives[0].attributes.at("POSITION")].count, 3u);
    EXPECT_EQ(m.skins.size(), 1u);
    EXPECT_EQ(m.skins[0].joints, (std::vector<int>{1, 2}));
    ASSERT_EQ(m.materials.size(), 1u);
    EXPECT_EQ(m.materials[0].name, "skin");
    ASSERT_EQ(m.images.size(), 1u);
    EXPECT_EQ(std::string(m.images[0].image.begin(), m.images[0].image.end()), "\x89PNG\r\n\x1a\n");
    EXPECT_EQ(m.buffers.size(), 1u) << "one buffer: the .glb's binary chunk";
  }
}

TEST(Gltf, OutputsForOtherFormatsAreRefusedAndNothingIsLeftBehind) {
  const Clip c = parse_bvh(testing::small_bvh({"0 0 0 0 0 0 0 0 0 0 0 0"}), "small").value();
  const std::string fbx = testing::temp_path("out.fbx");
  const Status s = write_clip_file(c, fbx);
  EXPECT_EQ(s.message(), fbx + ": error: clips are written as BVH (.bvh) or glTF (.glb, .gltf), and '.fbx' names another format");
  EXPECT_FALSE(std::filesystem::exists(fbx));
}

}  // namespace
}  // namespace decouple
