#pragma once
// Result types for the boundaries of src/ and infer/ (design rule 5: exceptions stay in train/).
//
// A function that can fail on user input returns Status or Result<T>. The message is one line,
// ready to print, and names the file and line (or the key) it is about, compiler style:
//   "walk.bvh:12: error: expected CHANNELS, found 'OFSET'"
// Programmer errors (a wrong index, a broken invariant) are asserts, not Results.

#include <cassert>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

namespace decouple {

/// Why an operation failed: one printable line, "where: error: what" (where = file:line, a config
/// key, or the operation), so callers print it as it is.
struct Error {
  std::string message;
};

/// Text from a file, quoted for an error message: 'text', cut after 40 characters ("...'") and
/// with bytes that are not printable ASCII written as \xNN, so a damaged file cannot break the
/// message's one line.
inline std::string quoted(std::string_view text) {
  constexpr std::size_t kMax = 40;
  static const char kHex[] = "0123456789abcdef";
  std::string out = "'";
  for (std::size_t i = 0; i < text.size() && i < kMax; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7f) {
      out += static_cast<char>(c);
    } else {
      out += "\\x";
      out += kHex[c >> 4];
      out += kHex[c & 15];
    }
  }
  return out + (text.size() > kMax ? "...'" : "'");
}

/// The same for a std::string. Without this overload an unqualified quoted(s) would also find
/// std::quoted by argument-dependent lookup wherever <iomanip> is included, and fail to compile.
inline std::string quoted(const std::string& text) { return quoted(std::string_view(text)); }
inline std::string quoted(std::string& text) { return quoted(std::string_view(text)); }
inline std::string quoted(const char* text) { return quoted(std::string_view(text)); }

/// The one format of every message: "where: error: what". `where` is a file (with ":line" when
/// known), a config key or the operation; `what` says what is wrong and, when it helps, what to do.
/// Control characters in either (a file name with a newline) are written as \xNN.
Error error_at(std::string_view where, std::string_view what);

/// `e` placed at `where` (usually the file a lower layer did not know): "features: error: x"
/// becomes "walk.bvh: error: features: x", and a bare "x" becomes "walk.bvh: error: x". An error
/// that is already at `where` (or at one of its lines, "walk.bvh:12") is returned as it is, so no
/// message ever gets two prefixes.
Error located(std::string_view where, const Error& e);

/// Success or an Error. Cheap to return; check ok() before using anything else.
class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(Error error) : error_(std::move(error.message)), failed_(true) {}  // NOLINT: implicit by design

  static Status success() { return {}; }

  bool ok() const { return !failed_; }
  explicit operator bool() const { return ok(); }
  /// The one-line message; empty when ok().
  const std::string& message() const { return error_; }
  /// The failure as an Error (to pass it up from a function returning Result<T>).
  Error error() const { return Error{error_}; }

 private:
  std::string error_;
  bool failed_ = false;
};

/// A value of type T or an Error.
template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : data_(std::move(value)) {}      // NOLINT: implicit by design
  Result(Error error) : data_(std::move(error)) {}  // NOLINT: implicit by design

  bool ok() const { return std::holds_alternative<T>(data_); }
  explicit operator bool() const { return ok(); }

  const T& value() const& {
    assert(ok());
    return std::get<T>(data_);
  }
  T& value() & {
    assert(ok());
    return std::get<T>(data_);
  }
  T&& value() && {
    assert(ok());
    return std::get<T>(std::move(data_));
  }
  /// The one-line message; only valid when !ok().
  const std::string& message() const {
    assert(!ok());
    return std::get<Error>(data_).message;
  }
  /// The failure as a Status (for passing an error up unchanged).
  Status status() const { return ok() ? Status() : Status(std::get<Error>(data_)); }

 private:
  std::variant<T, Error> data_;
};

/// A failed `status` placed at `where` (see located(Error)); success stays success.
inline Status located(std::string_view where, const Status& status) {
  return status.ok() ? status : Status(located(where, status.error()));
}

}  // namespace decouple

/// Returns early from the enclosing function (returning Status or Result<T>) when `expr`, a
/// Status, failed.
#define DECOUPLE_RETURN_IF_ERROR(expr)         \
  do {                                         \
    const ::decouple::Status status_ = (expr); \
    if (!status_.ok()) return status_.error(); \
  } while (false)
