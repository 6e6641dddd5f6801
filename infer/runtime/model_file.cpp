#include "runtime/model_file.h"

#include "core/bytes.h"
#include "core/text.h"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>
#include <sstream>

namespace decouple {
namespace {

constexpr char kMagic[8] = {'D', 'C', 'P', 'L', 'M', 'D', 'L', 0x1a};
constexpr std::size_t kHeaderSize = 8 + 4 + 4 + 8 + 8;
// Caps checked before anything is allocated from a count in the file.
constexpr std::uint32_t kMaxTensors = 64, kMaxRank = 4, kMaxNameLength = 256;
constexpr std::uint64_t kMaxElements = 1ull << 28, kMaxMeta = 1u << 20;

template <class T>
void put(std::string& out, T v) {
  put_bytes(out, v);
}

// Checked reads, plus errors that name the file.
class Reader : public ByteReader {
 public:
  Reader(std::string_view data, const std::string& source) : ByteReader(data), source_(source) {}
  Error error(const std::string& what) const { return error_at(source_, what); }

 private:
  std::string source_;
};

// Tensor names are identifiers like "hidden.weight": printable ASCII without spaces.
bool printable_name(std::string_view name) {
  for (char c : name)
    if (static_cast<unsigned char>(c) <= 0x20 || static_cast<unsigned char>(c) >= 0x7f) return false;
  return true;
}

// The feature settings in the metadata, driven by their table (FeatureSettings::visit) in the
// layout of format version 1 (FORMAT.md): the switches packed into one "features.switches" line
// of 0/1 in table order, each number and axis on its own "features.<key>" line, and the joints
// section as one tab-separated "features.joints" line.
class FeatureMetaWriter : public SettingsVisitor {
 public:
  std::ostringstream out;
  void flag(const char*, bool& value, const char*) override { switches_ += value ? '1' : '0'; }
  void number(const char* key, double& value, const Range&, const char*, const char*) override {
    flush_switches();
    out << "features." << key << "\t" << number_text(value, 17) << "\n";
  }
  void whole(const char* key, std::int64_t& value, const Range&, const char*) override {
    flush_switches();
    out << "features." << key << "\t" << value << "\n";
  }
  void choice(const char* key, int& index, const std::vector<const char*>& names, const char*) override {
    flush_switches();
    out << "features." << key << "\t" << names[index] << "\n";
  }
  void text(const char*, std::string& value, const char*) override { section_ += "\t" + value; }
  void text_list(const char*, std::vector<std::string>&, const char*) override {}
  void enter(const char* key, const char*, bool*) override {
    flush_switches();
    section_ = std::string("features.") + key;
  }
  void leave() override { out << section_ << "\n"; }
  void flush_switches() {
    if (!switches_.empty()) out << "features.switches\t" << switches_ << "\n";
    switches_.clear();
  }
  using SettingsVisitor::choice;
  using SettingsVisitor::whole;

 private:
  std::string switches_, section_;
};

// Reads what FeatureMetaWriter wrote: `lines` maps "features.<key>" to its tab-separated cells.
class FeatureMetaReader : public SettingsVisitor {
 public:
  explicit FeatureMetaReader(const std::map<std::string, std::vector<std::string>>& lines) : lines_(lines) {}
  std::string bad_key;  ///< the first line that did not read, "" when all did
  std::set<std::string> used;

