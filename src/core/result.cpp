#include "core/result.h"

namespace decouple {
namespace {
constexpr std::string_view kError = ": error: ";
}  // namespace

Error error_at(std::string_view where, std::string_view what) {
  std::string m(where);
  m += kError;
  m += what;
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
