#include "config/config_reader.h"

#include "core/file_io.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <sstream>
#include <utility>

namespace decouple {

// What all maps of one config share: where it came from, the first error, and every map read so
// that finish() can look for keys nobody asked for.
struct ConfigMap::Shared {
  std::string source;
  std::string first_error;
  struct Seen {
    YAML::Node node;
    std::string path;
    std::set<std::string> asked;
  };
  std::vector<std::shared_ptr<Seen>> maps;
};

struct ConfigMap::Impl {
  YAML::Node node;
  std::shared_ptr<Shared::Seen> seen;
};

namespace {

int line_of(const YAML::Node& node) { return node.IsDefined() && node.Mark().line >= 0 ? node.Mark().line + 1 : 0; }

std::string where(const std::string& source, int line) { return line > 0 ? source + ":" + std::to_string(line) : source; }

std::string scalar_text(const YAML::Node& n) { return n.IsScalar() ? quoted(n.Scalar()) : "a non-scalar value"; }

// The known key a misspelling most likely meant: a near miss by edit distance (a third of the
// key's length, at least 2), or a key the typo starts with ("data_typo" for "data"); "" if none.
std::string nearest_key(const std::string& key, const std::set<std::string>& known) {
  std::string best;
  int best_distance = 1 << 30;
  for (const std::string& k : known) {
    const int d = edit_distance(key, k);
    if (d < best_distance) {
      best_distance = d;
      best = k;
    }
  }
  if (!best.empty() && best_distance <= std::max<int>(2, static_cast<int>(key.size()) / 3)) return best;
  for (const std::string& k : known)
    if (k.size() >= 3 && key.rfind(k, 0) == 0) return k;
  return "";
}

}  // namespace

int edit_distance(const std::string& a, const std::string& b) {
  std::vector<int> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = static_cast<int>(j);
  for (std::size_t i = 1; i <= a.size(); ++i) {
    int diagonal = row[0];
    row[0] = static_cast<int>(i);
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const int up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

ConfigMap::ConfigMap(std::shared_ptr<Shared> shared, std::unique_ptr<Impl> impl, std::string path)
    : shared_(std::move(shared)), impl_(std::move(impl)), path_(std::move(path)) {}
ConfigMap::ConfigMap(const ConfigMap& o) : shared_(o.shared_), impl_(std::make_unique<Impl>(*o.impl_)), path_(o.path_) {}
ConfigMap& ConfigMap::operator=(const ConfigMap& o) {
  shared_ = o.shared_;
  impl_ = std::make_unique<Impl>(*o.impl_);
  path_ = o.path_;
  return *this;
}
ConfigMap::~ConfigMap() = default;

Result<ConfigMap> ConfigMap::parse(const std::string& text, const std::string& source) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    return decouple::error_at(where(source, e.mark.line >= 0 ? e.mark.line + 1 : 0), "invalid YAML: " + e.msg);
  }
  if (root.IsNull()) root = YAML::Node(YAML::NodeType::Map);
  if (!root.IsMap()) return decouple::error_at(source, "the config must be a mapping of keys to values");
  auto shared = std::make_shared<Shared>();
  shared->source = source;
  auto impl = std::make_unique<Impl>();
  impl->node = root;
  impl->seen = std::make_shared<Shared::Seen>(Shared::Seen{root, "", {}});
  shared->maps.push_back(impl->seen);
  return ConfigMap(shared, std::move(impl), "");
}

Result<ConfigMap> ConfigMap::load_file(const std::string& path, const std::vector<std::string>& overrides) {
  Result<std::string> text = read_file(path);
  if (!text) return Error{text.message()};
  Result<ConfigMap> m = parse(text.value(), path);
  if (!m) return m;
  for (const std::string& o : overrides) DECOUPLE_RETURN_IF_ERROR(m.value().apply_override(o));
  return m;
}

const std::string& ConfigMap::source() const { return shared_->source; }

Status ConfigMap::apply_override(const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0) return decouple::error_at("--set", "'" + assignment + "' is not key.path=value");
  const std::string path = assignment.substr(0, eq), value = assignment.substr(eq + 1);
  YAML::Node parsed;
  try {
    parsed = YAML::Load(value);
  } catch (const YAML::Exception& e) {
    return decouple::error_at("--set", path + ": value '" + value + "' is not valid YAML: " + e.msg);
  }
  // An empty value (or YAML's null) would silently mean "the built-in default", neither the
  // file's value nor what was meant; an empty string is written "".
  if (parsed.IsNull()) return decouple::error_at("--set", path + ": no value after '=' (write key=\"\" for an empty string)");
  std::vector<std::string> parts;
  std::stringstream ss(path);
  for (std::string part; std::getline(ss, part, '.');) parts.push_back(part);
  // yaml-cpp nodes are handles, and `a = b` between nodes copies content into a: walk with
  // reset(), which rebinds the handle instead.
  YAML::Node node;
  node.reset(impl_->node);
  for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
    const YAML::Node child = std::as_const(node)[parts[i]];
    if (child.IsDefined() && !child.IsNull() && !child.IsMap())
      return decouple::error_at("--set", path + ": '" + parts[i] + "' is not a mapping");
    if (!child.IsDefined() || child.IsNull()) node[parts[i]] = YAML::Node(YAML::NodeType::Map);
    YAML::Node next = node[parts[i]];
    node.reset(next);
  }
  node[parts.back()] = parsed;
  return Status::success();
}

