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

}  // namespace decouple
