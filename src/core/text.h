#pragma once
// Small text helpers shared by messages, tables and files.

#include <cstdio>
#include <string>

namespace decouple {

/// `v` in the shortest of fixed or scientific notation with up to `digits` significant digits
/// (printf's %g): 30, 0.0083333, 1e+308. For messages, where a fixed number of decimals would
/// print 0.000000 or 309 digits.
inline std::string number_text(double v, int digits = 6) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*g", digits, v);
  return buffer;
}

/// The shortest text that reads back as exactly `v` (0.3, 1e-06, 2147483647), for files that
/// are read again and for ranges in messages.
std::string shortest_text(double v);

/// `v` with exactly `decimals` digits after the point (printf's %.*f), for tables and summaries.
inline std::string fixed_text(double v, int decimals) {
  char buffer[384];  // %f of 1e308 needs 309 digits
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, v);
  return buffer;
}

/// The most characters write_fixed writes: %f of 1e308 is 309 digits before the point, and a
/// precision too long for to_chars falls back to the shortest form (at most 24).
constexpr int kFixedTextCapacity = 400;

/// Writes `v` at `at` with `decimals` (0 to 17) digits after the point, exactly as printf's %.*f
/// prints it (the exact binary value rounded to nearest, ties to even; "-0.000" for a small
/// negative), and returns the end; `at` must have kFixedTextCapacity characters of room. With
/// `trim`, trailing zeros and a bare point go and a zero prints as "0" (BVH files). Fast, no
/// printf, when |v| * 10^decimals < 2^50 and the value is not within 1e-9 of a tie; exact always.
/// Files of many numbers (BVH motion, per-frame CSV) are written with it.
char* write_fixed(char* at, double v, int decimals, bool trim);

/// The same appended to `out`.
void append_fixed(std::string& out, double v, int decimals, bool trim);

/// `v` as 16 lower-case hexadecimal digits (checksums in files and messages).
inline std::string hex_text(unsigned long long v) {
  char buffer[24];
  std::snprintf(buffer, sizeof buffer, "%016llx", v);
  return buffer;
}

/// A YAML double-quoted scalar: backslash, quote and control characters escaped, so any path or
/// name reads back as it was.
std::string yaml_quoted(const std::string& text);

}  // namespace decouple
