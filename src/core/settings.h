#pragma once
// Settings declared once (design.md example 13). A settings struct lists each of its settings in
// one member function, its table:
//
//   void FeatureSettings::visit(SettingsVisitor& v) {
//     v.flag("footsteps", footsteps, "1 per foot when it is on the ground");
//     v.number("toe_height", toe_height, Range::open(0, 0.5), "actor heights", "ball-of-foot threshold");
//     v.choice("up_axis", up, "the clips' up axis");
//     v.section("joints", joints, "joints the features read");
//   }
//
// giving key, member, range, unit and a one-line doc in one call; the default is the member's
// initial value. Each visitor is one use of the table: reading a YAML config (config/settings_reader.h),
// checking ranges (validate_settings), writing YAML (settings_yaml), the model file's metadata
// (infer/runtime/model_file.cpp) and the key reference in configs/README.md (settings_reference).

#include "core/enum_names.h"
#include "core/result.h"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace decouple {

/// The allowed values of a number: an interval, each end open or closed.
struct Range {
  double lo = 0, hi = 0;
  bool lo_open = false, hi_open = false;

  static constexpr Range closed(double lo, double hi) { return {lo, hi, false, false}; }
  static constexpr Range open(double lo, double hi) { return {lo, hi, true, true}; }
  /// (lo, hi]
  static constexpr Range above(double lo, double hi) { return {lo, hi, true, false}; }
  /// [lo, hi)
  static constexpr Range below(double lo, double hi) { return {lo, hi, false, true}; }

  bool contains(double v) const;
  /// "[1, 10]", "(0, 0.5)": the interval as a message or the key reference writes it.
  std::string text() const;
};

/// One use of a settings table; see the top of this file. The key is the YAML key within the
/// current section; sections nest.
class SettingsVisitor {
 public:
  virtual ~SettingsVisitor() = default;

  virtual void flag(const char* key, bool& value, const char* doc) = 0;
  /// A real number in `range`; `unit` is what the reference prints ("s", "actor heights").
  virtual void number(const char* key, double& value, const Range& range, const char* unit, const char* doc) = 0;
  /// A whole number in `range` (at most 2^53 in magnitude).
  virtual void whole(const char* key, std::int64_t& value, const Range& range, const char* doc) = 0;
  /// One of `names`; `index` is its position there.
  virtual void choice(const char* key, int& index, const std::vector<const char*>& names, const char* doc) = 0;
  virtual void text(const char* key, std::string& value, const char* doc) = 0;
  /// A list of strings (a single string in a config counts as a list of one).
  virtual void text_list(const char* key, std::vector<std::string>& value, const char* doc) = 0;
  /// A nested mapping: the settings visited until leave() are its keys. `present` is what the
  /// visitor knows of an optional section: readers set it (was it in the config?), writers and
  /// checks read it; nullptr for a section that is always there.
  virtual void enter(const char* key, const char* doc, bool* present) = 0;
  virtual void leave() = 0;

  // Typed front ends over the calls above.
  void whole(const char* key, int& value, const Range& range, const char* doc);
  void whole(const char* key, std::uint64_t& value, const Range& range, const char* doc);
  template <class E>
  void choice(const char* key, E& value, const char* doc) {
    int index = static_cast<int>(value);
    choice(key, index, enum_names<E>(), doc);
    value = static_cast<E>(index);
  }
  /// A section whose keys are `settings.visit(*this)`.
  template <class S>
  void section(const char* key, S& settings, const char* doc) {
    enter(key, doc, nullptr);
    settings.visit(*this);
    leave();
  }
  /// An optional section: absent, `settings` stays empty; read, it starts from `defaults`.
  template <class S>
  void optional_section(const char* key, std::optional<S>& settings, const S& defaults, const char* doc) {
    bool present = settings.has_value();
    if (!settings) settings = defaults;
    enter(key, doc, &present);
    settings->visit(*this);
    leave();
    if (!present) settings.reset();
  }
};

/// Checks every value of `settings` against its range or choices; the message names the key path
/// under `prefix` ("features.toe_height: must be in (0, 0.5) actor heights, found 0.5"; the prefix
/// "--" names command-line options instead: "--fps: must be in [10, 480] Hz, found 5").
template <class S>
Status validate_settings(const S& settings, const std::string& prefix);

/// `settings` as block-style YAML under `indent` spaces: every key, defaults included, numbers
/// with 17 significant digits (they read back exactly), strings double-quoted.
template <class S>
std::string settings_yaml(const S& settings, int indent = 0);

/// One row of the key reference: the full key path, what it takes, its default and its doc.
struct SettingReference {
  std::string key, values, default_value, doc;
};
/// Every key of `settings` (its values are the defaults shown) under `prefix`, in table order.
template <class S>
std::vector<SettingReference> settings_reference(const S& settings, const std::string& prefix);

/// `rows` as a Markdown table (| key | meaning | values | default |). Rows that differ only in one
/// component of their key and say the same otherwise are merged into one, the component written
/// as a set: `stages.{autoencoder,correlation,finetune}.epochs`.
std::string reference_markdown(const std::vector<SettingReference>& rows);

// ---- implementation of the templates above: visitors on a copy (the table takes a mutable
// struct so that one function serves reading and writing).
namespace settings_detail {
Status validate(const std::string& prefix, void (*visit)(SettingsVisitor&, void*), void* settings);
std::string yaml(int indent, void (*visit)(SettingsVisitor&, void*), void* settings);
std::vector<SettingReference> reference(const std::string& prefix, void (*visit)(SettingsVisitor&, void*), void* settings);
template <class S>
void visit(SettingsVisitor& v, void* s) {
  static_cast<S*>(s)->visit(v);
}
}  // namespace settings_detail

template <class S>
Status validate_settings(const S& settings, const std::string& prefix) {
  S copy = settings;
  return settings_detail::validate(prefix, &settings_detail::visit<S>, &copy);
}
template <class S>
std::string settings_yaml(const S& settings, int indent) {
  S copy = settings;
  return settings_detail::yaml(indent, &settings_detail::visit<S>, &copy);
}
template <class S>
std::vector<SettingReference> settings_reference(const S& settings, const std::string& prefix) {
  S copy = settings;
  return settings_detail::reference(prefix, &settings_detail::visit<S>, &copy);
}

}  // namespace decouple
