#include "core/result.h"

namespace decouple {
namespace {
constexpr std::string_view kError = ": error: ";

// `text` with control characters written as \xNN: a file name holding a newline (which every
// file system allows) cannot break the message's one line. Other bytes, UTF-8 names included,
// stay as they are.
void append_one_line(std::string& out, std::string_view text) {
  static const char kHex[] = "0123456789abcdef";
  for (const char ch : text) {
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c != 0x7f) {
      out += ch;
    } else {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
}

}  // namespace

Error error_at(std::string_view where, std::string_view what) {
  std::string m;
  append_one_line(m, where);
  m += kError;
  append_one_line(m, what);
  return Error{std::move(m)};
}

Error located(std::string_view where, const Error& e) {
  const std::string_view m = e.message;
  const std::size_t at = m.find(kError);
  if (at == std::string_view::npos) return error_at(where, m);
  const std::string_view old_where = m.substr(0, at), what = m.substr(at + kError.size());
  // Already there: "walk.bvh: error: ..." or "walk.bvh:12: error: ...".
  if (old_where == where ||
      (old_where.size() > where.size() && old_where.substr(0, where.size()) == where && old_where[where.size()] == ':'))
    return e;
  // The old place becomes context, unless the text names it already ("features: error:
  // features.toe_height: ...").
  const bool named = what.size() > old_where.size() && what.substr(0, old_where.size()) == old_where &&
                     (what[old_where.size()] == '.' || what[old_where.size()] == ':');
  return error_at(where, named ? std::string(what) : std::string(old_where) + ": " + std::string(what));
}

}  // namespace decouple