void ConfigMap::fail(const Error& e) {
  if (shared_->first_error.empty()) shared_->first_error = e.message;
}

Error ConfigMap::error_at(const std::string& key, const std::string& why) const {
  const YAML::Node n = std::as_const(impl_->node)[key];
  const int line = line_of(n) > 0 ? line_of(n) : line_of(impl_->node);
  return decouple::error_at(where(shared_->source, line), key_path(key) + ": " + why);
}

std::string ConfigMap::location(const std::string& key) const {
  const YAML::Node n = std::as_const(impl_->node)[key];
  return where(shared_->source, line_of(n) > 0 ? line_of(n) : line_of(impl_->node));
}

bool ConfigMap::has(const std::string& key) const {
  impl_->seen->asked.insert(key);
  const YAML::Node n = std::as_const(impl_->node)[key];
  return n.IsDefined() && !n.IsNull();
}

double ConfigMap::number(const std::string& key, double fallback, const Range& range, const char* unit) {
  if (!has(key)) return fallback;
  const YAML::Node n = std::as_const(impl_->node)[key];
  double v = 0.0;
  try {
    v = n.as<double>();
  } catch (const YAML::Exception&) {
    fail(error_at(key, "expected a number, found " + scalar_text(n)));
    return fallback;
  }
  if (!range.contains(v)) {
    fail(error_at(key, "must be in " + range.text() + (*unit ? std::string(" ") + unit : "") + ", found " + n.Scalar()));
    return fallback;
  }
  return v;
}

std::int64_t ConfigMap::whole(const std::string& key, std::int64_t fallback, const Range& range) {
  if (!has(key)) return fallback;
  const YAML::Node n = std::as_const(impl_->node)[key];
  long long v = 0;
  try {
    v = n.as<long long>();
  } catch (const YAML::Exception&) {
    fail(error_at(key, "expected a whole number, found " + scalar_text(n)));
    return fallback;
  }
  if (!range.contains(static_cast<double>(v))) {
    fail(error_at(key, "must be in " + range.text() + ", found " + n.Scalar()));
    return fallback;
  }
  return v;
}

bool ConfigMap::boolean(const std::string& key, bool fallback) {
  if (!has(key)) return fallback;
  const YAML::Node n = std::as_const(impl_->node)[key];
  try {
    return n.as<bool>();
  } catch (const YAML::Exception&) {
    fail(error_at(key, "expected true or false, found " + scalar_text(n)));
    return fallback;
  }
}

std::string ConfigMap::text(const std::string& key, const std::string& fallback) {
  if (!has(key)) return fallback;
  const YAML::Node n = std::as_const(impl_->node)[key];
  if (!n.IsScalar()) {
    fail(error_at(key, "expected a string"));
    return fallback;
  }
  return n.Scalar();
}

int ConfigMap::choice(const std::string& key, int fallback, const std::vector<const char*>& names) {
  if (!has(key)) return fallback;
  const YAML::Node n = std::as_const(impl_->node)[key];
  std::string list;
  for (const char* c : names) list += (list.empty() ? "" : ", ") + std::string(c);
  if (n.IsScalar())
    for (std::size_t i = 0; i < names.size(); ++i)
      if (n.Scalar() == names[i]) return static_cast<int>(i);
  fail(error_at(key, "must be one of " + list + ", found " + scalar_text(n)));
  return fallback;
}

