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
  return std::string(lo_open ? "(" : "[") + shortest_text(lo) + ", " + shortest_text(hi) + (hi_open ? ")" : "]");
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
    if (!range.contains(value))
      bad(key, "must be in " + range.text() + (*unit ? std::string(" ") + unit : "") + ", found " + shortest_text(value));
  }
  void whole(const char* key, std::int64_t& value, const Range& range, const char*) override {
    if (!range.contains(static_cast<double>(value))) bad(key, "must be in " + range.text() + ", found " + std::to_string(value));
  }
  void choice(const char* key, int& index, const std::vector<const char*>& names, const char*) override {
    if (index < 0 || index >= static_cast<int>(names.size())) bad(key, "is not one of its choices");
  }
  void text(const char*, std::string&, const char*) override {}
  void text_list(const char*, std::vector<std::string>&, const char*) override {}
  using SettingsVisitor::choice;
  using SettingsVisitor::whole;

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
  void number(const char* key, double& value, const Range&, const char*, const char*) override { line(key, shortest_text(value)); }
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
  using SettingsVisitor::choice;
  using SettingsVisitor::whole;

 private:
  void line(const char* key, const std::string& value) {
    if (present_.back()) out << std::string(indent_, ' ') << key << ": " << value << "\n";
  }
  int indent_;
  std::vector<bool> present_;
};

class ReferenceWriter : public PathVisitor {
 public:
  // Exact when that is short (0.025, 2147483647), else 6 digits (1/3 as 0.333333).
  static std::string shown(double v) {
    const std::string exact = shortest_text(v);
    return exact.size() <= 10 ? exact : number_text(v, 6);
  }
  explicit ReferenceWriter(std::string prefix) : PathVisitor(std::move(prefix)) {}
  std::vector<SettingReference> rows;

  void flag(const char* key, bool& value, const char* doc) override { add(key, "true, false", value ? "true" : "false", doc); }
  void number(const char* key, double& value, const Range& range, const char* unit, const char* doc) override {
    add(key, range.text() + (*unit ? std::string(" ") + unit : ""), shown(value), doc);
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
  using SettingsVisitor::choice;
  using SettingsVisitor::whole;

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

namespace {

std::vector<std::string> components(const std::string& key) {
  std::vector<std::string> parts;
  std::size_t start = 0;
  for (std::size_t dot; (dot = key.find('.', start)) != std::string::npos; start = dot + 1) parts.push_back(key.substr(start, dot - start));
  parts.push_back(key.substr(start));
  return parts;
}

// Markdown table cells cannot hold a bare '|'.
std::string cell(const std::string& text) {
  std::string out;
  for (const char c : text) out += c == '|' ? std::string("\\|") : std::string(1, c);
  return out;
}

}  // namespace

std::string reference_markdown(const std::vector<SettingReference>& rows) {
  struct Group {
    std::vector<std::string> parts;
    int varying = -1;                 // the component that differs, -1 while one row
    std::vector<std::string> values;  // its values, in order
    const SettingReference* row;
  };
  std::vector<Group> groups;
  for (const SettingReference& r : rows) {
    const std::vector<std::string> parts = components(r.key);
    bool merged = false;
    for (Group& g : groups) {
      if (g.parts.size() != parts.size() || g.row->values != r.values || g.row->default_value != r.default_value || g.row->doc != r.doc)
        continue;
      int differ = -1, count = 0;
      for (std::size_t i = 0; i < parts.size(); ++i)
        if (parts[i] != g.parts[i]) {
          differ = static_cast<int>(i);
          ++count;
        }
      if (count != 1 || (g.varying >= 0 && g.varying != differ)) continue;
      if (g.varying < 0) g.values = {g.parts[differ]};
      g.varying = differ;
      g.values.push_back(parts[differ]);
      merged = true;
      break;
    }
    if (!merged) groups.push_back({parts, -1, {}, &r});
  }
  std::string out = "| key | meaning | values | default |\n|---|---|---|---|\n";
  for (const Group& g : groups) {
    std::string key;
    for (std::size_t i = 0; i < g.parts.size(); ++i) {
      std::string part = g.parts[i];
      if (static_cast<int>(i) == g.varying) {
        part = "{";
        for (std::size_t v = 0; v < g.values.size(); ++v) part += (v ? "," : "") + g.values[v];
        part += "}";
      }
      key += (i ? "." : "") + part;
    }
    out += "| `" + key + "` | " + cell(g.row->doc) + " | " + cell(g.row->values) + " | " + cell(g.row->default_value) + " |\n";
  }
  return out;
}

}  // namespace decouple