  void flag(const char*, bool& value, const char*) override {
    const std::vector<std::string>* c = cells("features.switches");
    if (!c) return;
    if (c->size() != 1 || (*c)[0].size() <= switch_index_) return fail("features.switches");
    value = (*c)[0][switch_index_++] == '1';
  }
  void number(const char* key, double& value, const Range&, const char*, const char*) override {
    const std::string k = std::string("features.") + key;
    const std::vector<std::string>* c = cells(k);
    if (!c) return;
    char* end = nullptr;
    const double v = c->size() == 1 ? std::strtod((*c)[0].c_str(), &end) : 0.0;
    if (c->size() != 1 || (*c)[0].empty() || *end != '\0' || !std::isfinite(v)) return fail(k);
    value = v;
  }
  void whole(const char* key, std::int64_t& value, const Range& range, const char* doc) override {
    double v = static_cast<double>(value);
    number(key, v, range, "", doc);
    value = static_cast<std::int64_t>(v);
  }
  void choice(const char* key, int& index, const std::vector<const char*>& names, const char*) override {
    const std::string k = std::string("features.") + key;
    const std::vector<std::string>* c = cells(k);
    if (!c) return;
    for (std::size_t i = 0; c->size() == 1 && i < names.size(); ++i)
      if ((*c)[0] == names[i]) {
        index = static_cast<int>(i);
        return;
      }
    fail(k);
  }
  void text(const char*, std::string& value, const char*) override {
    const std::vector<std::string>* c = cells(section_);
    if (!c) return;
    if (c->size() <= text_index_) return fail(section_);
    value = (*c)[text_index_++];
  }
  void text_list(const char*, std::vector<std::string>&, const char*) override {}
  void enter(const char* key, const char*, bool*) override {
    section_ = std::string("features.") + key;
    text_index_ = 0;
  }
  void leave() override {
    const std::vector<std::string>* c = cells(section_);
    if (c && c->size() != text_index_) fail(section_);
  }
  using SettingsVisitor::choice;
  using SettingsVisitor::whole;

