#include "core/settings.h"

#include "core/text.h"

#include <cmath>
#include <sstream>

namespace decouple {

bool Range::contains(double v) const {
  if (!std::isfinite(v)) return false;
  const bool above_lo = lo_open ? v > lo : v >= lo;
  const bool below_hi = hi_open ? v < hi : v <= hi;
  return above_lo && below_hi;
}

std::string Range::text() const {
  return std::string(lo_open ? "(" : "[") + number_text(lo) + ", " + number_text(hi) + (hi_open ? ")" : "]");
}

void SettingsVisitor::whole(const char* key, int& value, const Range& range, const char* doc) {
  std::int64_t v = value;
  whole(key, v, range, doc);
  value = static_cast<int>(v);
}

void SettingsVisitor::whole(const char* key, std::uint64_t& value, const Range& range, const char* doc) {
  std::int64_t v = static_cast<std::int64_t>(value);
  whole(key, v, range, doc);
  value = static_cast<std::uint64_t>(v);
}

namespace settings_detail {
namespace {

// Keeps the key path of the sections entered, and whether the current one is present.
class PathVisitor : public SettingsVisitor {
 protected:
  explicit PathVisitor(std::string prefix) { stack_.push_back({std::move(prefix), true}); }
  std::string path(const char* key) const {
    const std::string& p = stack_.back().path;
    if (p.empty() || p.back() == '-') return p + key;  // "--" names command-line options: --fps
    return p + "." + key;
  }
  bool present() const { return stack_.back().present; }
  void enter(const char* key, const char*, bool* present) override {
    stack_.push_back({path(key), this->present() && (present == nullptr || *present)});
  }
  void leave() override { stack_.pop_back(); }

 private:
  struct Level {
    std::string path;
    bool present;
  };
  std::vector<Level> stack_;
};

class Validator : public PathVisitor {
 public:
  explicit Validator(std::string prefix) : PathVisitor(std::move(prefix)) {}
  Status status = Status::success();

  void flag(const char*, bool&, const char*) override {}
  void number(const char* key, double& value, const Range& range, const char* unit, const char*) override {
    if (!range.contains(value)) bad(key, "must be in " + range.text() + (*unit ? std::string(" ") + unit : "") + ", found " + number_text(value, 17));
  }
  void whole(const char* key, std::int64_t& value, const Range& range, const char*) override {
    if (!range.contains(static_cast<double>(value))) bad(key, "must be in " + range.text() + ", found " + std::to_string(value));
  }
  void choice(const char* key, int& index, const std::vector<const char*>& names, const char*) override {
    if (index < 0 || index >= static_cast<int>(names.size())) bad(key, "is not one of its choices");
  }
  void text(const char*, std::string&, const char*) override {}
  void text_list(const char*, std::vector<std::string>&, const char*) override {}
  using SettingsVisitor::whole;
  using SettingsVisitor::choice;

 private:
  void bad(const char* key, const std::string& why) {
    if (present() && status.ok()) status = Error{path(key) + ": " + why};
  }
};

class YamlWriter : public SettingsVisitor {
 public:
  explicit YamlWriter(int indent) : indent_(indent) { present_.push_back(true); }
  std::ostringstream out;

  void flag(const char* key, bool& value, const char*) override { line(key, value ? "true" : "false"); }
  void number(const char* key, double& value, const Range&, const char*, const char*) override { line(key, number_text(value, 17)); }
  void whole(const char* key, std::int64_t& value, const Range&, const char*) override { line(key, std::to_string(value)); }
  void choice(const char* key, int& index, const std::vector<const char*>& names, const char*) override { line(key, names[index]); }
  void text(const char* key, std::string& value, const char*) override { line(key, yaml_quoted(value)); }
  void text_list(const char* key, std::vector<std::string>& value, const char*) override {
    if (!present_.back()) return;
    if (value.empty()) return line(key, "[]");
    out << std::string(indent_, ' ') << key << ":\n";
    for (const std::string& v : value) out << std::string(indent_ + 2, ' ') << "- " << yaml_quoted(v) << "\n";
  }
  void enter(const char* key, const char*, bool* present) override {
    const bool shown = present_.back() && (present == nullptr || *present);
    if (shown) out << std::string(indent_, ' ') << key << ":\n";
    present_.push_back(shown);
    indent_ += 2;
  }
  void leave() override {
    present_.pop_back();
    indent_ -= 2;
  }
  using SettingsVisitor::whole;
  using SettingsVisitor::choice;

 private:
  void line(const char* key, const std::string& value) {
    if (present_.back()) out << std::string(indent_, ' ') << key << ": " << value << "\n";
  }
  int indent_;
  std::vector<bool> present_;
};

class ReferenceWriter : public PathVisitor {
 public:
  explicit ReferenceWriter(std::string prefix) : PathVisitor(std::move(prefix)) {}
  std::vector<SettingReference> rows;

  void flag(const char* key, bool& value, const char* doc) override { add(key, "true, false", value ? "true" : "false", doc); }
  void number(const char* key, double& value, const Range& range, const char* unit, const char* doc) override {
    add(key, range.text() + (*unit ? std::string(" ") + unit : ""), number_text(value, 6), doc);
  }
  void whole(const char* key, std::int64_t& value, const Range& range, const char* doc) override {
    add(key, "whole number in " + range.text(), std::to_string(value), doc);
  }
  void choice(const char* key, int& index, const std::vector<const char*>& names, const char* doc) override {
    std::string list;
    for (const char* n : names) list += (list.empty() ? "" : ", ") + std::string(n);
    add(key, list, names[index], doc);
  }
  void text(const char* key, std::string& value, const char* doc) override { add(key, "text", value.empty() ? "\"\"" : value, doc); }
  void text_list(const char* key, std::vector<std::string>& value, const char* doc) override {
    std::string shown;
    for (const std::string& v : value) shown += (shown.empty() ? "" : ", ") + v;
    add(key, "list of text", shown.empty() ? "none" : shown, doc);
  }
  void enter(const char* key, const char* doc, bool* present) override {
    if (present != nullptr) add(key, "mapping (optional)", *present ? "present" : "absent", doc);
    PathVisitor::enter(key, doc, present);
  }
  using SettingsVisitor::whole;
  using SettingsVisitor::choice;

 private:
  void add(const char* key, std::string values, std::string default_value, const char* doc) {
    rows.push_back({path(key), std::move(values), std::move(default_value), doc});
  }
};

}  // namespace

Status validate(const std::string& prefix, void (*visit)(SettingsVisitor&, void*), void* settings) {
  Validator v(prefix);
  visit(v, settings);
  return v.status;
}

std::string yaml(int indent, void (*visit)(SettingsVisitor&, void*), void* settings) {
  YamlWriter w(indent);
  visit(w, settings);
  return w.out.str();
}

std::vector<SettingReference> reference(const std::string& prefix, void (*visit)(SettingsVisitor&, void*), void* settings) {
  ReferenceWriter w(prefix);
  visit(w, settings);
  return w.rows;
}

}  // namespace settings_detail
}  // namespace decouple