std::vector<std::string> ConfigMap::text_list(const std::string& key) {
  std::vector<std::string> out;
  if (!has(key)) return out;
  const YAML::Node n = std::as_const(impl_->node)[key];
  if (n.IsScalar()) return {n.Scalar()};
  if (!n.IsSequence()) {
    fail(error_at(key, "expected a list of strings"));
    return out;
  }
  for (const YAML::Node& item : n) {
    if (!item.IsScalar()) {
      fail(error_at(key, "expected a list of strings"));
      return {};
    }
    out.push_back(item.Scalar());
  }
  return out;
}

ConfigMap ConfigMap::map(const std::string& key) {
  const YAML::Node n = std::as_const(impl_->node)[key];
  const bool present = has(key);
  if (present && !n.IsMap()) {
    fail(error_at(key, "expected a mapping of keys to values"));
  }
  auto impl = std::make_unique<Impl>();
  impl->node = present && n.IsMap() ? n : YAML::Node(YAML::NodeType::Map);
  impl->seen = std::make_shared<Shared::Seen>(Shared::Seen{impl->node, key_path(key), {}});
  shared_->maps.push_back(impl->seen);
  return ConfigMap(shared_, std::move(impl), key_path(key));
}

std::vector<std::string> ConfigMap::keys() {
  std::vector<std::string> out;
  for (const auto& entry : std::as_const(impl_->node))
    if (entry.first.IsScalar()) {
      out.push_back(entry.first.Scalar());
      impl_->seen->asked.insert(out.back());
    }
  return out;
}

Status ConfigMap::finish() const {
  for (const auto& seen : shared_->maps) {
    // YAML parsers keep the first of two equal keys; the second would be silently ignored.
    std::map<std::string, int> first_line;
    for (const auto& entry : seen->node) {
      // YAML allows lists and mappings as keys ("? [a, b]: 1"); as<std::string>() would throw.
      if (!entry.first.IsScalar())
        return decouple::error_at(where(shared_->source, line_of(entry.first)),
                                  (seen->path.empty() ? "" : seen->path + ": ") + "a key must be a plain name, not a list or a mapping");
      const std::string key = entry.first.as<std::string>();
      const auto [first, fresh] = first_line.emplace(key, line_of(entry.first));
      if (!fresh)
        return decouple::error_at(
            where(shared_->source, line_of(entry.first)),
            (seen->path.empty() ? key : seen->path + "." + key) + ": given twice (first on line " + std::to_string(first->second) + ")");
    }
    for (const auto& entry : seen->node) {
      const std::string key = entry.first.as<std::string>();
      if (seen->asked.count(key)) continue;
      const std::string best = nearest_key(key, seen->asked);
      return decouple::error_at(
          where(shared_->source, line_of(entry.first)),
          (seen->path.empty() ? key : seen->path + "." + key) + ": unknown key" + (best.empty() ? "" : " (did you mean '" + best + "'?)"));
    }
  }
  if (!shared_->first_error.empty()) return Error{shared_->first_error};
  return Status::success();
}

std::vector<std::string> ConfigMap::keys_asked() const {
  std::set<std::string> keys;
  for (const auto& seen : shared_->maps)
    for (const std::string& key : seen->asked) keys.insert(seen->path.empty() ? key : seen->path + "." + key);
  return {keys.begin(), keys.end()};
}

namespace config_detail {
namespace {

// Reads a settings table through the map's accessors; sections become nested maps.
class Reader : public SettingsVisitor {
 public:
  explicit Reader(ConfigMap& root) { maps_.push_back(root); }

  void flag(const char* key, bool& value, const char*) override { value = map().boolean(key, value); }
  void number(const char* key, double& value, const Range& range, const char* unit, const char*) override {
    value = map().number(key, value, range, unit);
  }
  void whole(const char* key, std::int64_t& value, const Range& range, const char*) override { value = map().whole(key, value, range); }
  void choice(const char* key, int& index, const std::vector<const char*>& names, const char*) override {
    index = map().choice(key, index, names);
  }
  void text(const char* key, std::string& value, const char*) override { value = map().text(key, value); }
  void text_list(const char* key, std::vector<std::string>& value, const char*) override {
    if (map().has(key)) value = map().text_list(key);
  }
  void enter(const char* key, const char*, bool* present) override {
    if (present) *present = map().has(key);
    maps_.push_back(map().map(key));
  }
  void leave() override { maps_.pop_back(); }
  using SettingsVisitor::choice;
  using SettingsVisitor::whole;

 private:
  ConfigMap& map() { return maps_.back(); }
  std::vector<ConfigMap> maps_;
};

}  // namespace

void read(ConfigMap& map, void (*visit)(SettingsVisitor&, void*), void* settings) {
  Reader reader(map);
  visit(reader, settings);
}

}  // namespace config_detail
}  // namespace decouple
