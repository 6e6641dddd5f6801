#pragma once
// Strict reading of YAML configs: every key must be known, every value of the right type and in
// range, and every error is one line naming the file, line and key path, with the nearest valid key
// for a misspelling:
//   quickstart.yaml:7: error: data.neutral.frame_rat: unknown key (did you mean 'frame_rate'?)
//
// Usage: load a file, read values through ConfigMap accessors (absent keys give the default), then
// call finish() on the root: it reports the first error met, or else any key nobody asked for.

#include "core/result.h"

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
  double number(const std::string& key, double fallback, double lo, double hi);
  int integer(const std::string& key, int fallback, int lo, int hi);
  bool boolean(const std::string& key, bool fallback);
  /// A string; when `choices` is not empty it must be one of them.
  std::string text(const std::string& key, const std::string& fallback, const std::vector<std::string>& choices = {});
  /// A list of strings (a single string counts as a list of one).
  std::vector<std::string> text_list(const std::string& key);
  /// A nested mapping (empty when absent). Its keys are checked by finish() like the root's.
  ConfigMap map(const std::string& key);

  /// "data.neutral" for a nested map, "" for the root.
  const std::string& path() const { return path_; }
  /// The file the config came from.
  const std::string& source() const;
  /// Error for `key` of this map at its line: "file:line: error: path.key: why".
  Error error_at(const std::string& key, const std::string& why) const;

  /// The first error met by any accessor, or an unknown key anywhere; success otherwise.
  Status finish() const;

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

/// Levenshtein distance, for "did you mean" suggestions.
int edit_distance(const std::string& a, const std::string& b);

}  // namespace decouple
