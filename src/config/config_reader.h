#pragma once
// Strict reading of YAML configs: every key must be known, every value of the right type and in
// range, and every error is one line naming the file, line and key path, with the nearest valid key
// for a misspelling:
//   quickstart.yaml:7: error: data.neutral.frame_rat: unknown key (did you mean 'frame_rate'?)
//
// Usage: load a file, read values through ConfigMap accessors (absent keys give the default) or a
// whole settings table at once (read_settings), then call finish() on the root: it reports a key
// nobody asked for first (a misspelled section explains every complaint about what it would have
// held), then the first error an accessor met.

#include "core/result.h"
#include "core/settings.h"

#include <cstdint>

#include <memory>
#include <string>
#include <vector>

namespace YAML {
class Node;
}

namespace decouple {

class ConfigMap {
 public:
  /// Parses `path` and applies `overrides` (see apply_override); a YAML syntax error or a root
  /// that is not a mapping is an error.
  static Result<ConfigMap> load_file(const std::string& path, const std::vector<std::string>& overrides = {});
  /// Parses `text`, naming it `source` in messages.
  static Result<ConfigMap> parse(const std::string& text, const std::string& source);

  /// Applies "a.b.c=value" overrides (from --set) before reading: each names an existing or new
  /// key; the value is parsed as YAML (so 0.5, true, [a, b] work).
  Status apply_override(const std::string& assignment);

  bool has(const std::string& key) const;
  /// A finite number in `range`; `unit` (may be "") goes into the range message.
  double number(const std::string& key, double fallback, const Range& range, const char* unit = "");
  /// A whole number in `range`.
  std::int64_t whole(const std::string& key, std::int64_t fallback, const Range& range);
  bool boolean(const std::string& key, bool fallback);
  /// The position in `names` of the value, which must be one of them.
  int choice(const std::string& key, int fallback, const std::vector<const char*>& names);
  /// A string.
  std::string text(const std::string& key, const std::string& fallback);
  /// A list of strings (a single string counts as a list of one).
  std::vector<std::string> text_list(const std::string& key);
  /// A nested mapping (empty when absent). Its keys are checked by finish() like the root's.
  ConfigMap map(const std::string& key);
  /// The scalar keys of this mapping in file order, for mappings whose keys are the user's (a
  /// joint map's joint names); none of them counts as unknown to finish() afterwards.
  std::vector<std::string> keys();

  /// "data.neutral" for a nested map, "" for the root.
  const std::string& path() const { return path_; }
  /// The file the config came from.
  const std::string& source() const;
  /// Where `key` of this map is: "file:line" (the map's line when the key is absent).
  std::string location(const std::string& key) const;
  /// Error for `key` of this map at its line: "file:line: error: path.key: why".
  Error error_at(const std::string& key, const std::string& why) const;

  /// An unknown key anywhere (with its line and the nearest known key), else the first error met
  /// by any accessor; success otherwise.
  Status finish() const;
  /// Every key path asked for so far ("data.split.seed"), sorted: what this config's readers read.
  std::vector<std::string> keys_asked() const;

  ConfigMap(const ConfigMap&);
  ConfigMap& operator=(const ConfigMap&);
  ~ConfigMap();

 private:
  struct Shared;
  struct Impl;
  ConfigMap(std::shared_ptr<Shared> shared, std::unique_ptr<Impl> impl, std::string path);
  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  void fail(const Error& e);

  std::shared_ptr<Shared> shared_;
  std::unique_ptr<Impl> impl_;
  std::string path_;
};

/// Reads the settings table of `settings` (core/settings.h) from `map`: absent keys keep the
/// values `settings` has; errors go to the map (see finish()).
template <class S>
void read_settings(ConfigMap& map, S& settings);

/// Levenshtein distance, for "did you mean" suggestions.
int edit_distance(const std::string& a, const std::string& b);

namespace config_detail {
void read(ConfigMap& map, void (*visit)(SettingsVisitor&, void*), void* settings);
}  // namespace config_detail

template <class S>
void read_settings(ConfigMap& map, S& settings) {
  config_detail::read(map, &settings_detail::visit<S>, &settings);
}

}  // namespace decouple