 private:
  const std::vector<std::string>* cells(const std::string& key) {
    const auto it = lines_.find(key);
    if (it == lines_.end()) return nullptr;
    used.insert(key);
    return &it->second;
  }
  void fail(const std::string& key) {
    if (bad_key.empty()) bad_key = key;
  }
  const std::map<std::string, std::vector<std::string>>& lines_;
  std::string section_;
  std::size_t switch_index_ = 0, text_index_ = 0;
};

// The metadata as "key<TAB>value" lines; repeated keys make lists.
std::string encode_meta(const ModelData& m) {
  std::ostringstream s;
  // One line: a line break in the description would end it and start a line no reader knows.
  std::string description = m.description;
  std::replace(description.begin(), description.end(), '\n', ' ');
  s << "description\t" << description << "\n";
  // Format 2 joint lines: name, parent, OFFSET, channels ("-" for none), End Site when it has one.
  auto triple = [](const Eigen::Vector3d& v) { return shortest_text(v.x()) + " " + shortest_text(v.y()) + " " + shortest_text(v.z()); };
  for (const Joint& j : m.skeleton.joints) {
    std::string channels;
    for (Channel c : j.channels) channels += (channels.empty() ? "" : " ") + std::string(channel_name(c));
    s << "joint\t" << j.name << "\t" << j.parent << "\t" << triple(j.offset) << "\t" << (channels.empty() ? "-" : channels);
    if (j.end_site) s << "\t" << triple(*j.end_site);
    s << "\n";
  }
  for (const std::string& j : m.pose_joints) s << "pose_joint\t" << j << "\n";
  for (std::size_t l = 0; l < m.layers.size(); ++l) s << "layer\t" << m.layers[l] << "\t" << m.activations[l] << "\n";
  FeatureSettings f = m.features;
  FeatureMetaWriter w;
  f.visit(w);
  w.flush_switches();
  s << w.out.str();
  return s.str();
}

std::vector<std::string> split_tabs(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream s(line);
  while (std::getline(s, cell, '\t')) out.push_back(cell);
  return out;
}

// Three space-separated finite numbers.
bool read_triple(const std::string& cell, Eigen::Vector3d& v) {
  std::istringstream in(cell);
  std::string x, y, z, extra;
  if (!(in >> x >> y >> z) || (in >> extra)) return false;
  for (int k = 0; k < 3; ++k) {
    const std::string& t = k == 0 ? x : k == 1 ? y : z;
    char* end = nullptr;
    v[k] = std::strtod(t.c_str(), &end);
    if (*end != '\0' || !std::isfinite(v[k])) return false;
  }
  return true;
}

// A "joint" line: name and parent (format 1), then OFFSET, channels and End Site (format 2).
// Format 1 joints get the CMU channel layout (the root translated, every joint rotated Z Y X):
// only the hierarchy is known.
bool read_joint_line(const std::vector<std::string>& c, FormatVersion version, Skeleton& skeleton) {
  const bool v1 = version == FormatVersion::kV1;
  if (v1 ? c.size() != 3 : (c.size() != 5 && c.size() != 6)) return false;
  Joint j;
  j.name = c[1];
  char* end = nullptr;
  const long parent = std::strtol(c[2].c_str(), &end, 10);
  if (c[2].empty() || *end != '\0' || parent < -1 || parent >= static_cast<long>(skeleton.joints.size())) return false;
  j.parent = static_cast<int>(parent);
  if (v1) {
    if (j.parent < 0) j.channels = {Channel::Xposition, Channel::Yposition, Channel::Zposition};
    for (Channel ch : {Channel::Zrotation, Channel::Yrotation, Channel::Xrotation}) j.channels.push_back(ch);
  } else {
    if (!read_triple(c[3], j.offset)) return false;
    if (c[4] != "-") {
      std::istringstream in(c[4]);
      for (std::string name; in >> name;) {
        const std::optional<Channel> ch = parse_channel(name);
        if (!ch || j.channels.size() >= 6) return false;
        j.channels.push_back(*ch);
      }
    }
    if (c.size() == 6) {
      Eigen::Vector3d e;
      if (!read_triple(c[5], e)) return false;
      j.end_site = e;
    }
  }
  skeleton.joints.push_back(std::move(j));
  return true;
}

Status decode_meta(std::string_view text, ModelData& m, const Reader& r) {
  std::istringstream in{std::string(text)};
  int line_no = 0;
  std::map<std::string, std::vector<std::string>> feature_lines;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    // Names end up in messages and BVH headers: control characters mean a damaged file.
    if (std::any_of(line.begin(), line.end(), [](char ch) { return (static_cast<unsigned char>(ch) < 0x20 && ch != '\t') || ch == 0x7f; }))
      return r.error("metadata line " + std::to_string(line_no) + " holds control characters: " + quoted(line));
    const std::vector<std::string> c = split_tabs(line);
    if (c.empty()) continue;
    const std::string& key = c[0];
    auto bad = [&]() { return r.error("metadata line " + std::to_string(line_no) + " (" + quoted(key) + ") is malformed"); };
    if (key == "description") {
      m.description = line.size() > 12 ? line.substr(12) : "";
    } else if (key == "joint") {
      if (!read_joint_line(c, m.version, m.skeleton)) return bad();
    } else if (key == "pose_joint") {
      if (c.size() != 2) return bad();
      m.pose_joints.push_back(c[1]);
    } else if (key == "layer") {
      if (c.size() != 3 || (c[2] != "tanh" && c[2] != "linear")) return bad();
      m.layers.push_back(c[1]);
      m.activations.push_back(c[2]);
    } else if (key.rfind("features.", 0) == 0) {
      if (feature_lines.count(key)) return bad();
      feature_lines[key] = std::vector<std::string>(c.begin() + 1, c.end());
    } else {
      return r.error("metadata line " + std::to_string(line_no) + ": unknown key " + quoted(key));
    }
  }
  FeatureMetaReader features(feature_lines);
  m.features.visit(features);
  if (!features.bad_key.empty()) return r.error("metadata " + quoted(features.bad_key) + " is malformed");
  for (const auto& [key, cells] : feature_lines)
    if (!features.used.count(key)) return r.error("metadata: unknown key " + quoted(key));
  return Status::success();
}

}  // namespace

std::size_t NamedTensor::size() const {
  std::size_t n = 1;
  for (std::uint32_t d : shape) n *= d;
  return n;
}

const NamedTensor* ModelData::find(std::string_view name) const {
  for (const NamedTensor& t : tensors)
    if (t.name == name) return &t;
  return nullptr;
}

// Eigen's half rounds to nearest even and keeps infinities and NaN (F16C instructions where the
// build has them).
std::uint16_t float_to_half(float f) { return Eigen::numext::bit_cast<std::uint16_t>(Eigen::half(f)); }

float half_to_float(std::uint16_t h) { return static_cast<float>(Eigen::numext::bit_cast<Eigen::half>(h)); }

std::string encode_model(const ModelData& m, WeightStorage storage) {
  std::string payload;
  const std::string meta = encode_meta(m);
  put<std::uint32_t>(payload, static_cast<std::uint32_t>(meta.size()));
  payload += meta;
  put<std::uint32_t>(payload, static_cast<std::uint32_t>(m.tensors.size()));
  for (const NamedTensor& t : m.tensors) {
    put<std::uint16_t>(payload, static_cast<std::uint16_t>(t.name.size()));
    payload += t.name;
    put<std::uint32_t>(payload, static_cast<std::uint32_t>(t.shape.size()));
    for (std::uint32_t d : t.shape) put<std::uint32_t>(payload, d);
    // References stay float32 so that a float16 file still checks against LibTorch's outputs.
    const bool half = storage == WeightStorage::kFloat16 && t.name.rfind("reference.", 0) != 0;
    put<std::uint8_t>(payload, half ? 1 : 0);
    for (float v : t.data) {
      if (half)
        put<std::uint16_t>(payload, float_to_half(v));
      else
        put<float>(payload, v);
    }
  }
  std::string out(kMagic, sizeof kMagic);
  put<std::uint32_t>(out, static_cast<std::uint32_t>(kCurrentFormat));
  put<std::uint32_t>(out, static_cast<std::uint32_t>(storage));
  put<std::uint64_t>(out, payload.size());
  put<std::uint64_t>(out, fnv1a(payload.data(), payload.size()));
  return out + payload;
}

Result<ModelData> decode_model(std::string_view bytes, const std::string& source) {
  Reader header(bytes, source);
  if (bytes.size() < kHeaderSize)
    return header.error("file is " + std::to_string(bytes.size()) + " bytes, shorter than a model file's " + std::to_string(kHeaderSize) +
                        "-byte header (truncated, or not a model file)");
  if (std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) return header.error("not a Decouple model file (bad magic)");
  std::string_view skip;
  header.bytes(sizeof kMagic, skip);
  std::uint32_t version = 0, storage = 0;
  std::uint64_t payload_size = 0, checksum = 0;
  header.get(version);
  header.get(storage);
  header.get(payload_size);
  header.get(checksum);
  if (version != static_cast<std::uint32_t>(FormatVersion::kV1) && version != static_cast<std::uint32_t>(FormatVersion::kV2))
    return header.error("format version " + std::to_string(version) + " is not supported (this build reads versions 1 and 2)");
  if (storage > 1) return header.error("unknown weight storage " + std::to_string(storage));
  if (payload_size != header.left())
    return header.error("file is " + std::to_string(bytes.size()) + " bytes but its header says " +
                        std::to_string(kHeaderSize + payload_size) + " (truncated or padded)");
  const std::string_view payload = bytes.substr(kHeaderSize);
  if (fnv1a(payload.data(), payload.size()) != checksum) return header.error("checksum mismatch (the file is corrupted)");

  Reader r(payload, source);
  ModelData m;
  m.storage = static_cast<WeightStorage>(storage);
  m.version = static_cast<FormatVersion>(version);
  m.checksum = checksum;
  m.has_rest_pose = m.version != FormatVersion::kV1;
  std::uint32_t meta_size = 0;
  std::string_view meta;
  if (!r.get(meta_size) || meta_size > kMaxMeta || !r.bytes(meta_size, meta)) return r.error("metadata is truncated or too large");
  DECOUPLE_RETURN_IF_ERROR(decode_meta(meta, m, r));
  std::uint32_t count = 0;
  if (!r.get(count) || count > kMaxTensors) return r.error("tensor count is missing or above " + std::to_string(kMaxTensors));
  for (std::uint32_t i = 0; i < count; ++i) {
    NamedTensor t;
    std::uint16_t name_length = 0;
    std::string_view name;
    if (!r.get(name_length) || name_length > kMaxNameLength || !r.bytes(name_length, name))
      return r.error("tensor " + std::to_string(i) + ": name is truncated");
    t.name = std::string(name);
    if (name.empty() || !printable_name(name)) return r.error("tensor " + std::to_string(i) + ": name " + quoted(name) + " is not a name");
    std::uint32_t rank = 0;
    if (!r.get(rank) || rank == 0 || rank > kMaxRank) return r.error("tensor " + quoted(t.name) + ": bad rank");
    std::uint64_t elements = 1;
    for (std::uint32_t d = 0; d < rank; ++d) {
      std::uint32_t dim = 0;
      if (!r.get(dim) || dim == 0 || dim > (1u << 24)) return r.error("tensor " + quoted(t.name) + ": bad shape");
      t.shape.push_back(dim);
      elements *= dim;
      if (elements > kMaxElements) return r.error("tensor " + quoted(t.name) + ": too many elements");
    }
    std::uint8_t half = 0;
    if (!r.get(half) || half > 1) return r.error("tensor " + quoted(t.name) + ": bad element type");
    // The header's storage flag sits outside the checksum; tying it to the element types (which
    // are inside) means a flipped flag is caught instead of loosening `check`'s tolerance.
    const bool reference = t.name.rfind("reference.", 0) == 0;
    if (half != (reference ? 0u : storage))
      return r.error("tensor " + quoted(t.name) + " is stored as " + (half ? "float16" : "float32") + " but the header says " +
                     (storage ? "float16" : "float32") + " weights (the header is damaged)");
    const std::size_t element_size = half ? 2 : 4;
    if (r.left() / element_size < elements)
      return r.error("tensor " + quoted(t.name) + ": data is truncated (" + std::to_string(elements) + " values expected)");
    t.data.resize(elements);
    for (float& v : t.data) {
      if (half) {
        std::uint16_t h = 0;
        r.get(h);
        v = half_to_float(h);
      } else {
        r.get(v);
      }
      if (!std::isfinite(v)) return r.error("tensor " + quoted(t.name) + ": non-finite value");
    }
    m.tensors.push_back(std::move(t));
  }
  if (r.left() != 0) return r.error(std::to_string(r.left()) + " unexpected bytes after the tensors");

  // Consistency: layers chain, normalisation matches the features, references match the shapes.
  const int feature_dim = m.features.dimension();
  const std::size_t pose_dim = 4 * m.pose_joints.size();
  if (m.layers.empty()) return r.error("the model has no layers");
  if (m.skeleton.joints.empty()) return r.error("the model has no skeleton");
  if (Status valid = m.skeleton.validate(); !valid.ok()) return r.error("the model's skeleton is invalid: " + valid.message());
  std::size_t width = static_cast<std::size_t>(feature_dim);
  for (const std::string& layer : m.layers) {
    const NamedTensor* w = m.find(layer + ".weight");
    const NamedTensor* b = m.find(layer + ".bias");
    if (!w || !b) return r.error("tensor '" + layer + (w ? ".bias" : ".weight") + "' is missing");
    if (w->shape.size() != 2 || w->shape[1] != width)
      return r.error("tensor '" + layer + ".weight' has shape that does not take " + std::to_string(width) + " inputs");
    if (b->shape.size() != 1 || b->shape[0] != w->shape[0]) return r.error("tensor '" + layer + ".bias' does not match its weight");
    width = w->shape[0];
  }
  if (width != pose_dim)
    return r.error("the last layer gives " + std::to_string(width) + " values, the pose layout " + std::to_string(pose_dim));
  for (const char* name : {"features.mean", "features.std"}) {
    const NamedTensor* t = m.find(name);
    if (!t || t->size() != static_cast<std::size_t>(feature_dim))
      return r.error(std::string("tensor '") + name + "' is missing or not " + std::to_string(feature_dim) + " values");
  }
  const NamedTensor* rf = m.find("reference.features");
  const NamedTensor* rp = m.find("reference.poses");
  if (!rf || !rp || rf->shape.size() != 2 || rp->shape.size() != 2 || rf->shape[0] != rp->shape[0] ||
      rf->shape[1] != static_cast<std::uint32_t>(feature_dim) || rp->shape[1] != pose_dim)
    return r.error("reference inputs and outputs are missing or do not match the network");
  if (const NamedTensor* speeds = m.find(kAdaptationSpeeds))
    if (speeds->shape.size() != 1 || std::any_of(speeds->data.begin(), speeds->data.end(), [](float v) { return v < 0; }))
      return r.error("tensor '" + std::string(kAdaptationSpeeds) + "' must be one speed per take, none below 0");
  return m;
}

}  // namespace decouple
